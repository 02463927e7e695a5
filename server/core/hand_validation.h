// Validation of tracker input. Every field a tracker sends is checked here,
// before anything else sees it; the message names the offending field.
#pragma once

#include "democap/v1/hand.pb.h"
#include "server/common/status.h"

namespace democap::core {

struct HandLimits {
  double max_abs_position_m = 10.0;  // tracker frame; a Leap sees ~0.6 m
  double max_speed_m_s = 50.0;
  double unit_tolerance = 1e-3;  // |‖q‖ - 1| allowed for quaternions and unit vectors
  double max_bone_width_m = 0.1;
  double max_palm_width_m = 0.3;
};

// OK, or INVALID_ARGUMENT whose message starts with the field path, e.g.
// "hands[0].digits[1].bones[2].rotation: not a unit quaternion (norm 0.870000)".
Status ValidateHandFrame(const democap::v1::HandFrame& frame, const HandLimits& limits = {});

}  // namespace democap::core
