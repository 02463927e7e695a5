// The robot stage of a robot run's tick (issue 13 item 4; docs/robot-run.md):
// a compiled RobotProgram executed in the physics scene. Each robot's links
// are kinematic Bullet bodies (one convex hull per URDF link, its visual
// meshes' vertices reduced by btShapeHull), placed by forward kinematics at
// every control cycle; a tick of 20 ms runs tick / cycle cycles (5 at 4 ms),
// one per Bullet substep (the run's PhysicsOptions.substeps), so every
// sample of the program is a pose the links take in the engine.
//
// The parallel gripper is, to the grasp rules, the hand of the robot's side
// (RobotState::side): its two finger pads are that hand's thumb and index
// finger (two capsules each, scene_state's HandGeometry), the TCP its palm
// pose. scene_contacts, the grasp classifier and its 5-frame hysteresis,
// the servo of scene_grasps, scene_mates and scene_screws then treat it as
// they treat a person's hand. The spindle turns the bolt the gripper holds
// (SpindleTurn, read by scene_screws).
//
// The controller: one sample per cycle; at a GRIPPER_CLOSE or GRIPPER_OPEN
// instruction it holds the arm until the fingers have stopped (on a part,
// or at the commanded width) and kHysteresisFrames + 1 ticks more (a
// gripper's in-position signal; the scene's grasp rule decides within
// them); a SCREW starts the spindle at kSpindleTurnsPerS while the arm goes
// on. Not thread-safe; one per scene, on its tick thread.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/robot_program.pb.h"
#include "democap/v1/scene.pb.h"
#include "server/common/status.h"
#include "server/robot/workcell_model.h"
#include "server/scene/assembly_model.h"
#include "server/scene/scene_state.h"
#include "server/scene/scene_world.h"

class btCollisionShape;
class btRigidBody;

namespace democap::scene {

// Finger pads (docs/robot-run.md): per finger two capsules of this radius
// across its width, from kPadLengthM behind the TCP to the TCP (the
// fingertip contact the grasp was taken from).
inline constexpr double kPadRadiusM = 0.004;
inline constexpr double kPadLengthM = 0.03;
// Each finger closes and opens at this speed (a Robotiq 2F-85's 150 mm/s)
// and stops this far short of the nearest part sphere (inside the 1 mm
// touch distance, so the pad counts as touching).
inline constexpr double kFingerSpeedM_S = 0.15;
inline constexpr double kPadStandoffM = 0.0003;
// A close is commanded this much narrower than the part's width, so the
// fingers close on the part (a gripper closing on nothing stops there).
inline constexpr double kCloseSqueezeM = 0.01;

// A threaded insertion the run's controller corrects on the run's state
// (docs/robot-run.md "The insertion: closed loop"): at `first` (the FINE
// segment into the mate) it measures the mating part and the held part in
// the gripper, compares them with what the compile assumed (the capture's),
// and moves the rest of the step's TCP by the difference: ramped in by a
// smoothstep from `first` to `full`, in full through `release` (the DEPART
// after the gripper opened), faded out by a smoothstep to `last`. Each
// corrected sample is the program's joints moved by damped least squares
// (the TCP's Jacobian) onto the corrected TCP. The program is not changed.
struct InsertionModel {
  int step = -1;                 // PlanStepRecord.index
  int mate = -1;                 // index into the assembly's mates
  int part_a = -1, part_b = -1;  // model instances: the mating part, the held part
  // The compile's: the mating part at the insertion (world), the held part
  // in the TCP (its kit pose in the TCP of the grasp's sample).
  Eigen::Isometry3d T_world_a_compiled = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_tcp_b_compiled = Eigen::Isometry3d::Identity();
  int64_t first = 0, full = 0, release = 0, last = 0;  // track samples
};

// The correction ramps in over this much of the insertion's travel (the
// airplane's bolt: its tip still 5 mm clear of the counterbore).
inline constexpr double kInsertionRampM = 0.005;
// Beyond these the controller does not correct (the part is not where a
// correction of a fine motion can reach: a real cell stops and reports).
inline constexpr double kMaxInsertionCorrectionM = 0.005;
inline constexpr double kMaxInsertionCorrectionDeg = 10;

// What the controller measured and did at an insertion.
struct InsertionCorrection {
  int robot = 0;
  int step = -1;
  int part_a = -1;  // the mating part (model instance)
  bool applied = false;
  std::string why_not;  // when not applied
  // The mating part from the compile's pose (its origin), the held part in
  // the TCP from the compile's, the TCP's correction at the fine segment's
  // end; distances in m, angles in degrees.
  double mating_m = 0, mating_deg = 0, grip_m = 0, grip_deg = 0, tcp_m = 0, tcp_deg = 0;
  double residual_m = 0, residual_deg = 0;  // worst TCP residual of the corrected samples
};

// One robot of a run: immutable.
struct SceneRobotModel {
  std::string name;
  const robot::RobotKinematics* kinematics = nullptr;  // the workcell's; outlives the scene
  democap::v1::GripperSpec gripper;
  int side = 1;  // the hand side its gripper takes: 0 left, 1 right
  const democap::v1::RobotTrack* track = nullptr;  // in RobotSceneModel::program
  // Per kinematics->link_names() link: its hull's vertices in the link frame
  // (empty: no mesh, no body).
  std::vector<std::vector<Eigen::Vector3d>> hull_m;
  std::vector<InsertionModel> insertions;  // in sample order
};

struct RobotSceneModel {
  democap::v1::RobotProgram program;
  Eigen::Isometry3d T_world_cell = Eigen::Isometry3d::Identity();  // fixture_pose⁻¹
  int cycles_per_tick = 5;
  std::vector<SceneRobotModel> robots;  // program.robots order
  // The table the run's parts rest on (link–table contacts), world frame.
  Eigen::AlignedBox3d table;
};

// The program's robots in `cell` (which must outlive the model). Sides:
// HAND_ROLE_LEFT takes the left hand, any other the right unless taken.
// InvalidArgument when the control cycle does not divide the 20 ms tick,
// a track names a robot the cell lacks or more than two robots would need
// a hand side.
Result<std::unique_ptr<RobotSceneModel>> MakeRobotSceneModel(
    const robot::WorkcellModel& cell, democap::v1::RobotProgram program,
    const Eigen::AlignedBox3d& table_world);

// The run's first robot states: each at its track's first sample, the
// gripper open to its stroke.
std::vector<RobotState> InitialRobotStates(const RobotSceneModel& model);

// A contact of a robot link with a part or the table in one tick.
struct LinkContact {
  int robot = 0;
  int link = 0;   // index into kinematics->link_names()
  int part = -1;  // model instance; -1 the table
  double depth_m = 0;
};

// The stage. Owns the links' Bullet bodies in `world`'s engine.
class SceneRobots {
 public:
  // `model` and `world` must outlive it; `state->robots` must be the
  // model's (InitialRobotStates or a state of a scene of this model).
  SceneRobots(const PhysicsAssemblyModel& assembly, const RobotSceneModel& model, SceneWorld* world,
              SceneState* state);
  ~SceneRobots();
  SceneRobots(const SceneRobots&) = delete;
  SceneRobots& operator=(const SceneRobots&) = delete;

