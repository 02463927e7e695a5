// Between steps (issue 12 item 7; workcell paper §5.2 leaves the path to a
// planner): a straight line in joint space from one configuration to the
// next, rest to rest, timed by a trapezoid on the path parameter within
// each joint's velocity (a fraction of the URDF's) and acceleration, and
// slowed until the TCP keeps the tool's speed limit too. Not collision-
// checked: the program marks it "gross, not collision-checked".
#pragma once

#include <vector>

#include <Eigen/Core>

#include "server/common/status.h"
#include "server/robot/kinematics.h"

namespace democap::robot {

struct GrossMotionSettings {
  double cycle_s = 0.004;
  double max_tool_speed_m_s = 0.25;
  double max_tool_accel_m_s2 = 1.0;
  double joint_speed_fraction = 0.5;  // of each joint's URDF velocity limit
  double joint_accel_time_s = 0.25;   // from rest to that speed (joint acceleration)
};

// Samples every cycle from q0 (index 0) to q1 (last). InvalidArgument for
// mismatched sizes or configurations outside the limits (names the joint).
Result<std::vector<Eigen::VectorXd>> JointSpaceMove(const RobotKinematics& robot,
                                                    const Eigen::VectorXd& q0,
                                                    const Eigen::VectorXd& q1,
                                                    const GrossMotionSettings& settings);

}  // namespace democap::robot
