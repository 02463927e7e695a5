// Re-parameterisation of a trajectory by equal arc length (workcell paper
// §5.1: "reparameterizing the filtered hand motion to obtain an equal arc
// length representation of the path", which separates the geometry of the
// fine-motion strategy from the speed the human performed it at).
#pragma once

#include <vector>

#include "server/analysis/timed_pose.h"
#include "server/common/status.h"

namespace democap::analysis {

// One sample of the re-parameterised path.
struct ArcSample {
  double s_m = 0;  // arc length from the start of the path
  double t_s = 0;  // when the demonstration passed here (the time parameterisation)
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  Eigen::Vector3d velocity_m_s = Eigen::Vector3d::Zero();  // of the position, from the timed input
};

// Cumulative arc length of the positions: out[0] = 0, out[k] = out[k-1] + |p_k − p_{k−1}|.
std::vector<double> CumulativeArcLength(const Trajectory& path);

// Resamples `path` at intervals + 1 points equally spaced in arc length along
// its polyline (positions interpolated linearly, orientations by slerp, time
// linearly), first and last sample at the path's ends. On a path sampled
// finely against its curvature (a filtered 50 Hz demonstration) consecutive
// samples are then equidistant in space too. Velocities are the central
// differences of the timed input interpolated at each sample's time.
// InvalidArgument for fewer than 2 samples, decreasing times or intervals < 1;
// FailedPrecondition when the path has zero length (nothing to resample).
Result<std::vector<ArcSample>> ResampleByArcLength(const Trajectory& path, int intervals);

}  // namespace democap::analysis