  // Before the tick's substeps: moves the fingers, runs the controller's
  // cycles of this tick (instructions, spindle) and writes state->robots
  // and each gripper's geometry into state->hands[side] (its pose at the
  // tick's end, which the grasp servo's goal is taken from).
  void BeginTick(SceneState* state);
  // Before substep k: the links' kinematic poses at that cycle's sample.
  void PoseLinks(int substep);
  // After substep k: link–part contacts from the engine's manifolds
  // (penetrating points only) and link–table contacts (hull vertices inside
  // the table's box) into contacts().
  void CollectContacts(const SceneState& state);
  // After the other stages: Frame.robots.
  void WriteFrame(const SceneState& state, democap::v1::Frame* frame) const;

  // This tick's contacts, one per (robot, link, part), the deepest.
  const std::vector<LinkContact>& contacts() const { return contacts_; }
  // Every robot at its track's last sample, gripper and spindle idle.
  bool done(const SceneState& state) const;
  // Robot r's link poses (world, LinkPoses' order) at each control cycle
  // of this tick, as the link bodies took them (scene_robots_contact.h).
  const std::vector<std::vector<Eigen::Isometry3d>>& cycle_poses(int r) const {
    return cycle_poses_[static_cast<size_t>(r)];
  }
  // The insertions measured so far, in the order measured.
  const std::vector<InsertionCorrection>& corrections() const { return corrections_; }

 private:
  struct Link;
  // Robot r's insertion correction in progress: the corrected joints of
  // samples [first, last] of `insertion`.
  struct Corrected {
    int insertion = -1;
    int64_t first = 0;
    std::vector<Eigen::VectorXd> q;
  };
  void MoveFingers(int r, SceneState* state) const;
  // RobotState::holds_inserted of robot r now (HoldsAcrossSnap below).
  bool HoldsInserted(int r, const SceneState& state) const;
  // At an insertion's first sample: measure, solve its samples (scene_robots_insertion.cc).
  void MeasureInsertion(int r, int insertion, const SceneState& state);
  // The joints of robot r at its current sample: the track's, or the corrected ones.
  void SetJoints(int r, SceneState* state);
  // Robot r's instructions due at its sample (a gripper's makes it wait).
  void Issue(int r, SceneState* state) const;
  // One control cycle of robot r: the next sample unless `hold` (a robot
  // waits; decided once for all robots, so the tracks stay aligned).
  void Cycle(int r, bool hold, SceneState* state);
  void NoteContact(const LinkContact& c);

  const PhysicsAssemblyModel& assembly_;
  const RobotSceneModel& model_;
  SceneWorld* const world_;
  std::vector<std::vector<std::unique_ptr<Link>>> links_;  // per robot, per link
  // Per robot, per cycle of this tick: T_world_link of every link.
  std::vector<std::vector<std::vector<Eigen::Isometry3d>>> cycle_poses_;
  std::vector<LinkContact> contacts_;
  std::vector<Corrected> corrected_;  // per robot
  std::vector<InsertionCorrection> corrections_;
};

// What the spindle of the robot holding `side` has turned the held part by
// about `advance_axis` (world, unit) since the run began, as a rotation;
// nullopt when no robot has that side (the hand's own rotation alone then
// drives a bolt, scene_screws).
std::optional<Eigen::Quaterniond> SpindleTurn(const SceneState& state, int side,
                                              const Eigen::Vector3d& advance_axis);

// The run's one exception to the contact rule of a grasp (docs/robot-run.md
// "The gripper: a snap of the held part"): whether the closed gripper of
// the robot on `side` keeps its hold on `body` whatever its pads touch this
// tick. True while the robot's RobotState::holds_inserted is set: its
// gripper closed and not waiting, its side driving a grasped body that a
// threaded mate's snap has set on its entry pose (constrained, its screw
// not done), and the arm still in a FINE segment (the motion into that
// mate). The snap moved the part up to the mate radius along its axis in
// the grip, ahead of the decelerating arm; the hold lasts until the arm has
// finished the insertion to the entry, where the part sits in the grip as
// compiled, and from then the contact rule decides again (a pad off the
// part for 5 ticks releases it: SLIPPED). False without robots (a capture).
bool HoldsAcrossSnap(const SceneState& state, int side, int body);

}  // namespace democap::scene
