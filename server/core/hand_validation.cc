#include "server/core/hand_validation.h"

#include <cmath>
#include <cstdio>
#include <string>

namespace democap::core {
namespace {

using democap::v1::Hand;
using democap::v1::Quat;
using democap::v1::Vec3;

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

Status Bad(const std::string& field, const std::string& why) {
  return InvalidArgument(field + ": " + why);
}

Status CheckFinite(const std::string& field, double v) {
  if (!std::isfinite(v)) return Bad(field, "not a finite number (" + Fmt(v) + ")");
  return Status::Ok();
}

Status CheckVec(const std::string& field, const Vec3& v, double max_abs) {
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".x", v.x()));
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".y", v.y()));
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".z", v.z()));
  double m = std::max({std::abs(v.x()), std::abs(v.y()), std::abs(v.z())});
  if (m > max_abs)
    return Bad(field, "out of range (|component| " + Fmt(m) + " > " + Fmt(max_abs) + ")");
  return Status::Ok();
}

Status CheckUnitVec(const std::string& field, const Vec3& v, double tol) {
  DEMOCAP_RETURN_IF_ERROR(CheckVec(field, v, 2.0));
  double n = std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z());
  if (std::abs(n - 1.0) > tol) return Bad(field, "not a unit vector (norm " + Fmt(n) + ")");
  return Status::Ok();
}

Status CheckQuat(const std::string& field, const Quat& q, double tol) {
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".w", q.w()));
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".x", q.x()));
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".y", q.y()));
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field + ".z", q.z()));
  double n = std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z());
  if (std::abs(n - 1.0) > tol) return Bad(field, "not a unit quaternion (norm " + Fmt(n) + ")");
  return Status::Ok();
}

Status CheckRange(const std::string& field, double v, double lo, double hi) {
  DEMOCAP_RETURN_IF_ERROR(CheckFinite(field, v));
  if (v < lo || v > hi) return Bad(field, Fmt(v) + " outside [" + Fmt(lo) + ", " + Fmt(hi) + "]");
  return Status::Ok();
}

Status CheckHand(const std::string& f, const Hand& h, const HandLimits& lim) {
  if (h.side() != democap::v1::HAND_SIDE_LEFT && h.side() != democap::v1::HAND_SIDE_RIGHT)
    return Bad(f + ".side", "must be HAND_SIDE_LEFT or HAND_SIDE_RIGHT");
  if (!h.has_palm_position_m()) return Bad(f + ".palm_position_m", "missing");
  if (!h.has_palm_orientation()) return Bad(f + ".palm_orientation", "missing");
  DEMOCAP_RETURN_IF_ERROR(
      CheckVec(f + ".palm_position_m", h.palm_position_m(), lim.max_abs_position_m));
  DEMOCAP_RETURN_IF_ERROR(
      CheckQuat(f + ".palm_orientation", h.palm_orientation(), lim.unit_tolerance));
  DEMOCAP_RETURN_IF_ERROR(
      CheckVec(f + ".palm_velocity_m_s", h.palm_velocity_m_s(), lim.max_speed_m_s));
  if (h.has_palm_normal())
    DEMOCAP_RETURN_IF_ERROR(CheckUnitVec(f + ".palm_normal", h.palm_normal(), lim.unit_tolerance));
  if (h.has_direction())
    DEMOCAP_RETURN_IF_ERROR(CheckUnitVec(f + ".direction", h.direction(), lim.unit_tolerance));
  DEMOCAP_RETURN_IF_ERROR(CheckRange(f + ".grab_strength", h.grab_strength(), 0, 1));
  DEMOCAP_RETURN_IF_ERROR(CheckRange(f + ".pinch_strength", h.pinch_strength(), 0, 1));
  DEMOCAP_RETURN_IF_ERROR(CheckRange(f + ".confidence", h.confidence(), 0, 1));
  DEMOCAP_RETURN_IF_ERROR(
      CheckRange(f + ".palm_width_m", h.palm_width_m(), 0, lim.max_palm_width_m));
  DEMOCAP_RETURN_IF_ERROR(CheckRange(f + ".time_visible_s", h.time_visible_s(), 0, 1e9));
  if (h.digits_size() != 5)
    return Bad(f + ".digits",
               "must have exactly 5 digits (thumb..pinky), got " + std::to_string(h.digits_size()));
  for (int d = 0; d < 5; ++d) {
    const std::string fd = f + ".digits[" + std::to_string(d) + "]";
    const auto& digit = h.digits(d);
    if (digit.bones_size() != 4)
      return Bad(fd + ".bones", "must have exactly 4 bones (metacarpal..distal), got " +
                                    std::to_string(digit.bones_size()));
    for (int b = 0; b < 4; ++b) {
      const std::string fb = fd + ".bones[" + std::to_string(b) + "]";
      const auto& bone = digit.bones(b);
      DEMOCAP_RETURN_IF_ERROR(
          CheckVec(fb + ".prev_joint_m", bone.prev_joint_m(), lim.max_abs_position_m));
      DEMOCAP_RETURN_IF_ERROR(
          CheckVec(fb + ".next_joint_m", bone.next_joint_m(), lim.max_abs_position_m));
      DEMOCAP_RETURN_IF_ERROR(CheckRange(fb + ".width_m", bone.width_m(), 0, lim.max_bone_width_m));
      DEMOCAP_RETURN_IF_ERROR(CheckQuat(fb + ".rotation", bone.rotation(), lim.unit_tolerance));
    }
  }
  return Status::Ok();
}

}  // namespace

Status ValidateHandFrame(const democap::v1::HandFrame& frame, const HandLimits& limits) {
  if (frame.hands_size() > 2)
    return Bad("hands", "at most 2 hands per frame, got " + std::to_string(frame.hands_size()));
  for (int i = 0; i < frame.hands_size(); ++i) {
    DEMOCAP_RETURN_IF_ERROR(CheckHand("hands[" + std::to_string(i) + "]", frame.hands(i), limits));
  }
  if (frame.hands_size() == 2 && frame.hands(0).side() == frame.hands(1).side())
    return Bad("hands[1].side", "two hands with the same side in one frame");
  if (frame.has_tracker_pose()) {
    DEMOCAP_RETURN_IF_ERROR(CheckVec("tracker_pose.position_m", frame.tracker_pose().position_m(),
                                     limits.max_abs_position_m));
    DEMOCAP_RETURN_IF_ERROR(CheckQuat("tracker_pose.orientation",
                                      frame.tracker_pose().orientation(), limits.unit_tolerance));
  }
  return Status::Ok();
}

}  // namespace democap::core
