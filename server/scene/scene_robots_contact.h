// Robot–robot contact in a run (issue 13 item 4; docs/robot-run.md "Two
// robots"). The run's Bullet link bodies meet parts only (their collision
// group), so two robots' links are checked against each other here, with
// FCL 0.7 on the geometry the compile proves them apart with
// (server/robot/collision_world.cc): per URDF link one OBBRSS BVH of its
// merged visual meshes (link frame), and the gripper body
// (robot::GripperBox) on the flange. Checked at every control cycle of a
// tick, at the link poses the run's kinematic bodies take in that cycle
// (SceneRobots::cycle_poses): world AABBs first, the meshes only where they
// overlap. A robot's own links are not checked against each other here
// (the compile proves them apart; its adjacent links overlap by design).
// Not thread-safe (the FCL objects' poses change); one per run, on its
// tick thread.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "server/scene/scene_robots.h"

namespace democap::scene {

// Two robots' bodies touching in one control cycle (or the deepest of a
// tick's cycles). robot < other; a body is an index into BodyName's list.
struct RobotRobotContact {
  int robot = 0, body = 0;
  int other = 0, other_body = 0;
  double depth_m = 0;  // FCL's deepest triangle-pair penetration (0: touching)
};

class RobotPairContacts {
 public:
  // Builds its own bodies of `model`'s robots (no reference to `model` is
  // kept). With fewer than two robots it checks nothing.
  explicit RobotPairContacts(const RobotSceneModel& model);
  ~RobotPairContacts();
  RobotPairContacts(const RobotPairContacts&) = delete;
  RobotPairContacts& operator=(const RobotPairContacts&) = delete;

  // Every touching pair of bodies of two different robots with robot r's
  // links at poses[r] (T_world_link in link_names() order, LinkPoses').
  std::vector<RobotRobotContact> Check(
      const std::vector<const std::vector<Eigen::Isometry3d>*>& poses);
  // Check at each control cycle of the tick `robots` has just run: one
  // entry per pair of bodies, the deepest, in first-seen order.
  std::vector<RobotRobotContact> CheckTick(const SceneRobots& robots);

  // A body's name: its URDF link's, or "gripper" for the gripper body.
  const std::string& BodyName(int robot, int body) const;
  // Configurations checked so far (Check calls that ran), and mesh
  // (narrowphase) checks: pairs whose world AABBs overlapped.
  int64_t cycles_checked() const { return cycles_; }
  int64_t narrowphase_checks() const { return narrowphase_; }

 private:
  struct Body;
  std::vector<std::vector<std::unique_ptr<Body>>> bodies_;  // per robot
  int64_t cycles_ = 0;
  int64_t narrowphase_ = 0;
};

}  // namespace democap::scene
