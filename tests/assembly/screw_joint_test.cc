#include "server/assembly/screw_joint.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace democap::assembly {
namespace {

using ::testing::HasSubstr;

constexpr double kPitch = 0.001;  // M6 coarse: 1 mm
constexpr double kLength = 0.005;

ScrewJoint Bolt() {
  Result<ScrewJoint> j = ScrewJoint::Make(kPitch, kLength);
  EXPECT_TRUE(j.ok()) << j.status().ToString();
  return std::move(j).value();
}

Eigen::Quaterniond Rot(double deg, const Eigen::Vector3d& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(deg * std::numbers::pi / 180.0, axis.normalized()));
}

TEST(ScrewJoint, MakeValidates) {
  const double inf = std::numeric_limits<double>::infinity();
  for (const auto& [pitch, length, field] :
       {std::tuple{0.0, kLength, "pitch_m"}, std::tuple{-kPitch, kLength, "pitch_m"},
        std::tuple{std::nan(""), kLength, "pitch_m"}, std::tuple{inf, kLength, "pitch_m"},
        std::tuple{kPitch, 0.0, "thread_length_m"}, std::tuple{kPitch, -1.0, "thread_length_m"},
        std::tuple{kPitch, inf, "thread_length_m"}}) {
    const Result<ScrewJoint> j = ScrewJoint::Make(pitch, length);
    ASSERT_FALSE(j.ok()) << pitch << " " << length;
    EXPECT_EQ(j.status().code(), Code::kInvalidArgument);
    EXPECT_THAT(j.status().message(), HasSubstr(field));
  }
}

TEST(ScrewJoint, OneTurnIsOnePitch) {
  ScrewJoint j = Bolt();
  EXPECT_EQ(j.advance_m(), 0.0);
  j.Rotate(360);
  EXPECT_EQ(j.advance_m(), kPitch);  // §II-F: Pitch·θ/360, exactly here
  EXPECT_EQ(j.turns(), 1.0);
  EXPECT_FALSE(j.done());

  ScrewJoint k = Bolt();
  for (int i = 0; i < 36; ++i) k.Rotate(10);  // one turn in 50 Hz ticks
  EXPECT_EQ(k.advance_m(), kPitch);
  k.Rotate(90);
  EXPECT_DOUBLE_EQ(k.advance_m(), 1.25 * kPitch);
}

// TL = 5 pitches: 1800° = 180 ticks of 10°. Done on the 180th, not the 179th.
TEST(ScrewJoint, CompletesAtThreadLengthAndNotBefore) {
  ScrewJoint j = Bolt();
  for (int i = 0; i < 179; ++i) {
    j.Rotate(10);
    ASSERT_FALSE(j.done()) << "tick " << i;
  }
  EXPECT_NEAR(j.advance_m(), kLength - kPitch / 36, 1e-15);
  j.Rotate(10);
  EXPECT_TRUE(j.done());
  EXPECT_EQ(j.advance_m(), kLength);
  EXPECT_DOUBLE_EQ(j.turns(), 5.0);
}

TEST(ScrewJoint, SeatedBoltDoesNotAdvanceAndUnscrewsAtOnce) {
  ScrewJoint j = Bolt();
  j.Rotate(5 * 360 + 720);  // two turns past seated
  EXPECT_TRUE(j.done());
  EXPECT_EQ(j.advance_m(), kLength);
  j.Rotate(-36);  // a tenth of a turn back: out at once, not after two turns
  EXPECT_FALSE(j.done());
  EXPECT_NEAR(j.advance_m(), kLength - kPitch / 10, 1e-15);
}

TEST(ScrewJoint, UnscrewingStopsAtTheEntry) {
  ScrewJoint j = Bolt();
  j.Rotate(-90);
  EXPECT_EQ(j.advance_m(), 0.0);
  EXPECT_EQ(j.turns(), 0.0);
  j.Rotate(360);  // a full pitch in, not three quarters
  EXPECT_EQ(j.advance_m(), kPitch);
  j.Rotate(-1000);
  EXPECT_EQ(j.advance_m(), 0.0);
}

TEST(ScrewJoint, NonFiniteRotationIsIgnored) {
  ScrewJoint j = Bolt();
  j.Rotate(180);
  j.Rotate(std::nan(""));
  j.Rotate(std::numeric_limits<double>::infinity());
  EXPECT_EQ(j.advance_m(), kPitch / 2);
}

// Within 1e-9 m of TL is done: a pitch that does not divide TL evenly.
TEST(ScrewJoint, DoneWithinTolerance) {
  Result<ScrewJoint> j = ScrewJoint::Make(0.0007, 0.0021);  // 3 turns
  ASSERT_TRUE(j.ok());
  j->Rotate(3 * 360 - 1e-4);  // 2e-10 m short
  EXPECT_TRUE(j->done());
  EXPECT_EQ(j->advance_m(), 0.0021);
  Result<ScrewJoint> k = ScrewJoint::Make(0.0007, 0.0021);
  ASSERT_TRUE(k.ok());
  k->Rotate(3 * 360 - 1e-3);  // 2e-9 m short
  EXPECT_FALSE(k->done());
}

