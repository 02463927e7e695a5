#include "server/assembly/mate_condition.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace democap::assembly {
namespace {

using ::testing::HasSubstr;

Eigen::Isometry3d Rot(double deg, const Eigen::Vector3d& axis) {
  return Eigen::Isometry3d(Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()));
}

Eigen::Isometry3d Trans(double x, double y, double z) {
  return Eigen::Isometry3d(Eigen::Translation3d(x, y, z));
}

// A general pose of A and desired pose of B, so no test passes by accident
// because a frame is the identity.
const Eigen::Isometry3d kWorldA = Trans(0.3, -0.1, 0.7) * Rot(37, {1, 2, 3});
const Eigen::Isometry3d kDesired = Trans(0.02, 0.05, -0.01) * Rot(64, {-2, 1, 0.5});

// B where it should be, then moved by `offset` in B's own frame.
Eigen::Isometry3d PlaceB(const Eigen::Isometry3d& offset) { return kWorldA * kDesired * offset; }

MateCheck Check(const Eigen::Isometry3d& T_world_b) {
  return CheckMate(kWorldA, T_world_b, kDesired, MateThresholds{});
}

TEST(MateCondition, DefaultsAreTheSeeds) {
  const MateThresholds t;
  EXPECT_EQ(t.theta1_deg, 10.0);
  EXPECT_EQ(t.theta2_deg, 10.0);
  EXPECT_EQ(t.radius_m, 0.01);
}

TEST(MateCondition, ExactPosePasses) {
  const MateCheck c = Check(PlaceB(Eigen::Isometry3d::Identity()));
  EXPECT_NEAR(c.beta_deg, 0, 1e-6);
  EXPECT_NEAR(c.gamma_deg, 0, 1e-6);
  EXPECT_NEAR(c.distance_m, 0, 1e-12);
  EXPECT_TRUE(c.all());
}

// A rotation about B's own Z tilts its Y axis and leaves its Z axis: β alone.
TEST(MateCondition, BetaBoundary) {
  const MateCheck in = Check(PlaceB(Rot(9.9, Eigen::Vector3d::UnitZ())));
  EXPECT_NEAR(in.beta_deg, 9.9, 1e-9);
  EXPECT_NEAR(in.gamma_deg, 0, 1e-6);
  EXPECT_TRUE(in.y_ok);
  EXPECT_TRUE(in.all());

  const MateCheck out = Check(PlaceB(Rot(10.1, Eigen::Vector3d::UnitZ())));
  EXPECT_NEAR(out.beta_deg, 10.1, 1e-9);
  EXPECT_FALSE(out.y_ok);
  EXPECT_TRUE(out.z_ok);  // the others are evaluated on their own
  EXPECT_TRUE(out.position_ok);
  EXPECT_FALSE(out.all());

  // Either sense of rotation: β is an unsigned angle.
  EXPECT_FALSE(Check(PlaceB(Rot(-10.1, Eigen::Vector3d::UnitZ()))).y_ok);
  EXPECT_TRUE(Check(PlaceB(Rot(-9.9, Eigen::Vector3d::UnitZ()))).y_ok);
}

// A rotation about B's own Y tilts its Z axis and leaves its Y axis: γ alone.
TEST(MateCondition, GammaBoundary) {
  const MateCheck in = Check(PlaceB(Rot(9.9, Eigen::Vector3d::UnitY())));
  EXPECT_NEAR(in.gamma_deg, 9.9, 1e-9);
  EXPECT_NEAR(in.beta_deg, 0, 1e-6);
  EXPECT_TRUE(in.all());

  const MateCheck out = Check(PlaceB(Rot(10.1, Eigen::Vector3d::UnitY())));
  EXPECT_NEAR(out.gamma_deg, 10.1, 1e-9);
  EXPECT_TRUE(out.y_ok);
  EXPECT_FALSE(out.z_ok);
  EXPECT_TRUE(out.position_ok);
  EXPECT_FALSE(out.all());
}

// About X both Y and Z tilt by the same angle.
TEST(MateCondition, RotationAboutXTiltsBoth) {
  const MateCheck c = Check(PlaceB(Rot(12, Eigen::Vector3d::UnitX())));
  EXPECT_NEAR(c.beta_deg, 12, 1e-9);
  EXPECT_NEAR(c.gamma_deg, 12, 1e-9);
  EXPECT_FALSE(c.y_ok);
  EXPECT_FALSE(c.z_ok);
  EXPECT_TRUE(c.position_ok);
}

// A half turn about X flips both axes: 180°, the largest angle there is.
TEST(MateCondition, UpsideDownIs180) {
  const MateCheck c = Check(PlaceB(Rot(180, Eigen::Vector3d::UnitX())));
  EXPECT_NEAR(c.beta_deg, 180, 1e-6);
  EXPECT_NEAR(c.gamma_deg, 180, 1e-6);
  EXPECT_FALSE(c.y_ok);
}

TEST(MateCondition, RadiusBoundary) {
  const Eigen::Vector3d dir = Eigen::Vector3d(1, -2, 0.5).normalized();
  const double r = MateThresholds{}.radius_m;
  const Eigen::Vector3d inside = (r - 1e-6) * dir;
  const Eigen::Vector3d outside = (r + 1e-6) * dir;
  const MateCheck in = Check(PlaceB(Trans(inside.x(), inside.y(), inside.z())));
  EXPECT_NEAR(in.distance_m, r - 1e-6, 1e-12);
  EXPECT_TRUE(in.position_ok);
  EXPECT_TRUE(in.all());
  const MateCheck out = Check(PlaceB(Trans(outside.x(), outside.y(), outside.z())));
  EXPECT_NEAR(out.distance_m, r + 1e-6, 1e-12);
  EXPECT_FALSE(out.position_ok);
  EXPECT_TRUE(out.y_ok);
  EXPECT_TRUE(out.z_ok);
  EXPECT_FALSE(out.all());
}

