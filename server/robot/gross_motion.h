// The timing of one straight joint-space piece of a gross move (issue 12
// item 7): rest to rest, a trapezoid on the path parameter within each
// joint's velocity (a fraction of the URDF's) and acceleration, slowed
// until the TCP keeps the tool's speed limit too. Not a path planner: the
// compile's gross moves are planned in C-space (cspace_planner.h, which
// times each piece of its collision-free path with this).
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
