// The synthetic hand: valid frames for the server, a rigid skeleton, joint
// angles in range, the pinch solver's tips where asked; minimum jerk's
// boundary conditions; tremor in its band and seeded.
#include <gtest/gtest.h>

#include <cmath>

#include "clients/synthetic/hand_model.h"
#include "clients/synthetic/minimum_jerk.h"
#include "clients/synthetic/tremor.h"
#include "server/core/hand_validation.h"

namespace democap::synthetic {
namespace {

using democap::v1::HAND_SIDE_LEFT;
using democap::v1::HAND_SIDE_RIGHT;

Eigen::Vector3d V(const democap::v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

double Length(const democap::v1::Bone& b) {
  return (V(b.next_joint_m()) - V(b.prev_joint_m())).norm();
}

Eigen::Isometry3d GripAt(double x, double y, double z, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, y, z);
  return T;
}

TEST(HandModel, PinchFramesPassValidationWithConstantBonesAndJointsInRange) {
  const Skeleton& s = Skeleton::Default();
  for (auto side : {HAND_SIDE_RIGHT, HAND_SIDE_LEFT}) {
    HandPose warm;
    bool has_warm = false;
    for (int i = 0; i <= 60; ++i) {
      const double opening = 0.001 * i;  // 0..60 mm
      const auto sol = SolvePinch(side, GripAt(0.01 * i - 0.3, 0.02, -0.05, 0.05 * i - 1.5),
                                  opening, has_warm ? &warm : nullptr);
      warm = sol.pose;
      has_warm = true;
      democap::v1::HandFrame f;
      *f.add_hands() = BuildHand(side, sol.pose);
      ASSERT_TRUE(core::ValidateHandFrame(f).ok()) << core::ValidateHandFrame(f).message();
      const auto& h = f.hands(0);
      ASSERT_EQ(h.digits_size(), 5);
      for (int d = 0; d < 5; ++d) {
        ASSERT_EQ(h.digits(d).bones_size(), 4);
        for (int b = 0; b < 4; ++b) {
          EXPECT_NEAR(Length(h.digits(d).bones(b)), s.BoneLength(d, b), 1e-4)
              << "digit " << d << " bone " << b;
          const auto& q = h.digits(d).bones(b).rotation();
          EXPECT_NEAR(std::sqrt(q.w() * q.w() + q.x() * q.x() + q.y() * q.y() + q.z() * q.z()), 1,
                      1e-9);
          // Contiguous: each bone starts where the previous one ends.
          if (b > 0) {
            EXPECT_LT((V(h.digits(d).bones(b).prev_joint_m()) -
                       V(h.digits(d).bones(b - 1).next_joint_m()))
                          .norm(),
                      1e-12);
          }
          // Leap bone basis: -z along the bone.
          if (Length(h.digits(d).bones(b)) > 1e-6) {
            const Eigen::Vector3d along =
                (V(h.digits(d).bones(b).next_joint_m()) - V(h.digits(d).bones(b).prev_joint_m()))
                    .normalized();
            const Eigen::Quaterniond qq(q.w(), q.x(), q.y(), q.z());
            EXPECT_GT((qq * Eigen::Vector3d(0, 0, -1)).dot(along), 1 - 1e-9);
          }
        }
        const auto flex = MeasuredFlexion(h, d);
        if (d > 0) {
          // Between metacarpal and proximal: MCP flexion combined with spread.
          EXPECT_LE(flex[0], JointLimits::kMcpMax + JointLimits::kSpreadMax + 0.2);
          EXPECT_LE(flex[1], JointLimits::kPipMax + 1e-9);
          EXPECT_LE(flex[2], JointLimits::kDipMax + 1e-9);
        } else {
          EXPECT_LE(flex[1], JointLimits::kThumbMcpMax + 1e-9);
          EXPECT_LE(flex[2], JointLimits::kThumbIpMax + 1e-9);
        }
      }
      EXPECT_EQ(s.BoneLength(0, 0), 0.0);  // Leap: the thumb's metacarpal has zero length
    }
  }
}

TEST(HandModel, PinchPutsTipsOnEitherSideOfTheGrip) {
  const Skeleton& s = Skeleton::Default();
  for (auto side : {HAND_SIDE_RIGHT, HAND_SIDE_LEFT}) {
    for (double opening : {0.0, 0.01, 0.02, 0.04, 0.043, 0.055}) {
      const Eigen::Isometry3d grip = GripAt(0.05, 0.01, -0.02, 0.7);
      const auto sol = SolvePinch(side, grip, opening);
      EXPECT_LT(sol.tip_error_m, 1e-3) << "opening " << opening;
      const auto h = BuildHand(side, sol.pose);
      const Eigen::Vector3d thumb = grip.inverse() * V(h.digits(0).bones(3).next_joint_m());
      const Eigen::Vector3d index = grip.inverse() * V(h.digits(1).bones(3).next_joint_m());
      const double sign = side == HAND_SIDE_RIGHT ? 1 : -1;  // right: thumb at -x
      EXPECT_NEAR(sign * index.x() - s.digits[1].width_m / 2, opening / 2, 1e-3);
      EXPECT_NEAR(-sign * thumb.x() - s.digits[0].width_m / 2, opening / 2, 1e-3);
      EXPECT_NEAR(index.y(), 0, 1e-3);
      EXPECT_NEAR(thumb.z(), 0, 1e-3);
      // The palm well above the tips, so that it clears the part.
      EXPECT_GT((grip.inverse() * sol.pose.T_world_palm.translation()).y(), 0.045);
    }
  }
}

TEST(HandModel, AnglesOutsideTheLimitsAreClamped) {
  HandPose p;
  p.digits[1].flex = {3.0, 3.0, 3.0};
  p.digits[2].flex = {-1.0, 0.5, 0.5};
  const auto h = BuildHand(HAND_SIDE_RIGHT, p);
  const auto f1 = MeasuredFlexion(h, 1);
  EXPECT_NEAR(f1[1], JointLimits::kPipMax, 1e-9);
  EXPECT_NEAR(f1[2], JointLimits::kDipMax, 1e-9);
  EXPECT_NEAR(MeasuredFlexion(h, 2)[1], 0.5, 1e-9);
}

TEST(MinimumJerk, StartsAndEndsAtRestWithoutAcceleration) {
  EXPECT_EQ(MinimumJerk(0), 0);
  EXPECT_EQ(MinimumJerk(1), 1);
  EXPECT_NEAR(MinimumJerk(0.5), 0.5, 1e-15);
  EXPECT_EQ(MinimumJerkVelocity(0), 0);
  EXPECT_EQ(MinimumJerkVelocity(1), 0);
  EXPECT_EQ(MinimumJerkAcceleration(0), 0);
  EXPECT_EQ(MinimumJerkAcceleration(1), 0);
  EXPECT_NEAR(MinimumJerkVelocity(0.5), 1.875, 1e-12);  // peak speed: 1.875 × the mean
  // The derivatives agree with the profile, and it never overshoots.
  for (double t = 0.01; t < 1; t += 0.01) {
    EXPECT_NEAR((MinimumJerk(t + 1e-6) - MinimumJerk(t - 1e-6)) / 2e-6, MinimumJerkVelocity(t),
                1e-6);
    EXPECT_GE(MinimumJerkVelocity(t), 0);
  }
  Eigen::Isometry3d a = GripAt(0, 0, 0, 0), b = GripAt(0.3, 0.1, -0.2, 1.2);
  EXPECT_TRUE(MinimumJerkPose(a, b, 0).isApprox(a, 1e-12));
  EXPECT_TRUE(MinimumJerkPose(a, b, 1).isApprox(b, 1e-12));
  const auto mid = MinimumJerkPose(a, b, 0.5);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.rotation()).angle(), 0.6, 1e-9);
}

TEST(Tremor, SeededBoundedAndInThePhysiologicalBand) {
  const Tremor t(0.001, 42), same(0.001, 42), other(0.001, 43);
  EXPECT_EQ(t.Offset(0.123), same.Offset(0.123));
  EXPECT_NE(t.Offset(0.123), other.Offset(0.123));
  EXPECT_EQ(Tremor(0, 1).Offset(0.5), Eigen::Vector3d::Zero());
  // RMS ~ the amplitude; zero crossings of x: 2 per cycle of 8–12 Hz.
  double sum = 0;
  int crossings = 0;
  const int n = 100000;
  double prev = t.Offset(0).x();
  for (int i = 1; i <= n; ++i) {
    const double x = t.Offset(i * 1e-4).x();  // 10 s
    sum += x * x;
    if ((x > 0) != (prev > 0)) ++crossings;
    prev = x;
  }
  EXPECT_NEAR(std::sqrt(sum / n), 0.001, 0.0003);
  EXPECT_GT(crossings, 2 * 7 * 10);
  EXPECT_LT(crossings, 2 * 13 * 10);
}

}  // namespace
}  // namespace democap::synthetic
