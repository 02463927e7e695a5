#include "server/scene/scene_robots.h"

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#include <BulletCollision/CollisionShapes/btShapeHull.h>
#include <btBulletDynamicsCommon.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>

#include "server/common/clock.h"
#include "server/robot/screwing.h"
#include "server/scene/grasp_classifier.h"

namespace democap::scene {
namespace {

namespace v1 = democap::v1;

// Penetration below this is contact noise (Bullet's own slop), not a hit.
constexpr double kContactSlopM = 0.0005;
// Parts farther than this from a TCP are not looked at by its fingers.
constexpr double kFingerReachM = 0.25;
// btCollisionObject::m_userIndex3 of a link body: 1 + robot * kLinkTag + link.
constexpr int kLinkTag = 1000;

btTransform ToBt(const Eigen::Isometry3d& t) {
  const Eigen::Quaterniond q(t.rotation());
  return btTransform(btQuaternion(q.x(), q.y(), q.z(), q.w()),
                     btVector3(t.translation().x(), t.translation().y(), t.translation().z()));
}

// The convex hull of `points`, reduced to Bullet's btShapeHull (its 42
// sample directions and the shape's own): a few dozen vertices per link.
std::vector<Eigen::Vector3d> HullOf(const std::vector<Eigen::Vector3d>& points) {
  if (points.size() < 4) return points;
  btConvexHullShape raw;
  for (const auto& p : points)
    raw.addPoint(btVector3(static_cast<btScalar>(p.x()), static_cast<btScalar>(p.y()),
                           static_cast<btScalar>(p.z())),
                 false);
  raw.recalcLocalAabb();
  raw.setMargin(0);
  btShapeHull hull(&raw);
  hull.buildHull(0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < hull.numVertices(); ++i) {
    const btVector3& v = hull.getVertexPointer()[i];
    out.emplace_back(v.x(), v.y(), v.z());
  }
  return out;
}

Eigen::VectorXd JointsOf(const RobotState& r) {
  return Eigen::Map<const Eigen::VectorXd>(r.q.data(), static_cast<Eigen::Index>(r.q.size()));
}

double SegmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (a + t * ab - p).norm();
}

// Finger f's pad capsules (thumb bones 2, 3; index 6, 7) at `pad_m` from the
// TCP, world frame.
void PadCapsules(const Eigen::Isometry3d& T_world_tcp, const v1::GripperSpec& g, int f,
                 double pad_m, std::array<Eigen::Vector3d, 2>* prev,
                 std::array<Eigen::Vector3d, 2>* next) {
  const double y = (f == 0 ? -1 : 1) * (pad_m + kPadRadiusM);
  const double x = std::max(0.0, g.finger_width_m() / 2 - kPadRadiusM);
  for (int c = 0; c < 2; ++c) {
    const double xc = c == 0 ? -x : x;
    (*prev)[c] = T_world_tcp * Eigen::Vector3d(xc, y, -kPadLengthM);
    (*next)[c] = T_world_tcp * Eigen::Vector3d(xc, y, 0);
  }
}

}  // namespace

struct SceneRobots::Link {
  std::unique_ptr<btConvexHullShape> shape;
  std::unique_ptr<btRigidBody> rb;
};

