// Screwing (capture framework §II-F, Fig. 16; DESIGN "Screwing"): once a bolt
// is inserted in its hole it turns about the hole axis, and a rotation θ
// advances it Pitch·θ/360; it is assembled when the advance reaches the
// thread length TL. The scene measures each tick's rotation about the axis
// with TwistAboutAxisDeg and feeds it to a ScrewJoint; it holds the target
// fixed while screwing and frees it on done() (§II-F).
#pragma once

#include <Eigen/Geometry>

#include "server/common/status.h"

namespace democap::assembly {

// One bolt's progress in its thread. A value: copyable, not thread-safe.
class ScrewJoint {
 public:
  // advance_m() within this of TL counts as done (and snaps to TL).
  static constexpr double kDoneTolerance_m = 1e-9;

  // pitch_m (advance per turn) and thread_length_m (TL) finite and > 0;
  // otherwise InvalidArgument naming the parameter.
  static Result<ScrewJoint> Make(double pitch_m, double thread_length_m);

  // Turns the bolt by dtheta_deg about the hole axis, positive screwing in
  // (right-hand rule about the direction of advance, for a right-hand
  // thread). The advance is clamped to [0, TL]: unscrewing stops at the
  // entry, turning further once seated does not advance, and turning back
  // from there unscrews at once. A non-finite dtheta_deg is ignored.
  void Rotate(double dtheta_deg);

  double pitch_m() const { return pitch_m_; }
  double thread_length_m() const { return thread_length_m_; }
  // Pitch·θ/360 for the net rotation θ since entry, in [0, TL].
  double advance_m() const;
  // Net turns since entry: advance / pitch.
  double turns() const { return theta_deg_ / 360.0; }
  // The advance has reached TL (within kDoneTolerance_m): the bolt is assembled.
  bool done() const { return advance_m() >= thread_length_m_; }

 private:
  ScrewJoint(double pitch_m, double thread_length_m);

  double pitch_m_;
  double thread_length_m_;
  double theta_max_deg_;  // 360·TL/pitch
  double theta_deg_ = 0;  // net rotation since entry, in [0, theta_max_deg_]
};

// The signed rotation about `axis` (any length > 0; normalised here) of the
// relative rotation to·from⁻¹ (both orientations in the same frame as axis),
// by swing-twist decomposition, in degrees in (−180, 180], positive by the
// right-hand rule. A rotation about an axis perpendicular to `axis` gives 0
// (as does a zero or non-finite axis). Per-tick rotations must stay under
// 180° for the sum over ticks to be the total.
double TwistAboutAxisDeg(const Eigen::Quaterniond& from, const Eigen::Quaterniond& to,
                         const Eigen::Vector3d& axis);

}  // namespace democap::assembly
