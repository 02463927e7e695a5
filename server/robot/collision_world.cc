#include "server/robot/collision_world.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include <fcl/fcl.h>

#include "server/core/transforms.h"

namespace democap::robot {
namespace {

using Bvh = fcl::BVHModel<fcl::OBBRSSd>;

std::shared_ptr<fcl::CollisionGeometryd> MakeBvh(const geometry::TriangleMesh& mesh) {
  auto bvh = std::make_shared<Bvh>();
  std::vector<fcl::Vector3d> v(mesh.vertices_m.begin(), mesh.vertices_m.end());
  std::vector<fcl::Triangle> t;
  t.reserve(mesh.triangles.size());
  for (const Eigen::Vector3i& f : mesh.triangles) t.emplace_back(f[0], f[1], f[2]);
  bvh->beginModel(static_cast<int>(t.size()), static_cast<int>(v.size()));
  bvh->addSubModel(v, t);
  bvh->endModel();
  bvh->computeLocalAABB();
  return bvh;
}

std::shared_ptr<fcl::CollisionGeometryd> MakeBoxGeom(const Eigen::Vector3d& half) {
  auto box = std::make_shared<fcl::Boxd>(2 * half.x(), 2 * half.y(), 2 * half.z());
  box->computeLocalAABB();
  return box;
}

}  // namespace

std::optional<std::pair<Eigen::Vector3d, Eigen::Isometry3d>> GripperBox(
    const RobotKinematics& r, const democap::v1::GripperSpec& g) {
  const double reach = r.T_flange_tcp().translation().norm();
  const double depth = reach - g.finger_length_m();
  if (depth <= 1e-3) return std::nullopt;
  const Eigen::Vector3d half(std::max(g.finger_width_m(), 0.01),
                             0.5 * g.stroke_m() + g.finger_width_m(), 0.5 * depth);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = r.T_flange_tcp().linear();
  T.translate(Eigen::Vector3d(0, 0, 0.5 * depth));
  return std::pair{half, T};
}

// A named FCL object; its user data points back here for reports.
struct Named {
  std::string name;
  std::unique_ptr<fcl::CollisionObjectd> obj;
  bool part = false;
  bool robot = false;  // another robot's link (AddRobot)
};

// A moving object of the robot: a link's merged meshes, the gripper body or
// the carried part, at T_cell = LinkPoses(q)[pose_index] * T_link_obj.
struct Moving {
  Named named;
  int pose_index = 0;
  Eigen::Isometry3d T_link_obj = Eigen::Isometry3d::Identity();
  bool fixed = false;  // no joint moves it
  // Its bounding box in its own frame (a pre-check: when the box is free,
  // so is the mesh), centred at T_obj_bound.
  std::unique_ptr<fcl::CollisionObjectd> bound;
  Eigen::Isometry3d T_obj_bound = Eigen::Isometry3d::Identity();
};

// Fits the pre-check box to a mesh (its axis-aligned box in its own frame).
void FitBound(Moving* m, const geometry::TriangleMesh& mesh) {
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& v : mesh.vertices_m) box.extend(v);
  m->T_obj_bound = Eigen::Isometry3d::Identity();
  m->T_obj_bound.translation() = box.center();
  m->bound = std::make_unique<fcl::CollisionObjectd>(MakeBoxGeom(0.5 * box.sizes()));
}

struct CollisionWorld::Impl {
  std::vector<std::unique_ptr<Named>> statics;
  fcl::DynamicAABBTreeCollisionManagerd manager;
  bool dirty = true;
  std::vector<Moving> links;  // link meshes, then the gripper body
  std::vector<std::pair<int, int>> self_pairs;
  std::unique_ptr<Moving> carried;
  int flange_index = 0;  // LinkPoses index of the flange
  int flange_object = -1;

  void AddStatic(std::string name, std::shared_ptr<fcl::CollisionGeometryd> g,
                 const Eigen::Isometry3d& T, bool part, bool robot = false) {
    auto n = std::make_unique<Named>();
    n->name = std::move(name);
    n->part = part;
    n->robot = robot;
    n->obj = std::make_unique<fcl::CollisionObjectd>(g, T.linear(), T.translation());
    n->obj->computeAABB();
    n->obj->setUserData(n.get());
    statics.push_back(std::move(n));
    dirty = true;
  }
  void Rebuild() {
    manager.clear();
    std::vector<fcl::CollisionObjectd*> objs;
    for (auto& s : statics) objs.push_back(s->obj.get());
    manager.registerObjects(objs);
    manager.setup();
    dirty = false;
  }
};

