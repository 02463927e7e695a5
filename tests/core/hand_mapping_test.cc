// The hand mapping (core/hand_mapping.h, issue 14): velocity k·(d − dead
// zone) within 1 %, capped, still inside the dead zone, orientation
// following the tracked hand; position mode with a scale; switching with
// hysteresis and re-anchoring (no jump); bad options named.
#include "server/core/hand_mapping.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "server/common/clock.h"
#include "server/core/recommended_view.h"
#include "server/core/transforms.h"

namespace democap::core {
namespace {

using democap::v1::HandControlMode;
using democap::v1::HandMapping;

constexpr auto kPosition = democap::v1::HAND_CONTROL_MODE_POSITION;
constexpr auto kVelocity = democap::v1::HAND_CONTROL_MODE_VELOCITY;

democap::v1::Hand TrackedHand(const Eigen::Vector3d& palm,
                              const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  democap::v1::Hand h;
  h.set_side(democap::v1::HAND_SIDE_RIGHT);
  ToProto(palm, h.mutable_palm_position_m());
  ToProto(q, h.mutable_palm_orientation());
  auto* bone = h.add_digits()->add_bones();
  ToProto(Eigen::Vector3d(palm + q * Eigen::Vector3d(0, 0, -0.05)), bone->mutable_prev_joint_m());
  ToProto(Eigen::Vector3d(palm + q * Eigen::Vector3d(0, 0, -0.09)), bone->mutable_next_joint_m());
  ToProto(q, bone->mutable_rotation());
  return h;
}

HandMapping Resolved(HandMapping m) {
  auto r = ResolveHandMapping(m, "hand_mapping.");
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : HandMapping();
}

// Drives one right hand through MapHands as a scene does.
struct Mapper {
  HandMappingState state;
  std::optional<double> distance;  // what the rule sees
  explicit Mapper(const HandMapping& m) { SetOptions(Resolved(m), &state); }
  democap::v1::Frame Tick(const democap::v1::Hand& tracked) {
    democap::v1::Frame f;
    *f.add_hands()->mutable_hand() = tracked;
    TickHands hands;
    hands.right = tracked;
    MapHands([&](int) { return distance; }, &state, &hands, &f);
    EXPECT_EQ(f.hands(0).hand().SerializeAsString(), hands.right->SerializeAsString());
    return f;
  }
};

Eigen::Vector3d Palm(const democap::v1::Frame& f) {
  return ToEigen(f.hands(0).hand().palm_position_m());
}

TEST(HandMappingTest, DefaultsFilledAndBadValuesNamed) {
  auto ok = ResolveHandMapping(HandMapping(), "hand_mapping.");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->position_scale(), 1.0);
  EXPECT_EQ(ok->velocity_gain_per_s(), 3.0);
  EXPECT_EQ(ok->dead_zone_m(), 0.02);
  EXPECT_EQ(ok->cap_m(), 0.15);
  EXPECT_EQ(ok->fine_distance_m(), 0.10);
  EXPECT_EQ(ok->gross_distance_m(), 0.15);

