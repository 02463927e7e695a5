// Minimum-jerk reaching (Flash & Hogan 1985): a point-to-point movement of
// the hand follows s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ of the normalised time τ, which
// starts and ends at rest with zero acceleration. Orientation follows the
// same profile along the shortest rotation (slerp).
#pragma once

#include <Eigen/Geometry>
#include <algorithm>

namespace democap::synthetic {

// The progress s ∈ [0, 1] at normalised time tau (clamped to [0, 1]).
inline double MinimumJerk(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  return t * t * t * (10 + t * (-15 + 6 * t));
}
// ds/dτ and d²s/dτ² (zero at both ends).
inline double MinimumJerkVelocity(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  return 30 * t * t * (1 - t) * (1 - t);
}
inline double MinimumJerkAcceleration(double tau) {
  const double t = std::clamp(tau, 0.0, 1.0);
  return 60 * t * (1 - t) * (1 - 2 * t);
}

// The pose between `from` and `to` at normalised time tau: position along
// the straight line, orientation by slerp, both with minimum-jerk progress.
inline Eigen::Isometry3d MinimumJerkPose(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to,
                                         double tau) {
  const double s = MinimumJerk(tau);
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = from.translation() + s * (to.translation() - from.translation());
  const Eigen::Quaterniond qa(from.rotation()), qb(to.rotation());
  out.linear() = qa.slerp(s, qb).normalized().toRotationMatrix();
  return out;
}

}  // namespace democap::synthetic
