// A synthetic Leap-model hand: a fixed skeleton (constant bone lengths)
// posed by a palm pose and per-joint flexion angles within anatomical
// limits, written out as a democap.v1.Hand; and a pinch solver that puts the
// thumb tip and the index tip on either side of a grip point.
//
// Frames. The palm frame is Leap's palm basis: y = -palm_normal (out of the
// back of the hand), z = -direction (towards the wrist), x = y × z (towards
// the pinky of a right hand, the thumb of a left one). Joint angles are
// radians; positions metres. A left hand is the mirror image of the right
// one through the palm's y-z plane.
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "democap/v1/hand.pb.h"

namespace democap::synthetic {

// Anatomical joint limits (radians). Flexion bends a digit towards the palm
// side; abduction spreads it sideways (positive away from the middle finger
// for the index, away from the palm plane for the thumb).
struct JointLimits {
  static constexpr double kDeg = 3.14159265358979323846 / 180.0;
  static constexpr double kMcpMax = 90 * kDeg;             // fingers' MCP 0–90°
  static constexpr double kPipMax = 110 * kDeg;            // PIP 0–110°
  static constexpr double kDipMax = 90 * kDeg;             // DIP 0–90°
  static constexpr double kSpreadMax = 20 * kDeg;          // fingers' MCP abduction ±20°
  static constexpr double kThumbAbductionMax = 80 * kDeg;  // palmar abduction of the CMC
  static constexpr double kThumbCmcMax = 45 * kDeg;        // CMC flexion
  static constexpr double kThumbMcpMax = 60 * kDeg;        // thumb MCP flexion
  static constexpr double kThumbIpMax = 80 * kDeg;         // thumb IP flexion
};

// Angles of one digit. For fingers: spread = MCP abduction, flex = {MCP,
// PIP, DIP}. For the thumb: spread = palmar abduction of the CMC, flex =
// {CMC, MCP, IP}.
struct DigitAngles {
  double spread = 0;
  std::array<double, 3> flex{0, 0, 0};
};

struct HandPose {
  Eigen::Isometry3d T_world_palm = Eigen::Isometry3d::Identity();
  std::array<DigitAngles, 5> digits;  // indexed by democap.v1.DigitType
};

// The fixed skeleton of a right hand in its palm frame. Lengths are those
// of Leap's model fitted to an adult hand (the recording pinch.json gives
// thumb 0/46/32/22 mm, index 68/40/23/16 mm; the other digits are scaled as
// in Leap's default hand); widths are pinch.json's.
struct Skeleton {
  struct Digit {
    Eigen::Vector3d carpal_m;        // metacarpal's prev joint (thumb: the CMC)
    Eigen::Vector3d knuckle_m;       // metacarpal's next joint (thumb: = carpal)
    std::array<double, 3> length_m;  // proximal, intermediate, distal
    double width_m;
  };
  std::array<Digit, 5> digits;
  double palm_width_m = 0.085;
  // The thumb's rest direction: yaw towards the thumb side in the palm
  // plane, and roll about its own axis so that it flexes towards the index.
  double thumb_yaw_rad = 70 * JointLimits::kDeg;
  double thumb_roll_rad = 50 * JointLimits::kDeg;

  static const Skeleton& Default();
  double BoneLength(int digit, int bone) const;  // metacarpal = |knuckle - carpal|
};

// Clamps every angle of `pose` into JointLimits.
void ClampToLimits(HandPose* pose);

// The hand of `side` at `pose` (clamped to the limits first), with
// confidence 1, palm normal/direction from the palm basis, unit
// quaternions, and 5 digits × 4 bones in DigitType/BoneType order. The
// grab and pinch strengths are estimated from the flexion. Never fails.
democap::v1::Hand BuildHand(democap::v1::HandSide side, const HandPose& pose,
                            const Skeleton& skeleton = Skeleton::Default());

// Positions of a digit's joints in the palm frame of `side`: carpal,
// knuckle, the two inner joints and the tip.
std::array<Eigen::Vector3d, 5> DigitJoints(democap::v1::HandSide side, int digit,
                                           const DigitAngles& a,
                                           const Skeleton& skeleton = Skeleton::Default());

// A pinch: the thumb tip and the index tip on the grip frame's x axis,
// symmetric about its origin, their surfaces (tip centre ∓ width/2) `opening_m`
// apart, the thumb at -x for a right hand and at +x for a left one (so the
// palm basis equals the grip frame's rotation, fingers along its -z, palm
// towards its -y). The palm ends up at least `depth_m` above the tips'
// midpoint (along the grip's y) so that the palm clears the part. The other three fingers are
// lightly curled. `warm` (may be null) starts the solver from a previous
// solution and receives the new one.
struct PinchSolution {
  HandPose pose;
  double tip_error_m = 0;  // residual of the tip placement (< 1 mm when reachable)
};
PinchSolution SolvePinch(democap::v1::HandSide side, const Eigen::Isometry3d& T_world_grip,
                         double opening_m, const HandPose* warm = nullptr, double depth_m = 0.05,
                         const Skeleton& skeleton = Skeleton::Default());

// Joint angles recovered from a Hand's bones (finger flexion = angle
// between consecutive bones), for tests and diagnostics: {MCP, PIP, DIP} of
// digit d measured between metacarpal/proximal, proximal/intermediate,
// intermediate/distal. The thumb's metacarpal has zero length: its first
// angle is 0.
std::array<double, 3> MeasuredFlexion(const democap::v1::Hand& hand, int digit);

}  // namespace democap::synthetic
