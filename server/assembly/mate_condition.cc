#include "server/assembly/mate_condition.h"

#include <cmath>
#include <numbers>
#include <sstream>
#include <utility>

namespace democap::assembly {
namespace {

// atan2 of |u×v| and u·v: accurate near 0° and 180°, where acos of the dot
// product loses half its digits.
double AngleDeg(const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
  return std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / std::numbers::pi;
}

std::string Format(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

}  // namespace

MateCheck CheckMate(const Eigen::Isometry3d& T_world_a, const Eigen::Isometry3d& T_world_b,
                    const Eigen::Isometry3d& T_a_b_desired, const MateThresholds& thresholds) {
  const Eigen::Isometry3d T_a_b = T_world_a.inverse(Eigen::Isometry) * T_world_b;
  const Eigen::Matrix3d R = T_a_b.linear();
  const Eigen::Matrix3d R_desired = T_a_b_desired.linear();
  MateCheck check;
  check.beta_deg = AngleDeg(R.col(1), R_desired.col(1));
  check.gamma_deg = AngleDeg(R.col(2), R_desired.col(2));
  check.distance_m = (T_a_b_desired.translation() - T_a_b.translation()).norm();
  check.y_ok = check.beta_deg <= thresholds.theta1_deg;
  check.z_ok = check.gamma_deg <= thresholds.theta2_deg;
  check.position_ok = check.distance_m <= thresholds.radius_m;
  return check;
}

MateThresholds ThresholdsOf(const democap::v1::MateSpec& mate) {
  MateThresholds t;
  if (mate.theta1_deg() != 0) t.theta1_deg = mate.theta1_deg();
  if (mate.theta2_deg() != 0) t.theta2_deg = mate.theta2_deg();
  if (mate.radius_m() != 0) t.radius_m = mate.radius_m();
  return t;
}

Status ValidateThresholds(const democap::v1::MateSpec& mate) {
  for (const auto& [field, value] :
       {std::pair{"theta1_deg", mate.theta1_deg()}, std::pair{"theta2_deg", mate.theta2_deg()}}) {
    if (!std::isfinite(value) || value < 0 || value > 180) {
      return InvalidArgument(std::string(field) + ": must be in [0, 180] degrees, got " +
                             Format(value));
    }
  }
  if (!std::isfinite(mate.radius_m()) || mate.radius_m() < 0) {
    return InvalidArgument("radius_m: must be finite and >= 0 (0: 0.01), got " +
                           Format(mate.radius_m()));
  }
  return Status::Ok();
}

}  // namespace democap::assembly
