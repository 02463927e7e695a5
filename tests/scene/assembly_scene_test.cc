// Assembly rules inside the physical scene (capture framework §II-B..F): a
// scripted pinch carries a part onto its mate; conditions at their
// boundaries, merging into one body, order refusals, guidance, screwing.
#include <gtest/gtest.h>

#include <functional>

#include "scene_harness.h"
#include "scripted_hand.h"
#include "server/assembly/guidance.h"

namespace democap::scene {
namespace {

using democap::v1::HAND_SIDE_RIGHT;
using testing::ScriptedPinchAt;

constexpr char kTwoBoxes[] = R"pb(
  name: "two"
  classes {
    name: "base"
    mesh: "box:0.03,0.01,0.03"
    color { r: 40 g: 200 b: 128 }
  }
  classes {
    name: "top"
    mesh: "box:0.02,0.01,0.02"
    color { r: 127 g: 128 b: 255 }
  }
  classes { name: "third" mesh: "box:0.02,0.01,0.02" }
  instances {
    name: "base"
    part_class: "base"
    initial_pose { position_m { y: 0.01 } }
  }
  instances {
    name: "top"
    part_class: "top"
    initial_pose { position_m { x: 0.15 y: 0.01 } }
  }
  instances {
    name: "third"
    part_class: "third"
    initial_pose { position_m { x: -0.15 y: 0.01 } }
  }
  mates {
    name: "top_on_base"
    part_a: "base"
    part_b: "top"
    b_in_a { position_m { y: 0.02 } }
  }
  mates {
    name: "third_on_top"
    part_a: "top"
    part_b: "third"
    b_in_a { position_m { y: 0.02 } }
  }
  precedence { mate: "third_on_top" after: "top_on_base" }
)pb";

Eigen::Isometry3d At(const Eigen::Vector3d& p,
                     const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = R;
  t.translation() = p;
  return t;
}

// Pinches the part at `from` (a 4 cm wide box), carries it along a lift,
// travel and descent to `to`, then holds. Returns every frame. With
// `part_goal`, `to` is instead computed once the part is grasped so that the
// part itself ends exactly at part_goal(world poses of the parts) — a part
// resting on its point collider sits a few hundredths of a degree off level.
using PartGoal = std::function<Eigen::Isometry3d(const PhysicsScene&)>;
std::vector<democap::v1::Frame> Carry(testing::SceneDriver& d, const Eigen::Isometry3d& from,
                                      Eigen::Isometry3d to, int hold = 10,
                                      const PartGoal& part_goal = {}, int part = -1) {
  std::vector<democap::v1::Frame> frames;
  for (int i = 0; i < 4; ++i)
    frames.push_back(d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, from, 0.06)));
  for (int i = 0; i < 6; ++i)
    frames.push_back(d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, from, 0.039)));
  if (part_goal) to = part_goal(d.scene()) * (d.scene().PartPose(part).inverse() * from);
  const Eigen::Isometry3d up =
      At(from.translation() + Eigen::Vector3d(0, 0.06, 0), from.rotation());
  const Eigen::Isometry3d over = At(to.translation() + Eigen::Vector3d(0, 0.06, 0), to.rotation());
  auto go = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, int n) {
    for (int i = 1; i <= n; ++i) {
      const double f = static_cast<double>(i) / n;
      Eigen::Isometry3d t = At(a.translation() + f * (b.translation() - a.translation()),
                               Eigen::Quaterniond(a.rotation())
                                   .slerp(f, Eigen::Quaterniond(b.rotation()))
                                   .toRotationMatrix());
      frames.push_back(d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, t, 0.039)));
    }
  };
  go(from, up, 15);
  go(up, over, 25);
  go(over, to, 15);
  for (int i = 0; i < hold; ++i)
    frames.push_back(d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, to, 0.039)));
  return frames;
}

int Count(const std::vector<democap::v1::Frame>& frames, democap::v1::EventKind kind) {
  int n = 0;
  for (const auto& f : frames) n += static_cast<int>(testing::EventsOf(f, kind).size());
  return n;
}

// Carries top to T_base_top relative to where base rests.
bool Assembles(const Eigen::Isometry3d& T_base_top) {
  auto model = testing::ModelFromText(kTwoBoxes);
  testing::SceneDriver d(*model);
  auto frames = Carry(
      d, At({0.15, 0.01, 0}), Eigen::Isometry3d::Identity(), 10,
      [&](const PhysicsScene& s) { return Eigen::Isometry3d(s.PartPose(0) * T_base_top); }, 1);
  return Count(frames, democap::v1::EVENT_KIND_ASSEMBLED) == 1;
}