  const auto expect_bad = [](HandMapping m, const std::string& field, const std::string& cause) {
    auto r = ResolveHandMapping(m, "hand_mapping.");
    ASSERT_FALSE(r.ok()) << field;
    EXPECT_EQ(r.status().code(), Code::kInvalidArgument);
    EXPECT_EQ(r.status().message().rfind("hand_mapping." + field + ": ", 0), 0u)
        << r.status().message();
    EXPECT_NE(r.status().message().find(cause), std::string::npos) << r.status().message();
  };
  HandMapping m;
  m.set_velocity_gain_per_s(-1);
  expect_bad(m, "velocity_gain_per_s", "negative");
  m = HandMapping();
  m.set_dead_zone_m(std::nan(""));
  expect_bad(m, "dead_zone_m", "NaN");
  m = HandMapping();
  m.set_cap_m(std::numeric_limits<double>::infinity());
  expect_bad(m, "cap_m", "not finite");
  m = HandMapping();
  m.set_dead_zone_m(0.2);  // the default cap is 0.15
  expect_bad(m, "dead_zone_m", "not below cap_m");
  m = HandMapping();
  m.set_dead_zone_m(0.05);
  m.set_cap_m(0.05);
  expect_bad(m, "dead_zone_m", "not below cap_m");
  m = HandMapping();
  m.set_fine_distance_m(0.3);
  expect_bad(m, "fine_distance_m", "not below gross_distance_m");
  m = HandMapping();
  m.set_position_scale(11);
  expect_bad(m, "position_scale", "above 10");
  m = HandMapping();
  m.set_right_mode(static_cast<HandControlMode>(7));
  expect_bad(m, "right_mode", "unknown mode 7");
}

// A hand held still at d from the neutral point: the virtual palm moves at
// k·(d − dead zone) along d, at k·(cap − dead zone) beyond the cap, not at
// all within the dead zone.
TEST(HandMappingTest, VelocityIsGainTimesDisplacementBeyondDeadZoneCapped) {
  HandMapping m;
  m.set_right_mode(kVelocity);
  const Eigen::Vector3d neutral(0.1, 0.2, 0.05);
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 0.5, -2).normalized();
  for (double d : {0.0, 0.01, 0.0199, 0.03, 0.08, 0.149, 0.15, 0.3}) {
    Mapper mapper(m);
    const Eigen::Vector3d start = Palm(mapper.Tick(TrackedHand(neutral)));  // anchors here
    EXPECT_EQ(start, neutral);
    const Eigen::Vector3d held = neutral + d * dir;
    const Eigen::Vector3d p0 = Palm(mapper.Tick(TrackedHand(held)));
    constexpr int kTicks = 50;  // 1 s
    democap::v1::Frame last;
    for (int i = 0; i < kTicks; ++i) last = mapper.Tick(TrackedHand(held));
    const Eigen::Vector3d moved = Palm(last) - p0;
    const double speed = moved.norm() / (kTicks * kTickS);
    const double want = d <= 0.02 ? 0 : 3.0 * (std::min(d, 0.15) - 0.02);
    if (want == 0) {
      EXPECT_EQ(moved.norm(), 0.0) << "d " << d;
    } else {
      EXPECT_NEAR(speed, want, 0.01 * want) << "d " << d;
      EXPECT_GT(moved.normalized().dot(dir), 1 - 1e-9) << "d " << d;
    }
    EXPECT_EQ(last.hands(0).mode(), kVelocity);
    EXPECT_EQ(ToEigen(last.hands(0).neutral_m()), neutral);
    EXPECT_EQ(ToEigen(last.hands(0).tracked().palm_position_m()), held);
  }
}

// Orientation (and the hand's shape) follow the tracked hand in both modes:
// the virtual hand is the tracked one translated.
TEST(HandMappingTest, OrientationFollowsInBothModes) {
  for (HandControlMode mode : {kPosition, kVelocity}) {
    HandMapping m;
    m.set_right_mode(mode);
    m.set_position_scale(2);
    Mapper mapper(m);
    mapper.Tick(TrackedHand({0, 0.2, 0}));
    for (int i = 1; i <= 20; ++i) {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(0.05 * i, Eigen::Vector3d(0.3, 1, 0.2).normalized()));
      const auto tracked = TrackedHand(Eigen::Vector3d(0.004 * i, 0.2, 0.05), q);
      const auto f = mapper.Tick(tracked);
      const auto& v = f.hands(0).hand();
      EXPECT_EQ(v.palm_orientation().SerializeAsString(),
                tracked.palm_orientation().SerializeAsString());
      const Eigen::Vector3d offset = Palm(f) - ToEigen(tracked.palm_position_m());
      const auto& vb = v.digits(0).bones(0);
      const auto& tb = tracked.digits(0).bones(0);
      EXPECT_LT((ToEigen(vb.prev_joint_m()) - ToEigen(tb.prev_joint_m()) - offset).norm(), 1e-12);
      EXPECT_LT((ToEigen(vb.next_joint_m()) - ToEigen(tb.next_joint_m()) - offset).norm(), 1e-12);
      EXPECT_EQ(vb.rotation().SerializeAsString(), tb.rotation().SerializeAsString());
    }
  }
}