Result<std::unique_ptr<RobotSceneModel>> MakeRobotSceneModel(
    const robot::WorkcellModel& cell, v1::RobotProgram program,
    const Eigen::AlignedBox3d& table_world) {
  auto m = std::make_unique<RobotSceneModel>();
  m->program = std::move(program);
  const double cycle = m->program.control_cycle_s();
  const double per_tick = cycle > 0 ? kTickS / cycle : 0;
  const long n = std::lround(per_tick);
  if (!(n >= 1 && std::abs(per_tick - static_cast<double>(n)) < 1e-6))
    return InvalidArgument("control_cycle_s: " + std::to_string(cycle) +
                           " s does not divide the 20 ms tick");
  m->cycles_per_tick = static_cast<int>(n);
  m->T_world_cell = cell.T_cell_fixture.inverse();
  m->table = table_world;
  std::array<bool, 2> taken{};
  std::vector<int> spec_of;
  for (int i = 0; i < m->program.robots_size(); ++i) {
    const v1::RobotTrack& track = m->program.robots(i);
    int j = 0;
    while (j < cell.spec.robots_size() && cell.spec.robots(j).name() != track.robot()) ++j;
    if (j == cell.spec.robots_size())
      return InvalidArgument("program.robots[" + std::to_string(i) + "].robot: '" + track.robot() +
                             "' is not a robot of workcell " + cell.spec.name());
    const robot::RobotKinematics& kin = cell.robots[static_cast<size_t>(j)];
    if (track.joint_names_size() != kin.dof())
      return InvalidArgument("program.robots[" + std::to_string(i) +
                             "].joint_names: " + std::to_string(track.joint_names_size()) +
                             " joints for " + std::to_string(kin.dof()));
    SceneRobotModel r;
    r.name = track.robot();
    r.kinematics = &kin;
    r.gripper = cell.spec.robots(j).gripper();
    r.track = &track;
    for (const std::string& link : kin.link_names()) {
      std::vector<Eigen::Vector3d> points;
      for (const robot::LinkMesh& lm : kin.link_meshes())
        if (lm.link == link)
          points.insert(points.end(), lm.mesh.vertices_m.begin(), lm.mesh.vertices_m.end());
      r.hull_m.push_back(HullOf(points));
    }
    m->robots.push_back(std::move(r));
    spec_of.push_back(j);
  }
  // Sides: a left robot takes the left hand, a right one the right, any
  // other the right unless taken.
  for (int pass = 0; pass < 2; ++pass)
    for (size_t i = 0; i < m->robots.size(); ++i) {
      const v1::HandRole role = cell.spec.robots(spec_of[i]).hand();
      const bool fixed = role == v1::HAND_ROLE_LEFT || role == v1::HAND_ROLE_RIGHT;
      if (fixed != (pass == 0)) continue;
      int side = role == v1::HAND_ROLE_LEFT ? 0 : 1;
      if (taken[static_cast<size_t>(side)] && !fixed) side = 1 - side;
      if (taken[static_cast<size_t>(side)])
        return InvalidArgument("workcell " + cell.spec.name() + ": robot " + m->robots[i].name +
                               " finds no free hand side (a run drives at most two grippers)");
      taken[static_cast<size_t>(side)] = true;
      m->robots[i].side = side;
    }
  return m;
}

std::vector<RobotState> InitialRobotStates(const RobotSceneModel& model) {
  std::vector<RobotState> out;
  for (const SceneRobotModel& r : model.robots) {
    RobotState s;
    s.side = r.side;
    if (r.track->samples_size() > 0) {
      const auto& p = r.track->samples(0).position();
      s.q.assign(p.begin(), p.end());
    } else {
      const Eigen::VectorXd& home = r.kinematics->home();
      s.q.assign(home.data(), home.data() + home.size());
    }
    s.commanded_width_m = r.gripper.stroke_m();
    s.pad_m = {r.gripper.stroke_m() / 2, r.gripper.stroke_m() / 2};
    s.pad_target_m = r.gripper.stroke_m() / 2;
    out.push_back(std::move(s));
  }
  return out;
}

