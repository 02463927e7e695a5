// Grasps in the physical scene (capture framework §II-E; DESIGN "Grasp"):
// scripted hands close on parts; the grasp, the release and the collider
// level change exactly on the 5th agreeing frame, with their events; flicker
// never grasps; one digit or a resting palm never grasps; either hand or both
// may hold a part; a lost hand lets go through the same hysteresis.
#include <gtest/gtest.h>

#include "scene_harness.h"
#include "scripted_hand.h"

namespace democap::testing {
namespace {

using democap::v1::COLLIDER_LEVEL_ACCURATE;
using democap::v1::COLLIDER_LEVEL_FAST;
using democap::v1::EVENT_KIND_GRASP;
using democap::v1::EVENT_KIND_RELEASE;
using democap::v1::GRASP_HOLDER_BOTH;
using democap::v1::GRASP_HOLDER_LEFT;
using democap::v1::GRASP_HOLDER_NONE;
using democap::v1::GRASP_HOLDER_RIGHT;
using democap::v1::HAND_SIDE_LEFT;
using democap::v1::HAND_SIDE_RIGHT;

// A 4 cm cube resting on the table (top face at y = 0).
constexpr char kCube[] = R"pb(
  name: "cube"
  classes { name: "cube" mesh: "box:0.02,0.02,0.02" density_kg_m3: 700 }
  instances {
    name: "cube"
    part_class: "cube"
    initial_pose { position_m { y: 0.02 } }
  }
)pb";

// A 20 × 4 × 4 cm bar along x, for two hands.
constexpr char kBar[] = R"pb(
  name: "bar"
  classes { name: "bar" mesh: "box:0.1,0.02,0.02" density_kg_m3: 700 }
  instances {
    name: "bar"
    part_class: "bar"
    initial_pose { position_m { y: 0.02 } }
  }
)pb";

const Eigen::Vector3d kGrip(0, 0.02, 0);  // the cube's centre
constexpr double kOpen = 0.06;            // tips 1 cm clear of each face
constexpr double kClosed = 0.039;         // tips 0.5 mm into each face

Hand Pinch(double gap, const Eigen::Vector3d& shift = Eigen::Vector3d::Zero(),
           democap::v1::HandSide side = HAND_SIDE_RIGHT) {
  return ScriptedPinch(side, kGrip + Eigen::Vector3d(0, 0.08, 0.03) + shift, kGrip + shift, gap);
}

// A pinch on the bar at x, the pinch axis along z (hand turned about y).
Hand BarPinch(democap::v1::HandSide side, double x, double gap, double lift = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() =
      Eigen::AngleAxisd(side == HAND_SIDE_RIGHT ? M_PI / 2 : -M_PI / 2, Eigen::Vector3d::UnitY())
          .toRotationMatrix();
  T.translation() = Eigen::Vector3d(x, 0.02 + lift, 0);
  return ScriptedPinchAt(side, T, gap);
}

