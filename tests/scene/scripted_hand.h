// Scripted test hands: simple poses written in the test. A hand here is a
// palm plus five digits of four bones; ScriptedPinch places the thumb and
// index tips on either side of a point, the other fingers curled away above.
#pragma once

#include <Eigen/Geometry>

#include "democap/v1/hand.pb.h"
#include "server/core/transforms.h"

namespace democap::testing {

inline void SetBone(democap::v1::Bone* b, const Eigen::Vector3d& a, const Eigen::Vector3d& c, double width) {
  core::ToProto(a, b->mutable_prev_joint_m());
  core::ToProto(c, b->mutable_next_joint_m());
  b->set_width_m(width);
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  if ((c - a).norm() > 1e-9) q = Eigen::Quaterniond::FromTwoVectors(-Eigen::Vector3d::UnitZ(), (c - a).normalized());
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
  core::ToProto(Eigen::Quaterniond::Identity(), h.mutable_palm_orientation());  // y up = -normal ... palm down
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
    const Eigen::Vector3d k0 = base, k1 = base + (tip - base) * 0.4, k2 = base + (tip - base) * 0.75;
    SetBone(digit->add_bones(), k0, k0, width);  // zero-length metacarpal
    SetBone(digit->add_bones(), k0, k1, width);
    SetBone(digit->add_bones(), k1, k2, width);
    SetBone(digit->add_bones(), k2, tip, width);
  }
  return h;
}

}  // namespace democap::testing
