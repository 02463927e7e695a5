#include "server/analysis/arc_length.h"

#include <algorithm>
#include <string>

namespace democap::analysis {
namespace {

std::vector<Eigen::Vector3d> Velocities(const Trajectory& path) {
  const size_t n = path.size();
  std::vector<Eigen::Vector3d> v(n, Eigen::Vector3d::Zero());
  for (size_t k = 0; k < n; ++k) {
    const size_t a = k == 0 ? 0 : k - 1;
    const size_t b = k + 1 == n ? n - 1 : k + 1;
    const double dt = path[b].t_s - path[a].t_s;
    if (dt > 0) v[k] = (path[b].T.translation() - path[a].T.translation()) / dt;
  }
  return v;
}

}  // namespace

std::vector<double> CumulativeArcLength(const Trajectory& path) {
  std::vector<double> s(path.size(), 0.0);
  for (size_t k = 1; k < path.size(); ++k) {
    s[k] = s[k - 1] + (path[k].T.translation() - path[k - 1].T.translation()).norm();
  }
  return s;
}

Result<std::vector<ArcSample>> ResampleByArcLength(const Trajectory& path, int intervals) {
  if (path.size() < 2) return InvalidArgument("arc length: a path needs at least 2 samples");
  if (intervals < 1)
    return InvalidArgument("arc length: intervals " + std::to_string(intervals) + " < 1");
  for (size_t k = 1; k < path.size(); ++k) {
    if (path[k].t_s < path[k - 1].t_s) {
      return InvalidArgument("arc length: sample " + std::to_string(k) +
                             " is earlier than the previous one");
    }
  }
  const std::vector<double> s = CumulativeArcLength(path);
  const double length = s.back();
  if (!(length > 0)) return FailedPrecondition("arc length: the path has zero length");
  const std::vector<Eigen::Vector3d> v = Velocities(path);

  std::vector<ArcSample> out(static_cast<size_t>(intervals) + 1);
  size_t seg = 0;  // path[seg] .. path[seg + 1] holds the current target
  for (int i = 0; i <= intervals; ++i) {
    const double target = i == intervals ? length : length * i / intervals;
    while (seg + 2 < path.size() && s[seg + 1] < target) ++seg;
    while (seg + 2 < path.size() && s[seg + 1] <= s[seg]) ++seg;  // skip pauses
    const double span = s[seg + 1] - s[seg];
    const double u = span > 0 ? std::clamp((target - s[seg]) / span, 0.0, 1.0) : 0.0;
    const TimedPose& a = path[seg];
    const TimedPose& b = path[seg + 1];
    ArcSample& o = out[static_cast<size_t>(i)];
    o.s_m = target;
    o.t_s = a.t_s + u * (b.t_s - a.t_s);
    o.T = Eigen::Isometry3d::Identity();
    o.T.translation() = (1 - u) * a.T.translation() + u * b.T.translation();
    o.T.linear() = Eigen::Quaterniond(a.T.rotation())
                       .slerp(u, Eigen::Quaterniond(b.T.rotation()))
                       .toRotationMatrix();
    o.velocity_m_s = (1 - u) * v[seg] + u * v[seg + 1];
  }
  return out;
}

}  // namespace democap::analysis