TEST(SceneGrasp, GraspAndReleaseHappenOnTheFifthFrameWithEventsAndColliderSwap) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 10; ++i) {
    const Frame f = d.StepRight(Pinch(kOpen));
    ASSERT_EQ(ContactCount(f), 0) << "open hand touches nothing";
  }
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(Pinch(kClosed));
    ASSERT_EQ(f.parts_size(), 1);
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_THUMB, "cube")) << "frame " << i;
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_INDEX, "cube")) << "frame " << i;
    const auto grasps = EventsOf(f, EVENT_KIND_GRASP);
    if (i < 5) {
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_NONE) << "frame " << i;
      EXPECT_EQ(f.parts(0).collider(), COLLIDER_LEVEL_ACCURATE) << "frame " << i;
      EXPECT_EQ(f.events_size(), 0) << "frame " << i;
    } else {
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_RIGHT);
      EXPECT_EQ(f.parts(0).collider(), COLLIDER_LEVEL_FAST);
      ASSERT_EQ(f.events_size(), 1);
      ASSERT_EQ(grasps.size(), 1u);
      EXPECT_EQ(grasps[0].tick(), f.tick());
      EXPECT_EQ(grasps[0].hand(), HAND_SIDE_RIGHT);
      EXPECT_EQ(grasps[0].part(), "cube");
    }
  }
  // Held: no further events, contacts persist on the fast collider.
  for (int i = 0; i < 20; ++i) {
    const Frame f = d.StepRight(Pinch(kClosed));
    EXPECT_EQ(f.events_size(), 0);
    EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_RIGHT);
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_THUMB, "cube"));
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_INDEX, "cube"));
  }
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(Pinch(kOpen));
    EXPECT_EQ(ContactCount(f), 0) << "frame " << i;
    const auto releases = EventsOf(f, EVENT_KIND_RELEASE);
    if (i < 5) {
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_RIGHT) << "frame " << i;
      EXPECT_EQ(f.parts(0).collider(), COLLIDER_LEVEL_FAST) << "frame " << i;
      EXPECT_EQ(f.events_size(), 0) << "frame " << i;
    } else {
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_NONE);
      EXPECT_EQ(f.parts(0).collider(), COLLIDER_LEVEL_ACCURATE);
      ASSERT_EQ(f.events_size(), 1);
      ASSERT_EQ(releases.size(), 1u);
      EXPECT_EQ(releases[0].tick(), f.tick());
      EXPECT_EQ(releases[0].hand(), HAND_SIDE_RIGHT);
      EXPECT_EQ(releases[0].part(), "cube");
    }
  }
}

TEST(SceneGrasp, FlickeringContactNeverGrasps) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 4; ++i) {
      const Frame f = d.StepRight(Pinch(kClosed));
      EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_THUMB, "cube"));
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_NONE) << "round " << round << " frame " << i;
      EXPECT_EQ(f.events_size(), 0);
    }
    const Frame f = d.StepRight(Pinch(kOpen));
    EXPECT_EQ(ContactCount(f), 0);
    EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_NONE);
    EXPECT_EQ(f.events_size(), 0);
  }
  // The same closed pose does grasp once it holds for 5 frames.
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(Pinch(kClosed));
    EXPECT_EQ(f.parts(0).grasped_by() == GRASP_HOLDER_RIGHT, i == 5) << "frame " << i;
  }
}

TEST(SceneGrasp, FlickeringOpeningNeverReleases) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 5; ++i) d.StepRight(Pinch(kClosed));
  ASSERT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 4; ++i) {
      const Frame f = d.StepRight(Pinch(kOpen));
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_RIGHT);
      EXPECT_EQ(f.events_size(), 0);
    }
    const Frame f = d.StepRight(Pinch(kClosed));
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_INDEX, "cube"));
    EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_RIGHT);
  }
}

// One digit on one face, or the palm and fingers lying on top: contacts are
// reported, but no grasp however long they last.
TEST(SceneGrasp, OneDigitOrAPalmRestingOnTopNeverGrasps) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  struct Case {
    const char* name;
    Hand hand;
    std::vector<democap::v1::Finger> touching;
  };
  // The tips' outer sides are kClosed/2 + 16 mm = 35.5 mm from the grip:
  // with the grip 55 mm off the centre, the index's outer side is 0.5 mm into
  // the -x face (the thumb's into the +x face), the other tip 9 cm away.
  const std::vector<Case> cases = {
      {"index alone", Pinch(kClosed, Eigen::Vector3d(-0.055, 0, 0)), {democap::v1::FINGER_INDEX}},
      {"thumb alone", Pinch(kClosed, Eigen::Vector3d(0.055, 0, 0)), {democap::v1::FINGER_THUMB}},
      {"flat hand on top",
       ScriptedFlatHand(HAND_SIDE_RIGHT, Eigen::Vector3d(0, 0.04 + 0.012 - 0.0005, 0.045)),
       {democap::v1::FINGER_PALM, democap::v1::FINGER_MIDDLE, democap::v1::FINGER_RING}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    SceneDriver d(*model);
    for (int i = 0; i < 25; ++i)
      d.StepRight(std::nullopt);  // settled (it starts exactly touching the table)
    for (int i = 0; i < 20; ++i) {
      const Frame f = d.StepRight(c.hand);
      for (auto finger : c.touching) {
        EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, finger, "cube")) << "frame " << i;
      }
      if (c.touching.size() == 1) {
        EXPECT_EQ(ContactCount(f), 1) << "frame " << i;
      }
      EXPECT_EQ(f.parts(0).grasped_by(), GRASP_HOLDER_NONE) << "frame " << i;
      EXPECT_EQ(f.events_size(), 0);
    }
    EXPECT_LT((d.scene().PartPose(0).translation() - kGrip).norm(), 0.001)
        << "hands do not push parts";
  }
}

