// The plain trajectory types the demonstration-analysis algorithms share.
#pragma once

#include <vector>

#include <Eigen/Geometry>

namespace democap::analysis {

// One sample of a rigid trajectory: session time and the pose of the tracked
// frame (the gripper, i.e. the palm) in some reference frame, T_ref_gripper.
struct TimedPose {
  double t_s = 0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
};

using Trajectory = std::vector<TimedPose>;

}  // namespace democap::analysis