TEST(HandMappingTest, PositionModeScalesFromTheAnchor) {
  HandMapping m;
  m.set_position_scale(2.5);
  Mapper mapper(m);
  const Eigen::Vector3d a(0.05, 0.25, -0.1);
  EXPECT_EQ(Palm(mapper.Tick(TrackedHand(a))), a);
  const Eigen::Vector3d d(0.02, -0.01, 0.03);
  EXPECT_LT((Palm(mapper.Tick(TrackedHand(a + d))) - (a + 2.5 * d)).norm(), 1e-12);
  EXPECT_EQ(mapper.Tick(TrackedHand(a + d)).hands(0).mode(), kPosition);
}

// The automatic rule with hysteresis: position → velocity only beyond the
// gross distance, back only within the fine distance; a distance hovering
// about one threshold (inside the band on the other side) switches once.
TEST(HandMappingTest, SwitchesOncePerBandCrossingAndNeverJumps) {
  Mapper mapper{HandMapping()};
  uint64_t seed = 12345;  // a fixed LCG: the hover noise is the same every run
  const auto noise = [&] {
    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
    return (static_cast<double>(seed >> 11) / 9007199254740992.0 - 0.5);  // [-0.5, 0.5)
  };
  int switches = 0;
  HandControlMode mode = kPosition;
  Eigen::Vector3d prev_virtual = Eigen::Vector3d::Zero();
  Eigen::Vector3d tracked(0, 0.2, 0);
  for (int tick = 0; tick < 1000; ++tick) {
    // 0-249 hover about the gross distance (0.15 ± 0.04: crosses it, never
    // back below the fine one); 250-499 hover about the fine distance (0.10 ± 0.04);
    // 500-749 about the gross again; then far.
    const double centre = tick < 250 ? 0.15 : tick < 500 ? 0.10 : tick < 750 ? 0.15 : 1.0;
    mapper.distance = centre + 0.08 * noise();
    tracked += Eigen::Vector3d(0.002 * noise(), 0.002 * noise(), 0.002 * noise());
    if (tick % 100 == 0)
      tracked.x() += 0.05;  // the hand steps: in velocity mode it moves the virtual hand
    const auto f = mapper.Tick(TrackedHand(tracked));
    const Eigen::Vector3d v = Palm(f);
    if (tick > 0) {
      const double allowed = ToEigen(f.hands(0).hand().palm_velocity_m_s()).norm() * kTickS;
      if (f.hands(0).mode() != mode) {
        ++switches;
        EXPECT_LT((v - prev_virtual).norm(), allowed + 0.001) << "tick " << tick;
      }
    }
    mode = f.hands(0).mode();
    prev_virtual = v;
  }
  // Up to velocity in the first hover, down in the second, up in the third;
  // the last stretch (far) stays in velocity.
  EXPECT_EQ(switches, 3);
  EXPECT_EQ(mode, kVelocity);
}