TEST(SceneGrasp, PalmAndOpposingFingerGrasp) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  const Hand hook = ScriptedPalmHook(HAND_SIDE_RIGHT, kGrip, 0.02);
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(hook);
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_PALM, "cube")) << "frame " << i;
    EXPECT_TRUE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_INDEX, "cube")) << "frame " << i;
    EXPECT_FALSE(Touches(f, HAND_SIDE_RIGHT, democap::v1::FINGER_THUMB, "cube")) << "frame " << i;
    EXPECT_EQ(f.parts(0).grasped_by() == GRASP_HOLDER_RIGHT, i == 5) << "frame " << i;
  }
  // Held: it follows the palm up.
  for (int i = 1; i <= 25; ++i)
    d.StepRight(Moved(hook, Eigen::Isometry3d(Eigen::Translation3d(0, 0.002 * i, 0))));
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.02 + 0.05, 0.002);
}

TEST(SceneGrasp, BothHandsHoldAPartAndHandItOver) {
  auto model = ModelFromText(kBar);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 3; ++i)
    d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, kOpen), BarPinch(HAND_SIDE_RIGHT, 0.06, kOpen));
  // The right hand closes first and grasps alone; the left joins 2 frames later.
  for (int i = 1; i <= 7; ++i) {
    const double left_gap = i <= 2 ? kOpen : kClosed;
    const Frame f =
        d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, left_gap), BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed));
    const auto grasps = EventsOf(f, EVENT_KIND_GRASP);
    const auto expected = i < 5   ? GRASP_HOLDER_NONE
                          : i < 7 ? GRASP_HOLDER_RIGHT
                                  : GRASP_HOLDER_BOTH;
    EXPECT_EQ(f.parts(0).grasped_by(), expected) << "frame " << i;
    EXPECT_EQ(f.parts(0).collider(), i < 5 ? COLLIDER_LEVEL_ACCURATE : COLLIDER_LEVEL_FAST)
        << "frame " << i;
    if (i == 5 || i == 7) {
      ASSERT_EQ(grasps.size(), 1u) << "frame " << i;
      EXPECT_EQ(grasps[0].hand(), i == 5 ? HAND_SIDE_RIGHT : HAND_SIDE_LEFT);
      EXPECT_EQ(grasps[0].part(), "bar");
    } else {
      EXPECT_TRUE(grasps.empty()) << "frame " << i;
    }
  }
  // Lift 5 cm together.
  for (int i = 1; i <= 25; ++i)
    d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, kClosed, 0.002 * i),
           BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed, 0.002 * i));
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.07, 0.002);
  // The right hand (the one it follows) opens: the left keeps it aloft.
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, kClosed, 0.05),
                           BarPinch(HAND_SIDE_RIGHT, 0.06, kOpen, 0.05));
    EXPECT_EQ(f.parts(0).grasped_by(), i < 5 ? GRASP_HOLDER_BOTH : GRASP_HOLDER_LEFT)
        << "frame " << i;
    EXPECT_EQ(EventsOf(f, EVENT_KIND_RELEASE).size(), i < 5 ? 0u : 1u) << "frame " << i;
    EXPECT_EQ(f.parts(0).collider(), COLLIDER_LEVEL_FAST);
  }
  // The left hand alone carries it 5 cm further up and 5 cm along x.
  for (int i = 1; i <= 25; ++i) {
    const Hand left = BarPinch(HAND_SIDE_LEFT, -0.06 + 0.002 * i, kClosed, 0.05 + 0.002 * i);
    d.Step(left, std::nullopt);
  }
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_LEFT);
  EXPECT_LT((d.scene().PartPose(0).translation() - Eigen::Vector3d(0.05, 0.12, 0)).norm(), 0.003);
  // Released, it falls back to the table.
  for (int i = 0; i < 5; ++i) d.Step(BarPinch(HAND_SIDE_LEFT, -0.01, kOpen, 0.1), std::nullopt);
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_NONE);
  for (int i = 0; i < 50; ++i) d.Step(std::nullopt, std::nullopt);
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.02, 0.002);
}

