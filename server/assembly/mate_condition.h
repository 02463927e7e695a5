// The assembly conditions of one mate (capture framework §II-B; DESIGN
// "Assembly conditions"): B may snap onto A when its current pose relative to
// A is close enough to the desired (CAD final) relative pose. Pure functions,
// no physics; safe to call from any thread.
#pragma once

#include <Eigen/Geometry>

#include "democap/v1/assembly_spec.pb.h"
#include "server/common/status.h"

namespace democap::assembly {

struct MateThresholds {
  double theta1_deg = 10.0;  // max β, Y axes (capture framework §II-B: θ1 = 10°)
  double theta2_deg = 10.0;  // max γ, Z axes (capture framework §II-B: θ2 = 10°)
  // Max |P_B|, the sphere radius around the desired position. The seed gives
  // no value; 1 cm is ours (a tolerance a hand without haptics can reach).
  double radius_m = 0.01;
};

// The three conditions of one tick. Each is evaluated on its own every tick,
// so they can become true in any order (§II-B: "each condition can be
// satisfied in any order"); B assembles on the first tick where all() holds.
struct MateCheck {
  double beta_deg = 0;       // angle between B's current and desired Y axes, in [0, 180]
  double gamma_deg = 0;      // the same for the Z axes
  double distance_m = 0;     // |desired − current position of B|, A's frame
  bool y_ok = false;         // 0 ≤ β ≤ θ1 (inclusive)
  bool z_ok = false;         // 0 ≤ γ ≤ θ2 (inclusive)
  bool position_ok = false;  // distance ≤ radius (inclusive)
  bool all() const { return y_ok && z_ok && position_ok; }
};

// Compares the current relative pose T_a_b = T_world_a⁻¹·T_world_b with
// T_a_b_desired (B in A's frame, MateSpec.b_in_a). Only the relative pose
// matters: moving A and B together by any rigid motion leaves the result
// unchanged. Rotation parts must be rotations (orthonormal, det +1).
MateCheck CheckMate(const Eigen::Isometry3d& T_world_a, const Eigen::Isometry3d& T_world_b,
                    const Eigen::Isometry3d& T_a_b_desired, const MateThresholds& thresholds);

// The thresholds of a spec mate, where 0 (proto3's unset) means the default
// above. Does not validate: see ValidateThresholds.
MateThresholds ThresholdsOf(const democap::v1::MateSpec& mate);

// OK when theta1_deg and theta2_deg are finite and in [0, 180] and radius_m
// is finite and ≥ 0 (0: default). Otherwise InvalidArgument naming the field,
// e.g. "theta1_deg: must be in [0, 180] degrees, got -5"; a caller prefixes
// the mate's path ("mates[2].").
Status ValidateThresholds(const democap::v1::MateSpec& mate);

}  // namespace democap::assembly