SceneRobots::SceneRobots(const PhysicsAssemblyModel& assembly, const RobotSceneModel& model,
                         SceneWorld* world, SceneState* state)
    : assembly_(assembly), model_(model), world_(world) {
  DEMOCAP_CHECK(state->robots.size() == model_.robots.size())
      << "a state of " << state->robots.size() << " robots for " << model_.robots.size();
  links_.resize(model_.robots.size());
  cycle_poses_.resize(model_.robots.size());
  corrected_.resize(model_.robots.size());
  for (size_t r = 0; r < model_.robots.size(); ++r) {
    const SceneRobotModel& rm = model_.robots[r];
    const std::vector<Eigen::Isometry3d> T_cell_link =
        rm.kinematics->LinkPoses(JointsOf(state->robots[r]));
    for (size_t l = 0; l < rm.hull_m.size(); ++l) {
      auto link = std::make_unique<Link>();
      if (!rm.hull_m[l].empty()) {
        link->shape = std::make_unique<btConvexHullShape>();
        for (const auto& v : rm.hull_m[l])
          link->shape->addPoint(
              btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                        static_cast<btScalar>(v.z())),
              false);
        link->shape->recalcLocalAabb();
        link->shape->setMargin(0.001f);
        btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, link->shape.get());
        info.m_friction = 0.5f;
        link->rb = std::make_unique<btRigidBody>(info);
        link->rb->setCollisionFlags(link->rb->getCollisionFlags() |
                                    btCollisionObject::CF_KINEMATIC_OBJECT);
        link->rb->setActivationState(DISABLE_DEACTIVATION);
        link->rb->setUserIndex3(1 + static_cast<int>(r) * kLinkTag + static_cast<int>(l));
        const btTransform T = ToBt(model_.T_world_cell * T_cell_link[l]);
        link->rb->setWorldTransform(T);
        link->rb->setInterpolationWorldTransform(T);
        world_->engine()->addRigidBody(link->rb.get(), kRobotLinkCollisionGroup,
                                       kPartCollisionGroup);
      }
      links_[r].push_back(std::move(link));
    }
  }
}

SceneRobots::~SceneRobots() {
  for (auto& robot : links_)
    for (auto& link : robot)
      if (link->rb) world_->engine()->removeRigidBody(link->rb.get());
}

// Each pad moves toward its target at kFingerSpeedM_S; a closing pad stops
// kPadStandoffM short of the nearest part sphere (the Euclidean gap never
// exceeds the gap along its closing line, so it never enters a part).
void SceneRobots::MoveFingers(int r, SceneState* state) const {
  const SceneRobotModel& rm = model_.robots[static_cast<size_t>(r)];
  RobotState& rs = state->robots[static_cast<size_t>(r)];
  const Eigen::Isometry3d T_world_tcp = model_.T_world_cell * rm.kinematics->Fk(JointsOf(rs));
  const double max_step = kFingerSpeedM_S * kTickS;
  for (int f = 0; f < 2; ++f) {
    double& pad = rs.pad_m[static_cast<size_t>(f)];
    if (pad <= rs.pad_target_m) {
      pad = std::min(rs.pad_target_m, pad + max_step);
      continue;
    }
    std::array<Eigen::Vector3d, 2> a, b;
    PadCapsules(T_world_tcp, rm.gripper, f, pad, &a, &b);
    double gap = 1e9;
    for (size_t p = 0; p < state->parts.size(); ++p) {
      const Eigen::Isometry3d T = PartPose(*state, static_cast<int>(p));
      if ((T.translation() - T_world_tcp.translation()).norm() > kFingerReachM) continue;
      const geometry::PointCollider& level =
          *assembly_.classes[static_cast<size_t>(assembly_.instances[p].part_class)].accurate;
      for (const auto& c : level.centres_m) {
        const Eigen::Vector3d s = T * c;
        for (int k = 0; k < 2; ++k)
          gap = std::min(gap,
                         SegmentDistance(s, a[static_cast<size_t>(k)], b[static_cast<size_t>(k)]) -
                             kPadRadiusM - level.radius_m);
      }
    }
    pad -= std::max(0.0, std::min({max_step, pad - rs.pad_target_m, gap - kPadStandoffM}));
  }
}

// Robot r's instructions due at its sample, until one makes it wait.
void SceneRobots::Issue(int r, SceneState* state) const {
  const SceneRobotModel& rm = model_.robots[static_cast<size_t>(r)];
  RobotState& rs = state->robots[static_cast<size_t>(r)];
  const v1::RobotTrack& track = *rm.track;
  while (!rs.waiting && rs.next_instruction < track.instructions_size() &&
         track.instructions(rs.next_instruction).sample() <= rs.sample) {
    const v1::Instruction& in = track.instructions(rs.next_instruction++);
    const double stroke = rm.gripper.stroke_m();
    if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE) {
      rs.commanded_width_m = in.width_m();
      rs.pad_target_m = std::max(0.0, (in.width_m() - kCloseSqueezeM) / 2);
      rs.waiting = true;
      rs.settle_ticks = -1;
    } else if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_OPEN) {
      rs.commanded_width_m = in.width_m();
      rs.pad_target_m = std::min(stroke, in.width_m()) / 2;
      rs.waiting = true;
      rs.settle_ticks = -1;
    } else if (in.kind() == v1::INSTRUCTION_KIND_SCREW) {
      rs.spindle_left_deg += in.turns() * 360;
    }
  }
}