namespace {

struct QueryData {
  const std::string* a = nullptr;
  const fcl::CollisionObjectd* bound = nullptr;  // the query's pre-check box
  const fcl::CollisionObjectd* mesh = nullptr;   // and its exact object
  bool first_only = true;
  bool hit = false;
  int64_t narrowphase = 0;
  CollisionReport* report = nullptr;
};

bool Collide(const fcl::CollisionObjectd* o1, const fcl::CollisionObjectd* o2) {
  fcl::CollisionRequestd request;  // one contact, no contact points: a yes/no answer
  fcl::CollisionResultd result;
  return fcl::collide(o1, o2, request, result) > 0;
}

// The exact (mesh) check, counted.
bool Narrow(const fcl::CollisionObjectd* o1, const fcl::CollisionObjectd* o2, QueryData* d) {
  ++d->narrowphase;
  return Collide(o1, o2);
}

// The broadphase's pair callback: one object is the query's bound box (no
// user data), the other a static object.
bool OnPair(fcl::CollisionObjectd* o1, fcl::CollisionObjectd* o2, void* data) {
  auto* d = static_cast<QueryData*>(data);
  const fcl::CollisionObjectd* other = o1 == d->bound ? o2 : o1;
  if (!Collide(d->bound, other) || !Narrow(d->mesh, other, d)) return false;
  d->hit = true;
  const auto* n = static_cast<const Named*>(other->getUserData());
  if (d->report) d->report->contacts.push_back({*d->a, n ? n->name : "?"});
  return d->first_only;  // true stops the broadphase
}

}  // namespace

std::string CollisionReport::Describe() const {
  std::string s;
  for (const Contact& c : contacts) {
    if (!s.empty()) s += "; ";
    s += c.a + " touches " + c.b;
  }
  return s;
}

CollisionWorld::CollisionWorld(const WorkcellModel& cell, int robot_index)
    : robot_(cell.robots[robot_index]), impl_(std::make_unique<Impl>()) {}

CollisionWorld::~CollisionWorld() = default;

