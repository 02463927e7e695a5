// Scripted test hands: simple poses written in the test. A hand here is a
// palm plus five digits of four bones; ScriptedPinch places the thumb and
// index tips on either side of a point, the other fingers curled away above.
#pragma once

#include <Eigen/Geometry>

#include "democap/v1/hand.pb.h"
#include "server/core/transforms.h"

namespace democap::testing {

inline void SetBone(democap::v1::Bone* b, const Eigen::Vector3d& a, const Eigen::Vector3d& c,
                    double width) {
  core::ToProto(a, b->mutable_prev_joint_m());
  core::ToProto(c, b->mutable_next_joint_m());
  b->set_width_m(width);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if ((c - a).norm() > 1e-9)
    q = Eigen::Quaterniond::FromTwoVectors(-Eigen::Vector3d::UnitZ(), (c - a).normalized());
  core::ToProto(q, b->mutable_rotation());
}

// A right (or left) hand, palm down at `palm`, fingers pointing along -z.
// `gap_m` is the distance between the thumb tip and index tip surfaces,
// which are placed symmetrically about `grip` along x (thumb at -x).
inline democap::v1::Hand ScriptedPinch(democap::v1::HandSide side, const Eigen::Vector3d& palm,
                                       const Eigen::Vector3d& grip, double gap_m) {
  democap::v1::Hand h;
  h.set_side(side);
  core::ToProto(palm, h.mutable_palm_position_m());
  core::ToProto(Eigen::Quaterniond::Identity(),
                h.mutable_palm_orientation());  // y up = -normal ... palm down
  core::ToProto(Eigen::Vector3d(0, -1, 0), h.mutable_palm_normal());
  core::ToProto(Eigen::Vector3d(0, 0, -1), h.mutable_direction());
  h.set_palm_width_m(0.085);
  h.set_confidence(1);
  const double width = 0.016;  // bone radius 8 mm
  const double half = gap_m / 2 + width / 2;
  for (int d = 0; d < 5; ++d) {
    auto* digit = h.add_digits();
    Eigen::Vector3d tip, base;
    if (d == 0) {
      tip = grip + Eigen::Vector3d(-half, 0, 0);
      base = tip + Eigen::Vector3d(-0.01, 0.06, 0);
    } else if (d == 1) {
      tip = grip + Eigen::Vector3d(half, 0, 0);
      base = tip + Eigen::Vector3d(0.01, 0.06, 0);
    } else {
      base = palm + Eigen::Vector3d(0.02 * (d - 1), 0.04, -0.05);
      tip = base + Eigen::Vector3d(0, 0.03, 0.02);
    }
    const Eigen::Vector3d k0 = base, k1 = base + (tip - base) * 0.4,
                          k2 = base + (tip - base) * 0.75;
    SetBone(digit->add_bones(), k0, k0, width);  // zero-length metacarpal
    SetBone(digit->add_bones(), k0, k1, width);
    SetBone(digit->add_bones(), k1, k2, width);
    SetBone(digit->add_bones(), k2, tip, width);
  }
  return h;
}

// `hand` moved rigidly by T (a world-frame transform applied to every pose).
inline democap::v1::Hand Moved(democap::v1::Hand hand, const Eigen::Isometry3d& T) {
  core::TransformHand(T, &hand);
  return hand;
}

// ScriptedPinch built about the origin of `T_world_grip` (palm 8 cm above
// and 3 cm behind the grip in that frame, thumb at the frame's -x) and moved
// there: the pinch axis turns with the frame.
inline democap::v1::Hand ScriptedPinchAt(democap::v1::HandSide side,
                                         const Eigen::Isometry3d& T_world_grip, double gap_m) {
  return Moved(ScriptedPinch(side, Eigen::Vector3d(0, 0.08, 0.03), Eigen::Vector3d::Zero(), gap_m),
               T_world_grip);
}

// A flat hand, palm down at `palm` (palm box 24 mm thick), the five digits
// straight along -z from the palm's front edge with their undersides level
// with the palm's: laid on a part's top, palm and fingers touch it from the
// same side.
inline democap::v1::Hand ScriptedFlatHand(democap::v1::HandSide side, const Eigen::Vector3d& palm) {
  democap::v1::Hand h = ScriptedPinch(side, palm, palm, 0.06);
  const double width = 0.016;
  const double y = palm.y() - 0.012 + width / 2;
  for (int d = 0; d < 5; ++d) {
    auto* digit = h.mutable_digits(d);
    const double x = d == 0 ? -0.05 : -0.03 + 0.02 * (d - 1);
    const Eigen::Vector3d k0(palm.x() + x, y, palm.z() - 0.045);
    const Eigen::Vector3d k1 = k0 + Eigen::Vector3d(0, 0, -0.03),
                          k2 = k1 + Eigen::Vector3d(0, 0, -0.025),
                          tip = k2 + Eigen::Vector3d(0, 0, -0.02);
    SetBone(digit->mutable_bones(0), k0, k0, width);
    SetBone(digit->mutable_bones(1), k0, k1, width);
    SetBone(digit->mutable_bones(2), k1, k2, width);
    SetBone(digit->mutable_bones(3), k2, tip, width);
  }
  return h;
}

// A palm flat against the -x face of an axis-aligned box (centre `centre`,
// half extent `half` along x and y) and the index hooked over its top onto
// the +x face, both 0.5 mm deep; thumb and the other fingers well away. The
// palm faces +x (normal +x, fingers pointing up).
inline democap::v1::Hand ScriptedPalmHook(democap::v1::HandSide side, const Eigen::Vector3d& centre,
                                          double half) {
  democap::v1::Hand h;
  h.set_side(side);
  const Eigen::Vector3d palm = centre + Eigen::Vector3d(-half - 0.012 + 0.0005, 0.025, 0);
  core::ToProto(palm, h.mutable_palm_position_m());
  Eigen::Matrix3d basis;
  basis.col(0) = Eigen::Vector3d(0, 0, 1);   // x = y × z
  basis.col(1) = Eigen::Vector3d(-1, 0, 0);  // y = -normal
  basis.col(2) = Eigen::Vector3d(0, -1, 0);  // z = -direction
  core::ToProto(Eigen::Quaterniond(basis), h.mutable_palm_orientation());
  core::ToProto(Eigen::Vector3d(1, 0, 0), h.mutable_palm_normal());
  core::ToProto(Eigen::Vector3d(0, 1, 0), h.mutable_direction());
  h.set_palm_width_m(0.085);
  h.set_confidence(1);
  const double width = 0.016;
  for (int d = 0; d < 5; ++d) {
    auto* digit = h.add_digits();
    Eigen::Vector3d k0, k1, k2, tip;
    if (d == 1) {
      k0 = centre + Eigen::Vector3d(-half - 0.005, half + 0.02, 0);
      k1 = centre + Eigen::Vector3d(half + 0.012, half + 0.02, 0);
      k2 = centre + Eigen::Vector3d(half + 0.0075, half, 0);
      tip = centre + Eigen::Vector3d(half + 0.0075, 0, 0);
    } else {
      // Curled behind the palm, 5 cm from the -x face.
      k0 = palm + Eigen::Vector3d(-0.04, 0.03, 0.02 * (d - 2));
      k1 = k0 + Eigen::Vector3d(-0.02, 0.01, 0);
      k2 = k1 + Eigen::Vector3d(-0.01, -0.01, 0);
      tip = k2 + Eigen::Vector3d(0, -0.015, 0);
    }
    SetBone(digit->add_bones(), k0, k0, width);
    SetBone(digit->add_bones(), k0, k1, width);
    SetBone(digit->add_bones(), k1, k2, width);
    SetBone(digit->add_bones(), k2, tip, width);
  }
  return h;
}

}  // namespace democap::testing
