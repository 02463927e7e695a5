#include "clients/synthetic/hand_model.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace democap::synthetic {
namespace {

using democap::v1::HandSide;
using JL = JointLimits;

const Eigen::Matrix3d kMirror = Eigen::Vector3d(-1, 1, 1).asDiagonal();

Eigen::Matrix3d Rx(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix();
}
Eigen::Matrix3d Ry(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix();
}
Eigen::Matrix3d Rz(double a) {
  return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

void Set(const Eigen::Vector3d& v, democap::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}
void Set(const Eigen::Matrix3d& R, democap::v1::Quat* out) {
  Eigen::Quaterniond q(R);
  q.normalize();
  out->set_w(q.w());
  out->set_x(q.x());
  out->set_y(q.y());
  out->set_z(q.z());
}

// Spread direction per finger: the index and middle spread towards the
// thumb, the ring and pinky away from it.
double SpreadSign(int digit) { return digit <= 2 ? 1.0 : -1.0; }

struct Chain {
  std::array<Eigen::Vector3d, 5> joints;  // carpal, knuckle, j2, j3, tip
  std::array<Eigen::Matrix3d, 4> basis;   // per bone, Leap bone basis
};

// The chain of a right hand's digit in its palm frame.
Chain RightChain(int d, const DigitAngles& a, const Skeleton& s) {
  const auto& sd = s.digits[d];
  Chain c;
  c.joints[0] = sd.carpal_m;
  c.joints[1] = sd.knuckle_m;
  Eigen::Matrix3d R;
  if (d == 0) {
    R = Ry(s.thumb_yaw_rad) * Rx(-a.spread) * Rz(s.thumb_roll_rad);
    c.basis[0] = R;
  } else {
    const Eigen::Vector3d dir = (sd.knuckle_m - sd.carpal_m).normalized();
    c.basis[0] =
        Eigen::Quaterniond::FromTwoVectors(-Eigen::Vector3d::UnitZ(), dir).toRotationMatrix();
    R = Ry(SpreadSign(d) * a.spread);
  }
  for (int k = 0; k < 3; ++k) {
    R = R * Rx(-a.flex[k]);
    c.basis[k + 1] = R;
    c.joints[k + 2] = c.joints[k + 1] + R * Eigen::Vector3d(0, 0, -sd.length_m[k]);
  }
  return c;
}

Chain SidedChain(HandSide side, int d, const DigitAngles& a, const Skeleton& s) {
  Chain c = RightChain(d, a, s);
  if (side == democap::v1::HAND_SIDE_LEFT) {
    for (auto& j : c.joints) j = kMirror * j;
    for (auto& b : c.basis) b = kMirror * b * kMirror;
  }
  return c;
}

// Pinch unknowns: index spread, MCP, PIP (DIP coupled at 2/3 of PIP, as
// the tendons couple them), thumb abduction, CMC, MCP, IP.
constexpr int kUnknowns = 7;
using Vec = Eigen::Matrix<double, kUnknowns, 1>;

void ApplyUnknowns(const Vec& q, HandPose* p) {
  auto& i = p->digits[1];
  i.spread = q[0];
  i.flex = {q[1], q[2], std::min(q[2] * 2.0 / 3.0, JL::kDipMax)};
  auto& t = p->digits[0];
  t.spread = q[3];
  t.flex = {q[4], q[5], q[6]};
}

Vec Unknowns(const HandPose& p) {
  Vec q;
  q << p.digits[1].spread, p.digits[1].flex[0], p.digits[1].flex[1], p.digits[0].spread,
      p.digits[0].flex[0], p.digits[0].flex[1], p.digits[0].flex[2];
  return q;
}

void ClampUnknowns(Vec* q) {
  static const Vec lo = (Vec() << -JL::kSpreadMax, 0, 0, 0, 0, 0, 0).finished();
  static const Vec hi = (Vec() << JL::kSpreadMax, JL::kMcpMax, JL::kPipMax, JL::kThumbAbductionMax,
                         JL::kThumbCmcMax, JL::kThumbMcpMax, JL::kThumbIpMax)
                            .finished();
  *q = q->cwiseMax(lo).cwiseMin(hi);
}

}  // namespace

const Skeleton& Skeleton::Default() {
  static const Skeleton s = [] {
    Skeleton k;
    // Right hand, palm frame (x to the pinky, y back of the hand, z to the wrist).
    k.digits[0] = {{-0.020, -0.012, 0.020}, {-0.020, -0.012, 0.020}, {0.046, 0.032, 0.022}, 0.0197};
    k.digits[1] = {{-0.012, 0, 0.028}, {-0.023, 0, -0.040}, {0.040, 0.023, 0.016}, 0.0188};
    k.digits[2] = {{-0.002, 0, 0.022}, {-0.004, 0, -0.043}, {0.045, 0.027, 0.018}, 0.0185};
    k.digits[3] = {{0.008, 0, 0.020}, {0.014, 0, -0.039}, {0.042, 0.026, 0.017}, 0.0176};
    k.digits[4] = {{0.018, 0, 0.020}, {0.031, 0, -0.032}, {0.033, 0.019, 0.016}, 0.0156};
    return k;
  }();
  return s;
}

double Skeleton::BoneLength(int digit, int bone) const {
  const auto& d = digits[digit];
  return bone == 0 ? (d.knuckle_m - d.carpal_m).norm() : d.length_m[bone - 1];
}

void ClampToLimits(HandPose* pose) {
  for (int d = 0; d < 5; ++d) {
    auto& a = pose->digits[d];
    if (d == 0) {
      a.spread = std::clamp(a.spread, 0.0, JL::kThumbAbductionMax);
      a.flex[0] = std::clamp(a.flex[0], 0.0, JL::kThumbCmcMax);
      a.flex[1] = std::clamp(a.flex[1], 0.0, JL::kThumbMcpMax);
      a.flex[2] = std::clamp(a.flex[2], 0.0, JL::kThumbIpMax);
    } else {
      a.spread = std::clamp(a.spread, -JL::kSpreadMax, JL::kSpreadMax);
      a.flex[0] = std::clamp(a.flex[0], 0.0, JL::kMcpMax);
      a.flex[1] = std::clamp(a.flex[1], 0.0, JL::kPipMax);
      a.flex[2] = std::clamp(a.flex[2], 0.0, JL::kDipMax);
    }
  }
}

std::array<Eigen::Vector3d, 5> DigitJoints(HandSide side, int digit, const DigitAngles& a,
                                           const Skeleton& s) {
  return SidedChain(side, digit, a, s).joints;
}

democap::v1::Hand BuildHand(HandSide side, const HandPose& in, const Skeleton& s) {
  HandPose pose = in;
  ClampToLimits(&pose);
  const Eigen::Matrix3d R = pose.T_world_palm.rotation();
  democap::v1::Hand h;
  h.set_side(side);
  Set(Eigen::Vector3d(pose.T_world_palm.translation()), h.mutable_palm_position_m());
  Set(R, h.mutable_palm_orientation());
  Set(Eigen::Vector3d(-R.col(1)), h.mutable_palm_normal());
  Set(Eigen::Vector3d(-R.col(2)), h.mutable_direction());
  h.set_palm_width_m(s.palm_width_m);
  h.set_confidence(1);
  double flex_sum = 0;
  Eigen::Vector3d tips[2];
  for (int d = 0; d < 5; ++d) {
    const Chain c = SidedChain(side, d, pose.digits[d], s);
    auto* digit = h.add_digits();
    for (int b = 0; b < 4; ++b) {
      auto* bone = digit->add_bones();
      Set(Eigen::Vector3d(pose.T_world_palm * c.joints[b]), bone->mutable_prev_joint_m());
      Set(Eigen::Vector3d(pose.T_world_palm * c.joints[b + 1]), bone->mutable_next_joint_m());
      bone->set_width_m(s.digits[d].width_m);
      Set(Eigen::Matrix3d(R * c.basis[b]), bone->mutable_rotation());
    }
    const auto& f = pose.digits[d].flex;
    const double flex = f[0] + f[1] + f[2];
    digit->set_extended(flex < 0.5);
    if (d > 0) flex_sum += flex / (JL::kMcpMax + JL::kPipMax + JL::kDipMax);
    if (d < 2) tips[d] = c.joints[4];
  }
  h.set_grab_strength(std::clamp(flex_sum / 4, 0.0, 1.0));
  // Leap reports 1 when the tips touch, falling to 0 about 6 cm apart.
  const double gap = (tips[0] - tips[1]).norm() - (s.digits[0].width_m + s.digits[1].width_m) / 2;
  h.set_pinch_strength(std::clamp(1.0 - gap / 0.06, 0.0, 1.0));
  return h;
}

PinchSolution SolvePinch(HandSide side, const Eigen::Isometry3d& T_world_grip, double opening_m,
                         const HandPose* warm, double depth_m, const Skeleton& s) {
  HandPose pose;
  // The other fingers tucked into the palm, out of the part's way.
  pose.digits[2].flex = {85 * JL::kDeg, 100 * JL::kDeg, 60 * JL::kDeg};
  pose.digits[3].flex = {85 * JL::kDeg, 100 * JL::kDeg, 60 * JL::kDeg};
  pose.digits[4].flex = {85 * JL::kDeg, 100 * JL::kDeg, 60 * JL::kDeg};
  Vec comfort;
  comfort << -10 * JL::kDeg, 55 * JL::kDeg, 50 * JL::kDeg, 45 * JL::kDeg, 20 * JL::kDeg,
      20 * JL::kDeg, 20 * JL::kDeg;
  Vec q = comfort;
  if (warm) {
    q = Unknowns(*warm);
    for (int d = 2; d < 5; ++d) pose.digits[d] = warm->digits[d];
  }
  ClampUnknowns(&q);
  const double centre_gap =
      std::max(opening_m, 0.0) + (s.digits[0].width_m + s.digits[1].width_m) / 2;
  constexpr double kDepthWeight = 2.0, kRegWeight = 0.002;  // metres per radian
  constexpr int kResiduals = 4 + kUnknowns;
  using Res = Eigen::Matrix<double, kResiduals, 1>;
  auto residual = [&](const Vec& x) {
    HandPose p = pose;
    ApplyUnknowns(x, &p);
    const Eigen::Vector3d ti = RightChain(1, p.digits[1], s).joints[4];
    const Eigen::Vector3d tt = RightChain(0, p.digits[0], s).joints[4];
    Res r;
    r.head<3>() = (ti - tt) - Eigen::Vector3d(centre_gap, 0, 0);
    r[3] = kDepthWeight *
           std::max(0.0, (ti + tt).y() / 2 + depth_m);  // at least depth_m below the palm
    r.tail<kUnknowns>() = kRegWeight * (x - comfort);
    return r;
  };
  double lambda = 1e-4;
  Res r = residual(q);
  const int iterations = warm ? 30 : 200;
  for (int it = 0; it < iterations; ++it) {
    Eigen::Matrix<double, kResiduals, kUnknowns> J;
    for (int k = 0; k < kUnknowns; ++k) {
      Vec x = q;
      x[k] += 1e-7;
      J.col(k) = (residual(x) - r) / 1e-7;
    }
    const Eigen::Matrix<double, kUnknowns, kUnknowns> A =
        J.transpose() * J + lambda * Eigen::Matrix<double, kUnknowns, kUnknowns>::Identity();
    Vec x = q - A.ldlt().solve(J.transpose() * r);
    ClampUnknowns(&x);
    const Res rx = residual(x);
    if (rx.squaredNorm() < r.squaredNorm()) {
      const double step = (x - q).norm();
      q = x;
      r = rx;
      lambda = std::max(lambda * 0.3, 1e-9);
      if (step < 1e-10) break;
    } else {
      lambda *= 10;
      if (lambda > 1e3) break;
    }
  }
  ApplyUnknowns(q, &pose);
  PinchSolution out;
  out.tip_error_m = r.head<3>().norm();
  Eigen::Vector3d mid =
      (RightChain(1, pose.digits[1], s).joints[4] + RightChain(0, pose.digits[0], s).joints[4]) / 2;
  if (side == democap::v1::HAND_SIDE_LEFT) mid = kMirror * mid;
  pose.T_world_palm = Eigen::Isometry3d::Identity();
  pose.T_world_palm.linear() = T_world_grip.rotation();
  pose.T_world_palm.translation() = T_world_grip * (-mid);
  out.pose = pose;
  return out;
}

std::array<double, 3> MeasuredFlexion(const democap::v1::Hand& hand, int digit) {
  auto dir = [&](int b) {
    const auto& bone = hand.digits(digit).bones(b);
    const Eigen::Vector3d a(bone.prev_joint_m().x(), bone.prev_joint_m().y(),
                            bone.prev_joint_m().z());
    const Eigen::Vector3d c(bone.next_joint_m().x(), bone.next_joint_m().y(),
                            bone.next_joint_m().z());
    return Eigen::Vector3d(c - a);
  };
  std::array<double, 3> out{};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = dir(k), v = dir(k + 1);
    if (u.norm() < 1e-9 || v.norm() < 1e-9) continue;
    out[k] = std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
  }
  return out;
}

}  // namespace democap::synthetic