Result<std::unique_ptr<CollisionWorld>> CollisionWorld::Build(const WorkcellModel& cell,
                                                              int robot_index) {
  if (robot_index < 0 || robot_index >= static_cast<int>(cell.robots.size())) {
    return InvalidArgument("collision world: no robot " + std::to_string(robot_index));
  }
  std::unique_ptr<CollisionWorld> w(new CollisionWorld(cell, robot_index));
  Impl& im = *w->impl_;
  for (const auto& o : cell.spec.obstacles()) {
    const std::string name = "obstacle \"" + o.name() + "\"";
    if (o.has_box_half_extents_m()) {
      const auto& h = o.box_half_extents_m();
      im.AddStatic(name, MakeBoxGeom({h.x(), h.y(), h.z()}), core::ToEigen(o.pose()), false);
    } else {
      auto mesh = geometry::LoadMesh(cell.folder + "/" + o.mesh(), 1.0);
      if (!mesh.ok()) {
        return Status(mesh.status().code(),
                      "workcell obstacle \"" + o.name() + "\" mesh: " + mesh.status().message());
      }
      im.AddStatic(name, MakeBvh(*mesh), core::ToEigen(o.pose()), false);
    }
  }
  const auto& t = cell.spec.table_half_extents_m();
  if (t.x() > 0 && t.y() > 0 && t.z() > 0) {
    Eigen::Isometry3d T = cell.T_cell_fixture;
    T.translate(Eigen::Vector3d(0, -t.y(), 0));  // top at the fixture's y = 0
    im.AddStatic("table", MakeBoxGeom({t.x(), t.y(), t.z()}), T, false);
  }
  // Link meshes, merged per link, posed by LinkPoses index.
  const RobotKinematics& r = w->robot_;
  const auto& names = r.link_names();
  im.flange_index = static_cast<int>(names.size()) - 1;
  for (int i = 0; i < static_cast<int>(names.size()); ++i) {
    geometry::TriangleMesh merged;
    for (const LinkMesh& lm : r.link_meshes()) {
      if (lm.link != names[i]) continue;
      const int base = static_cast<int>(merged.vertices_m.size());
      merged.vertices_m.insert(merged.vertices_m.end(), lm.mesh.vertices_m.begin(),
                               lm.mesh.vertices_m.end());
      for (const Eigen::Vector3i& f : lm.mesh.triangles) {
        merged.triangles.push_back(f + Eigen::Vector3i::Constant(base));
      }
    }
    if (merged.triangles.empty()) continue;
    Moving m;
    m.named.name = "link \"" + names[i] + "\"";
    m.named.obj = std::make_unique<fcl::CollisionObjectd>(MakeBvh(merged));
    FitBound(&m, merged);
    m.pose_index = i;
    if (i == im.flange_index) im.flange_object = static_cast<int>(im.links.size());
    im.links.push_back(std::move(m));
  }
  // The gripper body (GripperBox).
  if (const auto box = GripperBox(r, cell.spec.robots(robot_index).gripper())) {
    Moving m;
    m.named.name = "gripper";
    m.named.obj = std::make_unique<fcl::CollisionObjectd>(MakeBoxGeom(box->first));
    m.bound = std::make_unique<fcl::CollisionObjectd>(MakeBoxGeom(box->first));
    m.pose_index = im.flange_index;
    m.T_link_obj = box->second;
    im.links.push_back(std::move(m));
  }
  for (Moving& m : im.links) m.named.obj->setUserData(&m.named);
  // Links no joint moves (the base) stand on the table or their mounting:
  // they are not checked against the static scene (nothing there moves).
  {
    const auto p0 = r.LinkPoses(r.home());
    const auto p1 = r.LinkPoses(r.home() + Eigen::VectorXd::Constant(r.dof(), 1e-3));
    for (Moving& m : im.links) m.fixed = p0[m.pose_index].isApprox(p1[m.pose_index], 1e-12);
  }
  // Self pairs: all but adjacent ones (no meshed link between them along the
  // chain; the gripper is adjacent to the flange's and the last meshed link)
  // and those already touching at home or at zero.
  const int n = static_cast<int>(im.links.size());
  std::vector<std::pair<int, int>> candidates;
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      if (b == a + 1) {
        w->excluded_.push_back({im.links[a].named.name, im.links[b].named.name, "adjacent"});
        continue;
      }
      candidates.push_back({a, b});
    }
  }
  im.self_pairs = candidates;
  Eigen::VectorXd zero = Eigen::VectorXd::Zero(r.dof());
  for (int j = 0; j < r.dof(); ++j) {
    zero[j] = std::clamp(0.0, r.limits()[j].lower, r.limits()[j].upper);
  }
  for (const auto& [q, why] :
       {std::pair{r.home(), "touching at home"}, {zero, "touching at zero"}}) {
    const auto poses = r.LinkPoses(q);
    for (Moving& m : im.links) {
      const Eigen::Isometry3d T = poses[m.pose_index] * m.T_link_obj;
      m.named.obj->setTransform(T.linear(), T.translation());
      m.named.obj->computeAABB();
    }
    std::vector<std::pair<int, int>> kept;
    for (const auto& [a, b] : im.self_pairs) {
      QueryData d;
      if (Narrow(im.links[a].named.obj.get(), im.links[b].named.obj.get(), &d)) {
        w->excluded_.push_back({im.links[a].named.name, im.links[b].named.name, why});
      } else {
        kept.push_back({a, b});
      }
    }
    im.self_pairs = kept;
  }
  return w;
}

void CollisionWorld::AddPart(const std::string& name, const geometry::TriangleMesh& mesh,
                             const Eigen::Isometry3d& T_cell_part) {
  ++generation_;
  impl_->AddStatic("part \"" + name + "\"", MakeBvh(mesh), T_cell_part, true);
}

void CollisionWorld::AddBox(const std::string& name, const Eigen::Vector3d& half_extents_m,
                            const Eigen::Isometry3d& T_cell_box) {
  ++generation_;
  impl_->AddStatic("obstacle \"" + name + "\"", MakeBoxGeom(half_extents_m), T_cell_box, false);
}