// Tracking loss (DESIGN "Inputs are aligned to ticks"): the hand's bodies go
// at once; its grasp releases through the normal 5-frame hysteresis (the part
// holds still meanwhile) and the part falls to the table.
TEST(SceneGrasp, ALostHandReleasesAfterFiveFramesAndThePartFalls) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 5; ++i) d.StepRight(Pinch(kClosed));
  ASSERT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
  const Eigen::Vector3d up(0, 0.06, 0);
  for (int i = 1; i <= 30; ++i) d.StepRight(Pinch(kClosed, up * (i / 30.0)));
  const double lifted_y = d.scene().PartPose(0).translation().y();
  ASSERT_NEAR(lifted_y, 0.08, 0.002);
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(std::nullopt);
    EXPECT_EQ(f.hands_size(), 0);
    EXPECT_EQ(f.parts(0).grasped_by(), i < 5 ? GRASP_HOLDER_RIGHT : GRASP_HOLDER_NONE)
        << "frame " << i;
    EXPECT_EQ(f.parts(0).collider(), i < 5 ? COLLIDER_LEVEL_FAST : COLLIDER_LEVEL_ACCURATE)
        << "frame " << i;
    const auto releases = EventsOf(f, EVENT_KIND_RELEASE);
    ASSERT_EQ(releases.size(), i < 5 ? 0u : 1u) << "frame " << i;
    if (i == 5) {
      EXPECT_EQ(releases[0].hand(), HAND_SIDE_RIGHT);
      EXPECT_EQ(releases[0].part(), "cube");
    } else {
      EXPECT_NEAR(f.parts(0).pose().position_m().y(), lifted_y, 0.001)
          << "held still while the hand is lost";
    }
  }
  double min_y = 1;
  for (int i = 0; i < 50; ++i) {
    d.StepRight(std::nullopt);
    min_y = std::min(min_y, d.scene().PartPose(0).translation().y());
  }
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.02, 0.002);
  EXPECT_GT(min_y, 0.02 - 0.002) << "lands on the table, not through it";
  // The hand comes back open where the part was held: no stale bodies or
  // contacts; closed on the part on the table, it grasps again after 5.
  EXPECT_EQ(ContactCount(d.StepRight(Pinch(kOpen, up))), 0);
  const Eigen::Vector3d landed = d.scene().PartPose(0).translation() - kGrip;
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.StepRight(Pinch(kClosed, landed));
    EXPECT_EQ(f.parts(0).grasped_by() == GRASP_HOLDER_RIGHT, i == 5) << "frame " << i;
  }
}

TEST(SceneGrasp, LosingOneOfTwoHoldersKeepsThePartInTheOther) {
  auto model = ModelFromText(kBar);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 5; ++i)
    d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, kClosed), BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed));
  ASSERT_EQ(d.scene().Holder(0), GRASP_HOLDER_BOTH);
  for (int i = 1; i <= 20; ++i)
    d.Step(BarPinch(HAND_SIDE_LEFT, -0.06, kClosed, 0.002 * i),
           BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed, 0.002 * i));
  // Left is the driver (it decided first on the same frame); it is lost.
  for (int i = 1; i <= 5; ++i) {
    const Frame f = d.Step(std::nullopt, BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed, 0.04));
    EXPECT_EQ(f.parts(0).grasped_by(), i < 5 ? GRASP_HOLDER_BOTH : GRASP_HOLDER_RIGHT)
        << "frame " << i;
  }
  for (int i = 1; i <= 20; ++i)
    d.Step(std::nullopt, BarPinch(HAND_SIDE_RIGHT, 0.06, kClosed, 0.04 + 0.002 * i));
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.02 + 0.08, 0.002)
      << "follows the remaining hand";
}

}  // namespace
}  // namespace democap::testing