// Seated pose of top in base's frame: (0, 0.02, 0); 5 mm above it the position condition holds.
const Eigen::Vector3d kAbove(0, 0.025, 0);

TEST(AssemblyScene, BetaAtTheBoundary) {
  EXPECT_TRUE(Assembles(At(
      kAbove, Eigen::AngleAxisd(testing::Rad(9.9), Eigen::Vector3d::UnitZ()).toRotationMatrix())));
  EXPECT_FALSE(Assembles(At(
      kAbove, Eigen::AngleAxisd(testing::Rad(10.1), Eigen::Vector3d::UnitZ()).toRotationMatrix())));
}

TEST(AssemblyScene, GammaAtTheBoundary) {
  EXPECT_TRUE(Assembles(At(
      kAbove, Eigen::AngleAxisd(testing::Rad(9.9), Eigen::Vector3d::UnitY()).toRotationMatrix())));
  EXPECT_FALSE(Assembles(At(
      kAbove, Eigen::AngleAxisd(testing::Rad(10.1), Eigen::Vector3d::UnitY()).toRotationMatrix())));
}

TEST(AssemblyScene, RadiusAtTheBoundary) {
  EXPECT_TRUE(Assembles(At({0, 0.02 + 0.0095, 0})));
  EXPECT_FALSE(Assembles(At({0, 0.02 + 0.0105, 0})));
}

TEST(AssemblyScene, MergedBodyMovesAsOneAndSnapsToTheCadPose) {
  auto model = testing::ModelFromText(kTwoBoxes);
  testing::SceneDriver d(*model);
  const Eigen::Isometry3d goal =
      At(kAbove + Eigen::Vector3d(0, 0.01, 0),
         Eigen::AngleAxisd(testing::Rad(5), Eigen::Vector3d::UnitY()).toRotationMatrix());
  auto frames = Carry(d, At({0.15, 0.01, 0}), goal, 2);
  ASSERT_EQ(Count(frames, democap::v1::EVENT_KIND_ASSEMBLED), 1);
  auto& s = d.scene();
  const int base = s.PartIndex("base"), top = s.PartIndex("top");
  EXPECT_EQ(s.BodyOf(base), s.BodyOf(top));
  const Eigen::Isometry3d desired = At({0, 0.02, 0});
  auto rel = [&] { return Eigen::Isometry3d(s.PartPose(base).inverse() * s.PartPose(top)); };
  EXPECT_LT((rel().matrix() - desired.matrix()).norm(), 1e-6) << "snapped to the CAD pose";
  // Holding only the top, carry both 10 cm and turn them 30°.
  const Eigen::Isometry3d before = s.PartPose(base);
  const Eigen::Isometry3d far =
      At(goal.translation() + Eigen::Vector3d(0.1, 0.08, 0),
         Eigen::AngleAxisd(testing::Rad(30), Eigen::Vector3d::UnitY()).toRotationMatrix());
  for (int i = 1; i <= 30; ++i) {
    const double f = i / 30.0;
    auto t = At(goal.translation() + f * (far.translation() - goal.translation()),
                Eigen::Quaterniond(goal.rotation())
                    .slerp(f, Eigen::Quaterniond(far.rotation()))
                    .toRotationMatrix());
    auto fr = d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, t, 0.039));
    ASSERT_EQ(fr.parts(base).body(), fr.parts(top).body());
    EXPECT_NE(fr.parts(base).grasped_by(), democap::v1::GRASP_HOLDER_NONE)
        << "the hand holds the merged body";
  }
  EXPECT_GT((s.PartPose(base).translation() - before.translation()).norm(), 0.1);
  EXPECT_LT((rel().matrix() - desired.matrix()).norm(), 1e-6) << "relative pose kept while carried";
}