void CollisionWorld::AddRobot(const RobotKinematics& other, const Eigen::VectorXd& q,
                              const democap::v1::GripperSpec* gripper) {
  ++generation_;
  const auto poses = other.LinkPoses(q);
  if (gripper) {
    if (const auto box = GripperBox(other, *gripper)) {
      impl_->AddStatic("gripper \"" + other.name() + "\"", MakeBoxGeom(box->first),
                       poses.back() * box->second, false, true);
    }
  }
  const auto& names = other.link_names();
  for (int i = 0; i < static_cast<int>(names.size()); ++i) {
    for (const LinkMesh& lm : other.link_meshes()) {
      if (lm.link != names[i]) continue;
      impl_->AddStatic("link \"" + other.name() + "/" + names[i] + "\"", MakeBvh(lm.mesh), poses[i],
                       false, true);
    }
  }
}

void CollisionWorld::ClearParts() {
  ++generation_;
  auto& s = impl_->statics;
  s.erase(std::remove_if(s.begin(), s.end(), [](const auto& n) { return n->part; }), s.end());
  impl_->dirty = true;
}

void CollisionWorld::ClearRobots() {
  ++generation_;
  auto& s = impl_->statics;
  s.erase(std::remove_if(s.begin(), s.end(), [](const auto& n) { return n->robot; }), s.end());
  impl_->dirty = true;
}

void CollisionWorld::SetCarriedPart(const std::string& name, const geometry::TriangleMesh& mesh,
                                    const Eigen::Isometry3d& T_tcp_part) {
  ++generation_;
  auto m = std::make_unique<Moving>();
  m->named.name = "carried part \"" + name + "\"";
  m->named.obj = std::make_unique<fcl::CollisionObjectd>(MakeBvh(mesh));
  m->named.obj->setUserData(&m->named);
  FitBound(m.get(), mesh);
  m->pose_index = impl_->flange_index;
  m->T_link_obj = robot_.T_flange_tcp() * T_tcp_part;
  impl_->carried = std::move(m);
}

void CollisionWorld::ClearCarriedPart() {
  ++generation_;
  impl_->carried.reset();
}

bool CollisionWorld::IsValid(const Eigen::VectorXd& q) { return !Run(q, true, nullptr); }

CollisionReport CollisionWorld::Check(const Eigen::VectorXd& q) {
  CollisionReport report;
  Run(q, false, &report);
  return report;
}

bool CollisionWorld::Run(const Eigen::VectorXd& q, bool first_only, CollisionReport* report) {
  ++queries_;
  Impl& im = *impl_;
  if (im.dirty) im.Rebuild();
  const auto poses = robot_.LinkPoses(q);
  auto place = [&](Moving& m) {
    const Eigen::Isometry3d T = poses[m.pose_index] * m.T_link_obj;
    m.named.obj->setTransform(T.linear(), T.translation());
    const Eigen::Isometry3d Tb = T * m.T_obj_bound;
    m.bound->setTransform(Tb.linear(), Tb.translation());
    m.bound->computeAABB();
  };
  for (Moving& m : im.links) place(m);
  if (im.carried) place(*im.carried);
  bool hit = false;
  auto against_statics = [&](Moving& m) {
    QueryData d{&m.named.name, m.bound.get(), m.named.obj.get(), first_only, false, 0, report};
    im.manager.collide(m.bound.get(), &d, OnPair);
    narrowphase_ += d.narrowphase;
    hit = hit || d.hit;
  };
  auto pair = [&](Moving& a, Moving& b) {
    if (!a.bound->getAABB().overlap(b.bound->getAABB())) return;
    if (!Collide(a.bound.get(), b.bound.get())) return;
    QueryData d;
    if (Narrow(a.named.obj.get(), b.named.obj.get(), &d)) {
      hit = true;
      if (report) report->contacts.push_back({a.named.name, b.named.name});
    }
    narrowphase_ += d.narrowphase;
  };
  // Links nearest the tool first: they move most and hit things most.
  for (int i = static_cast<int>(im.links.size()) - 1; i >= 0 && !(hit && first_only); --i) {
    if (!im.links[i].fixed) against_statics(im.links[i]);
  }
  for (const auto& [a, b] : im.self_pairs) {
    if (hit && first_only) break;
    pair(im.links[a], im.links[b]);
  }
  if (im.carried && !(hit && first_only)) {
    against_statics(*im.carried);
    for (int i = 0; i < static_cast<int>(im.links.size()) && !(hit && first_only); ++i) {
      if (i == im.flange_object || im.links[i].named.name == "gripper") continue;
      pair(*im.carried, im.links[i]);
    }
  }
  return hit;
}

}  // namespace democap::robot