TEST(Twist, PureRotationAboutTheAxis) {
  const Eigen::Vector3d axis(0, 1, 0);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(30, axis), axis), 30, 1e-12);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(-30, axis), axis), -30, 1e-12);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(170, axis), axis), 170, 1e-9);
  // The axis's length does not matter.
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(30, axis), 5 * axis), 30,
              1e-12);
}

TEST(Twist, RelativeToFrom) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -1).normalized();
  const Eigen::Quaterniond from = Rot(73, {3, -1, 2});
  const Eigen::Quaterniond to = Rot(25, axis) * from;  // turned 25° about the world axis
  EXPECT_NEAR(TwistAboutAxisDeg(from, to, axis), 25, 1e-9);
  EXPECT_NEAR(TwistAboutAxisDeg(to, from, axis), -25, 1e-9);
  EXPECT_NEAR(TwistAboutAxisDeg(from, from, axis), 0, 1e-12);
}

TEST(Twist, PerpendicularRotationIsNoTwist) {
  const Eigen::Vector3d axis(0, 0, 1);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(40, {1, 0, 0}), axis), 0,
              1e-12);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(-75, {1, 1, 0}), axis), 0,
              1e-12);
  EXPECT_EQ(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(180, {1, 0, 0}), axis), 0);
}

// A wobble about a perpendicular axis combined with the turn, in either
// order: the twist is the turn alone.
TEST(Twist, CombinedRotation) {
  const Eigen::Vector3d axis(0, 0, 1);
  const Eigen::Quaterniond turn = Rot(35, axis);
  const Eigen::Quaterniond wobble = Rot(20, {1, 0.5, 0});
  const Eigen::Quaterniond id = Eigen::Quaterniond::Identity();
  EXPECT_NEAR(TwistAboutAxisDeg(id, wobble * turn, axis), 35, 1e-9);
  EXPECT_NEAR(TwistAboutAxisDeg(id, turn * wobble, axis), 35, 1e-9);
  // About an axis tilted from the turn's: less than the whole turn.
  const double tilted = TwistAboutAxisDeg(id, turn, Eigen::Vector3d(0, 1, 1));
  EXPECT_GT(tilted, 0);
  EXPECT_LT(tilted, 35);
}

TEST(Twist, SignConvention) {
  // Right-hand rule: X turned towards Y is positive about +Z, negative about −Z.
  const Eigen::Quaterniond x_to_y =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY());
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), x_to_y, {0, 0, 1}), 90, 1e-12);
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), x_to_y, {0, 0, -1}), -90, 1e-12);
  // q and −q are one rotation.
  Eigen::Quaterniond negated = x_to_y;
  negated.coeffs() = -negated.coeffs();
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), negated, {0, 0, 1}), 90, 1e-12);
  // 270° one way is 90° the other way.
  EXPECT_NEAR(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(270, {0, 0, 1}), {0, 0, 1}),
              -90, 1e-9);
}

TEST(Twist, HalfTurnIsPlus180) {
  const Eigen::Quaterniond minus_half(0, 0, 0, -1);  // −180° about z, w exactly 0
  EXPECT_EQ(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), minus_half, {0, 0, 1}), 180.0);
  const Eigen::Quaterniond plus_half(0, 0, 0, 1);
  EXPECT_EQ(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), plus_half, {0, 0, 1}), 180.0);
}

TEST(Twist, DegenerateAxisGivesZero) {
  EXPECT_EQ(TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(30, {0, 0, 1}), {0, 0, 0}), 0);
  EXPECT_EQ(
      TwistAboutAxisDeg(Eigen::Quaterniond::Identity(), Rot(30, {0, 0, 1}), {std::nan(""), 0, 1}),
      0);
}

// The scene's use: a bolt turned 10° a tick about its tilted hole axis while
// the hand wobbles; the twists add up to the turns and the advance.
TEST(Twist, AccumulatedPerTickTurnsTheBolt) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, -1, 0.1).normalized();
  const Eigen::Vector3d perpendicular = axis.unitOrthogonal();
  ScrewJoint j = Bolt();
  Eigen::Quaterniond previous = Rot(10, {1, 0, 0});
  for (int tick = 1; tick <= 72; ++tick) {
    const double wobble = 3.0 * std::sin(tick * 0.7);
    const Eigen::Quaterniond now =
        Rot(wobble, perpendicular) * Rot(10.0 * tick, axis) * Rot(10, {1, 0, 0});
    j.Rotate(TwistAboutAxisDeg(previous, now, axis));
    previous = now;
  }
  EXPECT_NEAR(j.turns(), 2.0, 0.02 * 2.0);  // ±2 %: the wobble's swing-twist coupling
  EXPECT_NEAR(j.advance_m(), 2 * kPitch, 0.02 * 2 * kPitch);
}

}  // namespace
}  // namespace democap::assembly