void SceneRobots::Cycle(int r, bool hold, SceneState* state) {
  const SceneRobotModel& rm = model_.robots[static_cast<size_t>(r)];
  RobotState& rs = state->robots[static_cast<size_t>(r)];
  const v1::RobotTrack& track = *rm.track;
  if (!hold && rs.sample + 1 < track.samples_size()) {
    ++rs.sample;
    SetJoints(r, state);
    Issue(r, state);
  }
  if (rs.spindle_left_deg != 0) {
    const double step = robot::kSpindleTurnsPerS * 360 * model_.program.control_cycle_s();
    const double d =
        std::copysign(std::min(std::abs(rs.spindle_left_deg), step), rs.spindle_left_deg);
    rs.spindle_deg += d;
    rs.spindle_left_deg -= d;
    if (std::abs(rs.spindle_left_deg) < 1e-9) rs.spindle_left_deg = 0;
  }
  std::vector<Eigen::Isometry3d> poses = rm.kinematics->LinkPoses(JointsOf(rs));
  for (auto& T : poses) T = model_.T_world_cell * T;
  cycle_poses_[static_cast<size_t>(r)].push_back(std::move(poses));
}

void SceneRobots::SetJoints(int r, SceneState* state) {
  const SceneRobotModel& rm = model_.robots[static_cast<size_t>(r)];
  RobotState& rs = state->robots[static_cast<size_t>(r)];
  const auto& p = rm.track->samples(static_cast<int>(rs.sample)).position();
  rs.q.assign(p.begin(), p.end());
  for (size_t i = 0; i < rm.insertions.size(); ++i)
    if (rm.insertions[i].first == rs.sample) MeasureInsertion(r, static_cast<int>(i), *state);
  const Corrected& c = corrected_[static_cast<size_t>(r)];
  const int64_t k = rs.sample - c.first;
  if (c.insertion >= 0 && k >= 0 && k < static_cast<int64_t>(c.q.size())) {
    const Eigen::VectorXd& q = c.q[static_cast<size_t>(k)];
    rs.q.assign(q.data(), q.data() + q.size());
  }
}

// Closed, not waiting, its side driving a grasped body a threaded snap
// inserted, and the arm in a FINE segment (HoldsAcrossSnap).
bool SceneRobots::HoldsInserted(int r, const SceneState& state) const {
  const RobotState& rs = state.robots[static_cast<size_t>(r)];
  const bool closed = rs.pad_target_m < rs.pad_m[0] || rs.pad_target_m < rs.pad_m[1];
  if (!closed || rs.waiting) return false;
  const bool inserted =
      std::any_of(state.bodies.begin(), state.bodies.end(), [&](const BodyState& b) {
        return b.alive() && b.constrained && b.driver == rs.side &&
               b.grasp[static_cast<size_t>(rs.side)].grasped();
      });
  if (!inserted) return false;
  for (const v1::ProgramSegment& seg : model_.robots[static_cast<size_t>(r)].track->segments())
    if (seg.first_sample() <= rs.sample && rs.sample <= seg.last_sample())
      return seg.kind() == v1::SEGMENT_KIND_FINE;
  return false;
}

