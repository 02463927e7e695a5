// A plan's screw operation (axis, turns, pitch) as robot motion (issue 12
// item 6; docs/robot.md "Screwing"): the tool advances along the axis by
// pitch·θ/360° while θ turns about it. By the last joint when its axis is
// the screw's (within 1°, the TCP within 1 mm of it) and the turns fit in
// its remaining range from the configuration at the start, tracked as a
// fine motion (a pure roll of the last joint); otherwise, when the gripper
// has a spindle, by a SCREW spindle instruction while the arm only
// advances, at kSpindleTurnsPerS; otherwise an error.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"
#include "server/robot/kinematics.h"

namespace democap::robot {

inline constexpr double kSpindleTurnsPerS = 2.0;   // a small nutrunner's rate
inline constexpr double kScrewWaypointDeg = 10.0;  // path points along a last-joint screw

struct ScrewMotion {
  bool by_last_joint = false;
  std::string joint;                         // the last joint's name when by_last_joint
  std::vector<Eigen::Isometry3d> waypoints;  // TCP set points, cell frame, after the start
  double duration_s = 0;                     // spindle: |turns| / kSpindleTurnsPerS
  std::string reason;                        // why this way, for the segment's note
};

// `axis_cell`: unit, the sense of advance; `turns` signed about it (right
// hand). FailedPrecondition naming the step, the joint, its range and the
// angle needed when neither way works. Pure; any thread.
Result<ScrewMotion> PlanScrew(const RobotKinematics& robot, const Eigen::VectorXd& q_start,
                              const Eigen::Vector3d& axis_cell, double turns, double pitch_m,
                              const democap::v1::GripperSpec& gripper, int step);

}  // namespace democap::robot