TEST(AssemblyScene, PrecedenceRefusesThenAllowsAndArrowsPointAtAllowedTargets) {
  auto model = testing::ModelFromText(kTwoBoxes);
  testing::SceneDriver d(*model);
  // third onto top first: refused (only after top_on_base).
  auto first = Carry(d, At({-0.15, 0.01, 0}), At({0.15, 0.035, 0}));
  // Take it back before letting go, so that it does not rest on top.
  for (int i = 1; i <= 25; ++i)
    first.push_back(d.StepRight(
        ScriptedPinchAt(HAND_SIDE_RIGHT, At({0.15 - 0.3 * i / 25.0, 0.035, 0}), 0.039)));
  EXPECT_EQ(Count(first, democap::v1::EVENT_KIND_ASSEMBLED), 0);
  EXPECT_EQ(Count(first, democap::v1::EVENT_KIND_REFUSED), 1);
  // While third is held no arrow: its only liaison is not allowed yet.
  for (const auto& f : first) {
    if (f.parts(2).grasped_by() != democap::v1::GRASP_HOLDER_NONE) {
      EXPECT_EQ(f.arrows_size(), 0);
    }
  }
  for (int i = 0; i < 10; ++i)
    d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, At({-0.15, 0.035, 0}), 0.08));
  for (int i = 0; i < 40; ++i) d.StepRight(std::nullopt);
  // Now top (third fell back beside it) onto base; while held, one arrow to base.
  const Eigen::Isometry3d top_now = d.scene().PartPose(d.scene().PartIndex("top"));
  auto second = Carry(d, At(top_now.translation()), At(kAbove + Eigen::Vector3d(0, 0.01, 0)));
  EXPECT_EQ(Count(second, democap::v1::EVENT_KIND_ASSEMBLED), 1);
  bool saw_arrow = false;
  for (const auto& f : second) {
    if (f.parts(1).grasped_by() == democap::v1::GRASP_HOLDER_NONE || f.arrows_size() == 0) continue;
    saw_arrow = true;
    ASSERT_EQ(f.arrows_size(), 1);
    EXPECT_EQ(f.arrows(0).from_instance(), "top");
    EXPECT_EQ(f.arrows(0).to_instance(), "base");
    // 127 -> 255, 128 -> 0, 255 -> 127; half transparent.
    EXPECT_EQ(f.arrows(0).color().r(), 255u);
    EXPECT_EQ(f.arrows(0).color().g(), 0u);
    EXPECT_EQ(f.arrows(0).color().b(), 127u);
    EXPECT_EQ(f.arrows(0).color().alpha(), 0.5);
    break;
  }
  EXPECT_TRUE(saw_arrow);
  EXPECT_GE(Count(second, democap::v1::EVENT_KIND_GUIDANCE), 1);
}

constexpr char kBolt[] = R"pb(
  name: "bolted"
  classes { name: "base" mesh: "box:0.03,0.01,0.03" }
  classes {
    name: "bolt"
    mesh: "box:0.02,0.01,0.02"
    thread { pitch_m: 0.0007 length_m: 0.004 }
  }
  instances {
    name: "base"
    part_class: "base"
    initial_pose { position_m { y: 0.01 } }
  }
  instances {
    name: "bolt"
    part_class: "bolt"
    initial_pose { position_m { x: 0.15 y: 0.01 } }
  }
  mates {
    name: "bolt"
    part_a: "base"
    part_b: "bolt"
    kind: KIND_THREADED
    b_in_a { position_m { y: 0.016 } }
  }
)pb";