void SceneRobots::BeginTick(SceneState* state) {
  contacts_.clear();
  for (size_t r = 0; r < model_.robots.size(); ++r) {
    RobotState& rs = state->robots[r];
    const auto before = rs.pad_m;
    // The fingers move on an instruction (the controller waits then), and a
    // closed gripper goes on closing on what it holds, as a force-controlled
    // one does: a pad stays 0.3 mm off the part while the part stays, and
    // follows it when the part moves in the grip (an inserted bolt the
    // mate's snap moved across its axis). An open one stays open. While it
    // holds a part across its snap (HoldsAcrossSnap) the pads keep their
    // width: the snap set the part, fixed, up to the mate radius ahead of
    // the arm along its axis, and closing on what lies between the pads
    // then would close them onto the shank, narrower than the head the arm
    // is bringing them back to.
    rs.holds_inserted = HoldsInserted(static_cast<int>(r), *state);
    const bool closed = rs.pad_target_m < rs.pad_m[0] || rs.pad_target_m < rs.pad_m[1];
    if (rs.waiting || (closed && !rs.holds_inserted)) MoveFingers(static_cast<int>(r), state);
    if (rs.waiting) {
      const bool stopped =
          std::abs(rs.pad_m[0] - before[0]) < 1e-7 && std::abs(rs.pad_m[1] - before[1]) < 1e-7;
      if (rs.settle_ticks < 0 && stopped) rs.settle_ticks = kHysteresisFrames + 1;
      if (rs.settle_ticks > 0 && --rs.settle_ticks == 0) {
        rs.waiting = false;
        rs.settle_ticks = -1;
      }
    }
    cycle_poses_[r].clear();
  }
  // Each cycle: every robot's due instructions first, then whether the
  // tracks hold (any robot waiting), then all advance or none: a wait that
  // robot 0 meets does not leave robot 1 a sample ahead or behind (every
  // track at the same sample, as compiled).
  for (int k = 0; k < model_.cycles_per_tick; ++k) {
    for (size_t r = 0; r < model_.robots.size(); ++r) Issue(static_cast<int>(r), state);
    const bool hold = std::any_of(state->robots.begin(), state->robots.end(),
                                  [](const RobotState& s) { return s.waiting; });
    for (size_t r = 0; r < model_.robots.size(); ++r) Cycle(static_cast<int>(r), hold, state);
  }
  // Each gripper as its side's hand at the tick's end: pads as thumb and
  // index, no palm box; its hold across a snap as of the tick's sample
  // (which this tick's grasps read).
  for (size_t r = 0; r < model_.robots.size(); ++r) {
    const SceneRobotModel& rm = model_.robots[r];
    state->robots[r].holds_inserted = HoldsInserted(static_cast<int>(r), *state);
    const RobotState& rs = state->robots[r];
    HandGeometry g;
    g.T_world_palm = model_.T_world_cell * rm.kinematics->Fk(JointsOf(rs));
    for (int f = 0; f < 2; ++f) {
      std::array<Eigen::Vector3d, 2> a, b;
      PadCapsules(g.T_world_palm, rm.gripper, f, rs.pad_m[static_cast<size_t>(f)], &a, &b);
      for (int c = 0; c < 2; ++c) {
        const int bone = f * 4 + 2 + c;
        g.present[static_cast<size_t>(bone)] = true;
        g.radius_m[static_cast<size_t>(bone)] = kPadRadiusM;
        g.prev_m[static_cast<size_t>(bone)] = a[static_cast<size_t>(c)];
        g.next_m[static_cast<size_t>(bone)] = b[static_cast<size_t>(c)];
      }
    }
    state->hands[static_cast<size_t>(rs.side)] = g;
  }
}

void SceneRobots::PoseLinks(int substep) {
  for (size_t r = 0; r < links_.size(); ++r) {
    const auto& poses = cycle_poses_[r];
    if (poses.empty()) continue;
    const auto& at = poses[std::min(static_cast<size_t>(substep), poses.size() - 1)];
    for (size_t l = 0; l < links_[r].size(); ++l)
      if (links_[r][l]->rb) links_[r][l]->rb->setWorldTransform(ToBt(at[l]));
  }
}

void SceneRobots::NoteContact(const LinkContact& c) {
  for (LinkContact& o : contacts_)
    if (o.robot == c.robot && o.link == c.link && o.part == c.part) {
      o.depth_m = std::max(o.depth_m, c.depth_m);
      return;
    }
  contacts_.push_back(c);
}