// Re-anchoring: the switch and a change of options keep the virtual palm
// where it was, though the tracked hand is far from it.
TEST(HandMappingTest, ReanchorsAtSwitchesAndNewOptions) {
  HandMapping m;
  m.set_right_mode(kVelocity);
  Mapper mapper(m);
  mapper.Tick(TrackedHand({0, 0.2, 0}));
  democap::v1::Frame f;
  for (int i = 0; i < 100; ++i) f = mapper.Tick(TrackedHand({0.1, 0.2, 0}));
  const Eigen::Vector3d far = Palm(f);
  EXPECT_GT(far.x(), 0.4);  // 2 s at 0.24 m/s
  m.set_right_mode(kPosition);
  m.set_position_scale(3);
  SetOptions(Resolved(m), &mapper.state);
  f = mapper.Tick(TrackedHand({0.1, 0.2, 0}));
  EXPECT_EQ(Palm(f), far);
  EXPECT_EQ(f.hands(0).mode(), kPosition);
  f = mapper.Tick(TrackedHand({0.11, 0.2, 0}));
  EXPECT_NEAR(Palm(f).x() - far.x(), 0.03, 1e-12);
  // A hand lost and found again continues from its last virtual pose.
  democap::v1::Frame empty;
  TickHands none;
  MapHands([](int) { return std::optional<double>(); }, &mapper.state, &none, &empty);
  const Eigen::Vector3d before = Palm(f);
  f = mapper.Tick(TrackedHand({-0.2, 0.3, 0.1}));
  EXPECT_EQ(Palm(f), before);
}

TEST(HandMappingTest, EncodingCoversTheState) {
  Mapper a{HandMapping()}, b{HandMapping()};
  a.Tick(TrackedHand({0, 0.2, 0}));
  b.Tick(TrackedHand({0, 0.2, 0}));
  std::string ea, eb;
  EncodeHandMapping(a.state, &ea);
  EncodeHandMapping(b.state, &eb);
  EXPECT_EQ(ea, eb);
  b.Tick(TrackedHand({0, 0.2, 1e-9}));
  eb.clear();
  EncodeHandMapping(b.state, &eb);
  EXPECT_NE(ea, eb);
}

// The recommended view: the workspace while the hand is in gross motion, a
// close-up on it in fine motion, eased (no step bigger than 1 − e^(−0.02/0.4)
// ≈ 4.9 % of the way per tick); nothing without a mapping.
TEST(RecommendedViewTest, CloseUpInFineMotionWorkspaceInGrossEased) {
  ViewEasing easing;
  democap::v1::RecommendedView view;
  democap::v1::Frame bare;
  EXPECT_FALSE(UpdateView(bare, &easing, &view));
  const auto frame = [](int64_t tick, HandControlMode mode, double distance) {
    democap::v1::Frame f;
    f.set_tick(tick);
    *f.mutable_hand_mapping() = Resolved(HandMapping());
    auto* hs = f.add_hands();
    *hs->mutable_hand() = TrackedHand({0.3, 0.1, 0.2});
    hs->set_mode(mode);
    hs->set_target_distance_m(distance);
    return f;
  };
  ASSERT_TRUE(UpdateView(frame(0, kVelocity, 0.8), &easing, &view));
  EXPECT_EQ(view.distance_m(), kWorkspaceDistanceM);
  EXPECT_EQ(view.mode(), kVelocity);
  double last = view.distance_m();
  for (int64_t t = 1; t <= 150; ++t) {  // 3 s of fine motion
    ASSERT_TRUE(UpdateView(frame(t, kPosition, 0.05), &easing, &view));
    EXPECT_EQ(view.mode(), kPosition);
    EXPECT_LT(view.distance_m(), last);
    EXPECT_LE(last - view.distance_m(), 0.05 * (kWorkspaceDistanceM - kCloseUpDistanceM));
    last = view.distance_m();
  }
  EXPECT_NEAR(view.distance_m(), kCloseUpDistanceM, 0.01);
  EXPECT_NEAR(view.target_m().x(), 0.3, 0.01);
  // Position mode but far from any target (beyond the gross distance): the workspace.
  for (int64_t t = 151; t <= 300; ++t)
    ASSERT_TRUE(UpdateView(frame(t, kPosition, 0.5), &easing, &view));
  EXPECT_NEAR(view.distance_m(), kWorkspaceDistanceM, 0.01);
  EXPECT_NEAR(view.fov_deg(), kWorkspaceFovDeg, 0.1);
}

}  // namespace
}  // namespace democap::core
