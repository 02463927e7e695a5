// SceneState: everything of a session's scene that changes from tick to
// tick, as one copyable value (the mjData of STYLE.md's mjModel/mjData
// split; the model is the shared, immutable PhysicsAssemblyModel). Each
// stage of PhysicsScene::Step (scene_*.h) reads the model and writes named
// fields of this state; the Bullet world (SceneWorld) is the engine that
// advances the bodies' poses and velocities, which are read back into the
// state after every substep and every change made to the engine.
//
// What is not in it: Bullet's contact manifolds (their warm-start impulses)
// and the order of its collision objects, which the engine keeps between
// ticks; a world rebuilt from a state is deterministic but need not continue
// bit for bit like the world the state was taken from (docs/physics.md,
// "Scene state").
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/scene.pb.h"
#include "server/assembly/order_state.h"
#include "server/assembly/screw_joint.h"
#include "server/core/hand_mapping.h"
#include "server/scene/grasp_classifier.h"

namespace democap::scene {

inline constexpr int kBonesPerHand = 21;  // 5 digits x 4 bones, then the palm
inline constexpr int kPalmBone = 20;
inline constexpr int kPalmFinger = 5;  // democap.v1.Finger of the palm
// Bone i of digit i / 4 (thumb..pinky); the last one is the palm.
inline int FingerOfBone(int bone) { return bone == kPalmBone ? kPalmFinger : bone / 4; }

// A tracked hand as collision geometry (scene_hands): bones are capsules
// between their joints, the palm a box. A bone missing from a tick's sample
// keeps the geometry it last had.
struct HandGeometry {
  std::array<bool, kBonesPerHand> present{};
  std::array<double, kBonesPerHand> radius_m{};
  std::array<Eigen::Vector3d, kBonesPerHand> prev_m, next_m;  // bone joints, world
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  Eigen::Vector3d palm_half_m = Eigen::Vector3d::Zero();
  HandGeometry() {
    prev_m.fill(Eigen::Vector3d::Zero());
    next_m.fill(Eigen::Vector3d::Zero());
  }
};

struct PartState {
  int body = -1;  // index into SceneState::bodies
  Eigen::Isometry3d T_body_part = Eigen::Isometry3d::Identity();
};

// One rigid body: a part alone or parts assembled into one. Bodies are never
// erased: a merged-away body stays, with no parts, so indices are stable.
struct BodyState {
  std::vector<int> parts;  // the first is the root, whose name the frame reports
  // Principal frame at the centre of mass, and velocities, world frame: the
  // engine's values as read back (scene_world). engine_pose is the engine's
  // own single-precision transform (basis row-major, then origin), which
  // T_world_body is computed from; a world built from the state is given it,
  // so poses carry over bit for bit.
  std::array<float, 12> engine_pose{1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  Eigen::Isometry3d T_world_body = Eigen::Isometry3d::Identity();
  Eigen::Vector3d v_m_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d w_rad_s = Eigen::Vector3d::Zero();
  // The engine's sleep bookkeeping (Bullet's activation state and the time
  // the body has been still), which decides whether a resting body moves.
  int activation = 1;
  float deactivation_time_s = 0;
  double mass_kg = 0;
  Eigen::Vector3d inertia_kg_m2 = Eigen::Vector3d::Zero();  // principal moments
  std::array<GraspHysteresis, 2> grasp;                     // 0 left, 1 right
  int driver = -1;  // side whose palm the body follows, -1 free
  Eigen::Isometry3d T_palm_body = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d target_prev = Eigen::Isometry3d::Identity();  // servo goal, last tick
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();       // servo goal, this tick
  bool fixed = false;         // held still while a bolt is screwed into it
  bool constrained = false;   // a bolt on its hole axis: posed by its screw
  std::string last_guidance;  // arrow targets last tick, for GUIDANCE events

  bool alive() const { return !parts.empty(); }
  bool grasped() const { return grasp[0].grasped() || grasp[1].grasped(); }
};

// A bolt inserted in its hole and being driven (scene_screws).
struct ScrewState {
  int mate = 0;  // index into the model's mates
  assembly::ScrewJoint joint;
  double reported_deg = 0;                        // rotation at the last SCREW_PROGRESS event
  std::optional<Eigen::Quaterniond> driver_prev;  // orientation of what turns it, last tick
  bool join_refused = false;  // home, but the order refused the join (ERROR raised once)
};

// One robot of a robot run (scene_robots.h): where its controller is in the
// program, its joints, gripper and spindle.
struct RobotState {
  int side = 1;                  // the hand side its gripper takes (0 left, 1 right)
  int64_t sample = 0;            // the track sample the arm is at
  int next_instruction = 0;      // the track's first instruction not yet issued
  std::vector<double> q;         // joints at `sample` (the track's)
  double commanded_width_m = 0;  // the last gripper instruction's width (stroke at the start)
  std::array<double, 2> pad_m{};  // thumb (TCP −y), finger (+y): each pad's inner face from the TCP
  double pad_target_m = 0;        // where each pad is going
  bool waiting = false;           // the arm held on a gripper instruction
  int settle_ticks = -1;          // ticks still waited once the fingers stopped; -1 while they move
  double spindle_deg = 0;         // turned since the run began, signed
  double spindle_left_deg = 0;    // still to turn, signed
  // The gripper holds a part a threaded mate's snap inserted, across the
  // rest of the insertion (scene_robots.h HoldsAcrossSnap).
  bool holds_inserted = false;
};

struct SceneState {
  std::vector<PartState> parts;  // per model instance
  std::vector<BodyState> bodies;
  std::array<std::optional<HandGeometry>, 2> hands;  // this tick's, 0 left, 1 right
  std::optional<assembly::OrderState> order;         // absent when there are no mates
  std::vector<bool> mate_was_satisfied;  // per model mate: for REFUSED once per approach
  std::vector<ScrewState> screws;
  std::string last_tutorial;
  std::vector<RobotState> robots;                      // a robot run's; empty otherwise
  std::optional<core::HandMappingState> hand_mapping;  // absent: virtual hands = tracked

  // The canonical byte encoding of every field above, in declaration order:
  // integers as 8-byte little-endian, doubles and floats by their IEEE bits
  // (so -0 differs from 0 and NaNs by payload), bools as one byte, strings
  // and containers length-prefixed, optionals by a presence byte, Eigen
  // values by their coefficients (an isometry as its 4x4 matrix's top three
  // rows, column-major); robots only when there are any and the hand
  // mapping only when there is one (so a capture without them encodes as it
  // did before robot runs and hand mappings). OrderState's sets are ordered, so the encoding
  // never depends on pointer values or hash-table order.
  std::string Encode() const;
  // FNV-1a (64-bit) of Encode(): stable across runs, builds and machines
  // with IEEE doubles.
  uint64_t Hash() const;
  // Equal encodings.
  bool operator==(const SceneState& other) const;
};

inline Eigen::Isometry3d PartPose(const SceneState& s, int part) {
  const PartState& p = s.parts[part];
  return s.bodies[p.body].T_world_body * p.T_body_part;
}

democap::v1::GraspHolder Holder(const SceneState& s, int part);

}  // namespace democap::scene