void SceneRobots::CollectContacts(const SceneState& state) {
  btDispatcher* dispatcher = world_->engine()->getDispatcher();
  for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
    const btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
    const btCollisionObject* objects[2] = {m->getBody0(), m->getBody1()};
    for (int s = 0; s < 2; ++s) {
      const int tag = objects[s]->getUserIndex3();
      if (tag < 1) continue;
      const int body = world_->BodyIndexOf(objects[1 - s]);
      if (body < 0 || !state.bodies[static_cast<size_t>(body)].alive()) continue;
      for (int k = 0; k < m->getNumContacts(); ++k) {
        const btManifoldPoint& pt = m->getContactPoint(k);
        if (pt.getDistance() > -kContactSlopM) continue;
        // The compound child the point is on names the part: children are
        // the body's parts' fast spheres, in its parts' order.
        int child = s == 0 ? pt.m_index1 : pt.m_index0;
        int part = state.bodies[static_cast<size_t>(body)].parts[0];
        for (int p : state.bodies[static_cast<size_t>(body)].parts) {
          const int n =
              static_cast<int>(assembly_
                                   .classes[static_cast<size_t>(
                                       assembly_.instances[static_cast<size_t>(p)].part_class)]
                                   .fast->centres_m.size());
          if (child < n) {
            part = p;
            break;
          }
          child -= n;
        }
        NoteContact(LinkContact{(tag - 1) / kLinkTag, (tag - 1) % kLinkTag, part,
                                -static_cast<double>(pt.getDistance())});
      }
    }
  }
  // Link–table: hull vertices inside the table's box, depth below its top.
  const Eigen::AlignedBox3d inner(model_.table.min(),
                                  model_.table.max() - Eigen::Vector3d(0, kContactSlopM, 0));
  for (size_t r = 0; r < links_.size(); ++r) {
    const auto& hulls = model_.robots[r].hull_m;
    for (size_t l = 0; l < links_[r].size(); ++l) {
      if (!links_[r][l]->rb) continue;
      const btTransform& bt = links_[r][l]->rb->getWorldTransform();
      double depth = 0;
      for (const auto& v : hulls[l]) {
        const btVector3 w =
            bt * btVector3(static_cast<btScalar>(v.x()), static_cast<btScalar>(v.y()),
                           static_cast<btScalar>(v.z()));
        const Eigen::Vector3d p(w.x(), w.y(), w.z());
        if (inner.contains(p)) depth = std::max(depth, model_.table.max().y() - p.y());
      }
      if (depth > 0) NoteContact(LinkContact{static_cast<int>(r), static_cast<int>(l), -1, depth});
    }
  }
}

void SceneRobots::WriteFrame(const SceneState& state, v1::Frame* frame) const {
  for (size_t r = 0; r < model_.robots.size(); ++r) {
    const RobotState& rs = state.robots[r];
    v1::RobotJointState* j = frame->add_robots();
    j->set_robot(model_.robots[r].name);
    for (double q : rs.q) j->add_position(q);
    j->set_program_sample(rs.sample);
    j->set_gripper_width_m(rs.commanded_width_m);
  }
}

bool SceneRobots::done(const SceneState& state) const {
  for (size_t r = 0; r < model_.robots.size(); ++r) {
    const RobotState& rs = state.robots[r];
    const v1::RobotTrack& t = *model_.robots[r].track;
    if (rs.waiting || rs.spindle_left_deg != 0 || rs.next_instruction < t.instructions_size() ||
        rs.sample + 1 < t.samples_size())
      return false;
  }
  return true;
}

std::optional<Eigen::Quaterniond> SpindleTurn(const SceneState& state, int side,
                                              const Eigen::Vector3d& advance_axis) {
  for (const RobotState& r : state.robots)
    if (r.side == side)
      return Eigen::Quaterniond(Eigen::AngleAxisd(r.spindle_deg * M_PI / 180, advance_axis));
  return std::nullopt;
}

bool HoldsAcrossSnap(const SceneState& state, int side, int body) {
  const BodyState& b = state.bodies[static_cast<size_t>(body)];
  if (!b.alive() || !b.constrained || b.driver != side ||
      !b.grasp[static_cast<size_t>(side)].grasped())
    return false;
  return std::any_of(state.robots.begin(), state.robots.end(),
                     [&](const RobotState& r) { return r.side == side && r.holds_inserted; });
}

}  // namespace democap::scene