TEST(MateCondition, ThresholdsAreInclusiveAndUsed) {
  MateThresholds t;
  t.theta1_deg = 30;
  t.theta2_deg = 5;
  t.radius_m = 0.05;
  const Eigen::Isometry3d T_world_b = PlaceB(Trans(0.04, 0, 0) * Rot(25, Eigen::Vector3d::UnitZ()));
  const MateCheck c = CheckMate(kWorldA, T_world_b, kDesired, t);
  EXPECT_TRUE(c.all());
  EXPECT_FALSE(Check(T_world_b).all());  // not with the defaults

  // β exactly at a threshold it was computed as: 0 ≤ β ≤ θ1 passes.
  t.theta1_deg = c.beta_deg;
  EXPECT_TRUE(CheckMate(kWorldA, T_world_b, kDesired, t).y_ok);
  t.theta1_deg = std::nextafter(c.beta_deg, 0.0);
  EXPECT_FALSE(CheckMate(kWorldA, T_world_b, kDesired, t).y_ok);
}

// The desired position is in A's frame: a rotated A carries it along.
TEST(MateCondition, DesiredPositionIsInAsFrame) {
  const Eigen::Isometry3d world_a = Trans(1, 0, 0) * Rot(90, Eigen::Vector3d::UnitZ());
  const Eigen::Isometry3d desired = Trans(0.1, 0, 0);
  // A's X is the world's Y: the desired place is (1, 0.1, 0) in the world.
  const MateCheck right =
      CheckMate(world_a, Trans(1, 0.1, 0) * Rot(90, Eigen::Vector3d::UnitZ()), desired, {});
  EXPECT_NEAR(right.distance_m, 0, 1e-12);
  EXPECT_TRUE(right.all());
  const MateCheck wrong =
      CheckMate(world_a, Trans(1.1, 0, 0) * Rot(90, Eigen::Vector3d::UnitZ()), desired, {});
  EXPECT_NEAR(wrong.distance_m, std::sqrt(0.02), 1e-12);
  EXPECT_FALSE(wrong.position_ok);
}

// Only the relative pose matters: moving A and B together changes nothing,
// moving A alone does.
TEST(MateCondition, RelativeToA) {
  const Eigen::Isometry3d T_world_b = PlaceB(Trans(0.004, 0.003, 0) * Rot(8, {1, 1, 0}));
  const MateCheck base = Check(T_world_b);
  ASSERT_TRUE(base.all());
  for (const Eigen::Isometry3d& G :
       {Rot(90, {0, 0, 1}), Rot(170, {1, -1, 2}), Trans(5, -3, 2) * Rot(-45, {0, 1, 0})}) {
    const MateCheck moved = CheckMate(G * kWorldA, G * T_world_b, kDesired, MateThresholds{});
    EXPECT_NEAR(moved.beta_deg, base.beta_deg, 1e-9);
    EXPECT_NEAR(moved.gamma_deg, base.gamma_deg, 1e-9);
    EXPECT_NEAR(moved.distance_m, base.distance_m, 1e-12);
    EXPECT_TRUE(moved.all());
  }
  const MateCheck a_turned =
      CheckMate(kWorldA * Rot(20, Eigen::Vector3d::UnitZ()), T_world_b, kDesired, MateThresholds{});
  EXPECT_FALSE(a_turned.all());
}

TEST(MateCondition, ThresholdsOfSpec) {
  democap::v1::MateSpec spec;
  MateThresholds t = ThresholdsOf(spec);
  EXPECT_EQ(t.theta1_deg, 10.0);
  EXPECT_EQ(t.theta2_deg, 10.0);
  EXPECT_EQ(t.radius_m, 0.01);
  spec.set_theta1_deg(15);
  spec.set_radius_m(0.002);
  t = ThresholdsOf(spec);
  EXPECT_EQ(t.theta1_deg, 15.0);
  EXPECT_EQ(t.theta2_deg, 10.0);
  EXPECT_EQ(t.radius_m, 0.002);
  spec.set_theta2_deg(3);
  EXPECT_EQ(ThresholdsOf(spec).theta2_deg, 3.0);
}

TEST(MateCondition, ValidateThresholds) {
  democap::v1::MateSpec spec;
  EXPECT_TRUE(ValidateThresholds(spec).ok());
  spec.set_theta1_deg(180);
  spec.set_radius_m(0.5);
  EXPECT_TRUE(ValidateThresholds(spec).ok());

  spec.set_theta1_deg(-5);
  Status s = ValidateThresholds(spec);
  EXPECT_EQ(s.code(), Code::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("theta1_deg"));
  EXPECT_THAT(s.message(), HasSubstr("-5"));

  spec.set_theta1_deg(0);
  spec.set_theta2_deg(std::nan(""));
  EXPECT_THAT(ValidateThresholds(spec).message(), HasSubstr("theta2_deg"));

  spec.set_theta2_deg(181);
  EXPECT_THAT(ValidateThresholds(spec).message(), HasSubstr("theta2_deg"));

  spec.set_theta2_deg(0);
  spec.set_radius_m(-0.001);
  EXPECT_THAT(ValidateThresholds(spec).message(), HasSubstr("radius_m"));
}

}  // namespace
}  // namespace democap::assembly
