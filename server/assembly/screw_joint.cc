#include "server/assembly/screw_joint.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

namespace democap::assembly {

Result<ScrewJoint> ScrewJoint::Make(double pitch_m, double thread_length_m) {
  for (const auto& [name, value] :
       {std::pair{"pitch_m", pitch_m}, std::pair{"thread_length_m", thread_length_m}}) {
    if (!std::isfinite(value) || value <= 0) {
      std::ostringstream msg;
      msg << name << ": must be finite and > 0, got " << value;
      return InvalidArgument(msg.str());
    }
  }
  ScrewJoint joint(pitch_m, thread_length_m);
  if (!std::isfinite(joint.theta_max_deg_)) {
    return InvalidArgument("thread_length_m: too many turns for the pitch");
  }
  return joint;
}

ScrewJoint::ScrewJoint(double pitch_m, double thread_length_m)
    : pitch_m_(pitch_m),
      thread_length_m_(thread_length_m),
      theta_max_deg_(360.0 * thread_length_m / pitch_m) {}

void ScrewJoint::Rotate(double dtheta_deg) {
  if (!std::isfinite(dtheta_deg)) return;
  theta_deg_ = std::clamp(theta_deg_ + dtheta_deg, 0.0, theta_max_deg_);
}

double ScrewJoint::advance_m() const {
  // The rotation is accumulated rather than the advance, so whole degrees add
  // exactly (360° is exactly one pitch).
  const double advance = pitch_m_ * (theta_deg_ / 360.0);
  return advance >= thread_length_m_ - kDoneTolerance_m ? thread_length_m_ : advance;
}

double TwistAboutAxisDeg(const Eigen::Quaterniond& from, const Eigen::Quaterniond& to,
                         const Eigen::Vector3d& axis) {
  const double n = axis.norm();
  if (!(n > 0) || !std::isfinite(n)) return 0;
  const Eigen::Vector3d a = axis / n;
  Eigen::Quaterniond q = to.normalized() * from.normalized().conjugate();
  if (q.w() < 0) q.coeffs() = -q.coeffs();  // same rotation, angle in [0, 180]
  // Twist: the vector part projected on the axis, with w. Its angle is
  // 2·atan2(v·a, w), here in [−180, 180] since w ≥ 0.
  const double s = q.vec().dot(a);
  if (s == 0 && q.w() == 0) return 0;  // a half turn about a perpendicular axis
  double deg = 2.0 * std::atan2(s, q.w()) * 180.0 / std::numbers::pi;
  if (deg <= -180.0) deg = 180.0;
  return deg;
}

}  // namespace democap::assembly
