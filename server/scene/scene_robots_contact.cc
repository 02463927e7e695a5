#include "server/scene/scene_robots_contact.h"

#include <algorithm>

#include <fcl/fcl.h>

#include "server/robot/collision_world.h"

namespace democap::scene {
namespace {

std::shared_ptr<fcl::CollisionGeometryd> MeshGeometry(const geometry::TriangleMesh& mesh) {
  auto bvh = std::make_shared<fcl::BVHModel<fcl::OBBRSSd>>();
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

}  // namespace

struct RobotPairContacts::Body {
  std::string name;
  int link = 0;  // index into LinkPoses
  Eigen::Isometry3d T_link_body = Eigen::Isometry3d::Identity();
  std::unique_ptr<fcl::CollisionObjectd> obj;
};

RobotPairContacts::RobotPairContacts(const RobotSceneModel& model) {
  if (model.robots.size() < 2) return;
  for (const SceneRobotModel& rm : model.robots) {
    std::vector<std::unique_ptr<Body>> bodies;
    const robot::RobotKinematics& k = *rm.kinematics;
    const auto& names = k.link_names();
    for (size_t i = 0; i < names.size(); ++i) {
      geometry::TriangleMesh merged;
      for (const robot::LinkMesh& lm : k.link_meshes()) {
        if (lm.link != names[i]) continue;
        const int base = static_cast<int>(merged.vertices_m.size());
        merged.vertices_m.insert(merged.vertices_m.end(), lm.mesh.vertices_m.begin(),
                                 lm.mesh.vertices_m.end());
        for (const Eigen::Vector3i& f : lm.mesh.triangles)
          merged.triangles.push_back(f + Eigen::Vector3i::Constant(base));
      }
      if (merged.triangles.empty()) continue;
      auto b = std::make_unique<Body>();
      b->name = names[i];
      b->link = static_cast<int>(i);
      b->obj = std::make_unique<fcl::CollisionObjectd>(MeshGeometry(merged));
      bodies.push_back(std::move(b));
    }
    if (const auto box = robot::GripperBox(k, rm.gripper)) {
      auto b = std::make_unique<Body>();
      b->name = "gripper";
      b->link = static_cast<int>(names.size()) - 1;  // the flange
      b->T_link_body = box->second;
      auto geom = std::make_shared<fcl::Boxd>(2 * box->first);
      geom->computeLocalAABB();
      b->obj = std::make_unique<fcl::CollisionObjectd>(geom);
      bodies.push_back(std::move(b));
    }
    bodies_.push_back(std::move(bodies));
  }
}

RobotPairContacts::~RobotPairContacts() = default;

const std::string& RobotPairContacts::BodyName(int robot, int body) const {
  return bodies_[static_cast<size_t>(robot)][static_cast<size_t>(body)]->name;
}

std::vector<RobotRobotContact> RobotPairContacts::Check(
    const std::vector<const std::vector<Eigen::Isometry3d>*>& poses) {
  std::vector<RobotRobotContact> out;
  if (bodies_.size() < 2 || poses.size() != bodies_.size()) return out;
  for (size_t r = 0; r < bodies_.size(); ++r) {
    if (!poses[r] || poses[r]->empty()) return out;
    for (auto& b : bodies_[r]) {
      const Eigen::Isometry3d T = (*poses[r])[static_cast<size_t>(b->link)] * b->T_link_body;
      b->obj->setTransform(T.linear(), T.translation());
      b->obj->computeAABB();
    }
  }
  ++cycles_;
  for (size_t r = 0; r < bodies_.size(); ++r)
    for (size_t o = r + 1; o < bodies_.size(); ++o)
      for (size_t i = 0; i < bodies_[r].size(); ++i)
        for (size_t j = 0; j < bodies_[o].size(); ++j) {
          const fcl::CollisionObjectd& a = *bodies_[r][i]->obj;
          const fcl::CollisionObjectd& b = *bodies_[o][j]->obj;
          if (!a.getAABB().overlap(b.getAABB())) continue;
          ++narrowphase_;
          fcl::CollisionRequestd req(8, true);
          fcl::CollisionResultd res;
          if (fcl::collide(&a, &b, req, res) == 0) continue;
          double depth = 0;
          for (size_t c = 0; c < res.numContacts(); ++c)
            depth = std::max(depth, res.getContact(c).penetration_depth);
          out.push_back(RobotRobotContact{static_cast<int>(r), static_cast<int>(i),
                                          static_cast<int>(o), static_cast<int>(j), depth});
        }
  return out;
}

std::vector<RobotRobotContact> RobotPairContacts::CheckTick(const SceneRobots& robots) {
  std::vector<RobotRobotContact> out;
  if (bodies_.size() < 2) return out;
  size_t cycles = 0;
  for (size_t r = 0; r < bodies_.size(); ++r)
    cycles = std::max(cycles, robots.cycle_poses(static_cast<int>(r)).size());
  for (size_t k = 0; k < cycles; ++k) {
    std::vector<const std::vector<Eigen::Isometry3d>*> poses;
    for (size_t r = 0; r < bodies_.size(); ++r) {
      const auto& p = robots.cycle_poses(static_cast<int>(r));
      poses.push_back(p.empty() ? nullptr : &p[std::min(k, p.size() - 1)]);
    }
    for (const RobotRobotContact& c : Check(poses)) {
      auto same = std::find_if(out.begin(), out.end(), [&](const RobotRobotContact& o) {
        return o.robot == c.robot && o.body == c.body && o.other == c.other &&
               o.other_body == c.other_body;
      });
      if (same == out.end())
        out.push_back(c);
      else
        same->depth_m = std::max(same->depth_m, c.depth_m);
    }
  }
  return out;
}

}  // namespace democap::scene