TEST(AssemblyScene, ScrewAdvancesOnePitchPerTurnCompletesAtLengthAndFreesTheTarget) {
  auto model = testing::ModelFromText(kBolt);
  testing::SceneDriver d(*model);
  auto& s = d.scene();
  // Entry pose: seated pose backed out by TL = 4 mm, i.e. y = 0.01 + 0.016 + 0.004.
  const Eigen::Vector3d entry(0, 0.030, 0);
  auto frames = Carry(d, At({0.15, 0.01, 0}), At(entry + Eigen::Vector3d(0, 0.003, 0)), 3);
  ASSERT_TRUE(s.ScrewAdvance("bolt").has_value()) << "inserted";
  EXPECT_EQ(*s.ScrewAdvance("bolt"), 0.0);
  const Eigen::Isometry3d base_fixed = s.PartPose(s.PartIndex("base"));
  // Turn the hand clockwise seen from above (about −y, the direction of
  // advance of a right-hand thread) 10° a tick: 36 ticks = one turn.
  auto grip = [&](double deg) {
    return At(entry,
              Eigen::AngleAxisd(testing::Rad(-deg), Eigen::Vector3d::UnitY()).toRotationMatrix());
  };
  // The hand moves to the inserted bolt's axis first (it was 3 mm above).
  for (int i = 0; i < 3; ++i) d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(0), 0.039));
  double deg = 0;
  for (int i = 0; i < 36; ++i)
    d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(deg += 10), 0.039));
  ASSERT_TRUE(s.ScrewAdvance("bolt").has_value());
  EXPECT_NEAR(*s.ScrewAdvance("bolt"), 0.0007, 0.0007 * 0.02);
  EXPECT_EQ(s.PartPose(s.PartIndex("base")).matrix(), base_fixed.matrix()) << "target held fixed";
  // TL/pitch = 5.714 turns: done on the tick that reaches 2057°, not before.
  int done_at = -1;
  for (int i = 0; i < 250 && done_at < 0; ++i) {
    auto f = d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(deg += 10), 0.039));
    if (!testing::EventsOf(f, democap::v1::EVENT_KIND_SCREW_DONE).empty())
      done_at = static_cast<int>(deg);
    if (done_at < 0) {
      EXPECT_LT(deg, 360.0 * 0.004 / 0.0007 + 10);
      EXPECT_EQ(s.PartPose(s.PartIndex("base")).matrix(), base_fixed.matrix());
    } else {
      EXPECT_EQ(testing::EventsOf(f, democap::v1::EVENT_KIND_ASSEMBLED).size(), 1u);
    }
  }
  ASSERT_GT(done_at, 0);
  EXPECT_GE(done_at, 360.0 * 0.004 / 0.0007);
  EXPECT_FALSE(s.ScrewAdvance("bolt").has_value());
  EXPECT_EQ(s.BodyOf(0), s.BodyOf(1));
  // Freed: lifting the bolt now lifts the base.
  for (int i = 1; i <= 20; ++i)
    d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT,
                                At(entry + Eigen::Vector3d(0, 0.003 * i, 0), grip(deg).rotation()),
                                0.039));
  EXPECT_GT(s.PartPose(s.PartIndex("base")).translation().y(), base_fixed.translation().y() + 0.04);
}

// A bolt driven by a ratchet screwdriver (§II-F, Fig. 17): the hand inserts
// the bolt and lets go; it picks up the screwdriver standing on the table,
// brings its tip 2 mm over the bolt's head and turns it in 90° wrist strokes,
// clockwise seen from above, turning back between them. Each stroke advances
// the bolt a quarter pitch; turning back (the ratchet slips) and turning with
// the tip away from the head do nothing; it completes at TL and frees the base.
constexpr char kBoltAndDriver[] = R"pb(
  name: "driven"
  classes { name: "base" mesh: "box:0.03,0.01,0.03" }
  classes {
    name: "bolt"
    mesh: "box:0.02,0.01,0.02"
    thread { pitch_m: 0.0007 length_m: 0.004 }
  }
  classes {
    name: "driver"
    mesh: "box:0.01,0.05,0.01"
    tool: true
    ratchet: true
    tool_tip { position_m { y: -0.05 } }
  }
  instances {
    name: "base"
    part_class: "base"
    initial_pose { position_m { y: 0.01 } }
  }
  instances {
    name: "bolt"
    part_class: "bolt"
    initial_pose { position_m { x: 0.15 y: 0.01 } }
  }
  instances {
    name: "driver"
    part_class: "driver"
    initial_pose { position_m { x: -0.15 y: 0.05 } }
  }
  mates {
    name: "bolt"
    part_a: "base"
    part_b: "bolt"
    kind: KIND_THREADED
    b_in_a { position_m { y: 0.016 } }
  }
)pb";

TEST(AssemblyScene, RatchetScrewdriverDrivesTheBoltInStrokesOnlyWhenItsTipEngagesTheHead) {
  auto model = testing::ModelFromText(kBoltAndDriver);
  ASSERT_TRUE(model);
  testing::SceneDriver d(*model);
  auto& s = d.scene();
  const Eigen::Vector3d entry(0, 0.030, 0);
  Carry(d, At({0.15, 0.01, 0}), At(entry + Eigen::Vector3d(0, 0.003, 0)), 3);
  ASSERT_TRUE(s.ScrewAdvance("bolt").has_value()) << "inserted";
  // Let go of the bolt: the hand leaves; the bolt stays on its hole axis.
  for (int i = 0; i < 10; ++i) d.StepRight(std::nullopt);
  const int bolt = s.PartIndex("bolt"), driver = s.PartIndex("driver");
  ASSERT_EQ(s.Holder(bolt), democap::v1::GRASP_HOLDER_NONE);
  const Eigen::Isometry3d bolt_inserted = s.PartPose(bolt);
  // Pick up the screwdriver by its middle (2 cm wide).
  const Eigen::Isometry3d pick = At({-0.15, 0.05, 0});
  for (int i = 0; i < 4; ++i) d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, pick, 0.04));
  for (int i = 0; i < 8; ++i) d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, pick, 0.019));
  ASSERT_EQ(s.Holder(driver), democap::v1::GRASP_HOLDER_RIGHT);
  // Grip pose for a tip `gap` above the head (the bolt's top, y = 0.04), at
  // `dx` beside its axis, turned by `deg` clockwise seen from above.
  auto grip = [&](double gap, double deg, double dx = 0) {
    const double advance = s.ScrewAdvance("bolt").value_or(0.004);
    return At({dx, 0.040 - advance + gap + 0.05, 0},
              Eigen::AngleAxisd(testing::Rad(-deg), Eigen::Vector3d::UnitY()).toRotationMatrix());
  };
  auto move = [&](const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, int n) {
    for (int i = 1; i <= n; ++i) {
      const double f = static_cast<double>(i) / n;
      d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT,
                                  At(a.translation() + f * (b.translation() - a.translation()),
                                     Eigen::Quaterniond(a.rotation())
                                         .slerp(f, Eigen::Quaterniond(b.rotation()))
                                         .toRotationMatrix()),
                                  0.019));
    }
  };
  // Held 2 cm beside the head (not engaged), a whole turn does nothing.
  move(pick, grip(0.002, 0, 0.02), 30);
  for (int deg = 10; deg <= 360; deg += 10)
    d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(0.002, deg, 0.02), 0.019));
  EXPECT_EQ(*s.ScrewAdvance("bolt"), 0.0) << "a tip 2 cm from the head does not engage";
  // Engaged: strokes of 90°, 10° a tick, and back.
  move(grip(0.002, 360, 0.02), grip(0.002, 0), 10);
  ASSERT_EQ(s.Holder(driver), democap::v1::GRASP_HOLDER_RIGHT);
  const Eigen::Isometry3d base_fixed = s.PartPose(s.PartIndex("base"));
  int strokes = 0, done_at_stroke = -1;
  while (done_at_stroke < 0 && strokes < 40) {
    ++strokes;
    for (int deg = 10; deg <= 90 && done_at_stroke < 0; deg += 10) {
      auto f = d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(0.002, deg), 0.019));
      if (!testing::EventsOf(f, democap::v1::EVENT_KIND_SCREW_DONE).empty())
        done_at_stroke = strokes;
    }
    if (done_at_stroke >= 0) break;
    const double after_forward = *s.ScrewAdvance("bolt");
    if (strokes == 4) {
      EXPECT_NEAR(after_forward, 0.0007, 0.0007 * 0.02) << "four 90° strokes: one pitch";
    }
    for (int deg = 80; deg >= 0; deg -= 10)
      d.StepRight(ScriptedPinchAt(HAND_SIDE_RIGHT, grip(0.002, deg), 0.019));
    EXPECT_EQ(*s.ScrewAdvance("bolt"), after_forward)
        << "turning back, the ratchet slips (stroke " << strokes << ")";
    EXPECT_EQ(s.PartPose(s.PartIndex("base")).matrix(), base_fixed.matrix()) << "target held fixed";
  }
  // TL/pitch = 5.714 turns = 22.86 strokes: done on the 23rd.
  EXPECT_EQ(done_at_stroke, 23);
  EXPECT_FALSE(s.ScrewAdvance("bolt").has_value());
  EXPECT_EQ(s.BodyOf(s.PartIndex("base")), s.BodyOf(bolt));
  // The bolt went down by TL along its axis from where it was inserted.
  EXPECT_NEAR((bolt_inserted.translation() - s.PartPose(bolt).translation()).y(), 0.004, 1e-6);
  EXPECT_NE(s.BodyOf(driver), s.BodyOf(bolt)) << "the tool is not assembled";
}

}  // namespace
}  // namespace democap::scene
