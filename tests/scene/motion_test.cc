// How parts move (DESIGN "Interaction rules"): a grasped part keeps the pose
// it had in the hand when grasped, through translation and rotation; parts
// at rest stay put; a grasped part does not pass through a free part or the
// table; a dropped part lands on the table, not in it.
#include <gtest/gtest.h>

#include "scene_harness.h"
#include "scripted_hand.h"
#include "server/common/clock.h"

namespace democap::testing {
namespace {

using democap::v1::GRASP_HOLDER_NONE;
using democap::v1::GRASP_HOLDER_RIGHT;
using democap::v1::HAND_SIDE_RIGHT;

constexpr double kClosed = 0.039;  // tips 0.5 mm into the faces of a 4 cm cube
constexpr double kOpen = 0.07;

// T_world_grip for a pinch at `at`, turned by `yaw` about the world y axis.
Eigen::Isometry3d Grip(const Eigen::Vector3d& at, double yaw = 0) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.translation() = at;
  return T;
}

Hand PinchAt(const Eigen::Isometry3d& T_world_grip, double gap = kClosed) {
  return ScriptedPinchAt(HAND_SIDE_RIGHT, T_world_grip, gap);
}

// Closes on the part at `centre` (settled first) until it is grasped.
void Grasp(SceneDriver& d, const Eigen::Vector3d& centre) {
  for (int i = 0; i < 5; ++i) d.StepRight(PinchAt(Grip(centre)));
  ASSERT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
}

constexpr char kCube[] = R"pb(
  name: "cube"
  classes { name: "cube" mesh: "box:0.02,0.02,0.02" density_kg_m3: 700 }
  instances {
    name: "cube"
    part_class: "cube"
    initial_pose { position_m { y: 0.02 } }
  }
)pb";

TEST(SceneMotion, CarriedPartKeepsItsPoseInTheHandThroughMoveAndTurn) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 25; ++i) d.StepRight(std::nullopt);
  const Eigen::Vector3d c0 = d.scene().PartPose(0).translation();
  Grasp(d, c0);
  const Hand at_grasp = PinchAt(Grip(c0));
  const Eigen::Isometry3d T_palm_part = PalmPose(at_grasp).inverse() * d.scene().PartPose(0);

  // Lift 3 cm (0.2 s), then carry 20 cm along x while turning 45° about y
  // (1 s, 0.2 m/s and 45°/s), then hold still 0.2 s.
  double worst_m = 0, worst_rad = 0;
  auto check = [&](const Hand& hand) {
    const Eigen::Isometry3d expected = PalmPose(hand) * T_palm_part;
    const Eigen::Isometry3d now = d.scene().PartPose(0);
    worst_m = std::max(worst_m, (now.translation() - expected.translation()).norm());
    worst_rad = std::max(worst_rad, AngleRad(now.rotation(), expected.rotation()));
  };
  const Eigen::Vector3d lift(0, 0.03, 0), carry(0.2, 0, 0);
  Hand hand = at_grasp;
  for (int i = 1; i <= 10; ++i) {
    hand = PinchAt(Grip(c0 + lift * (i / 10.0)));
    d.StepRight(hand);
    check(hand);
  }
  for (int i = 1; i <= 50; ++i) {
    hand = PinchAt(Grip(c0 + lift + carry * (i / 50.0), Rad(45) * i / 50.0));
    d.StepRight(hand);
    check(hand);
  }
  for (int i = 0; i < 10; ++i) {
    d.StepRight(hand);
    check(hand);
  }
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_RIGHT);
  const Eigen::Isometry3d end = d.scene().PartPose(0);
  const Eigen::Isometry3d expected = PalmPose(hand) * T_palm_part;
  EXPECT_LT((end.translation() - expected.translation()).norm(), 0.005);
  EXPECT_LT(Deg(AngleRad(end.rotation(), expected.rotation())), 2.0);
  // The carry really moved and turned it (so the checks above mean something).
  EXPECT_NEAR((end.translation() - c0).x(), 0.2, 0.005);
  EXPECT_NEAR(Deg(AngleRad(end.rotation(), Eigen::Matrix3d::Identity())), 45.0, 2.0);
  // And throughout the carry, not only at its end.
  EXPECT_LT(worst_m, 0.005);
  EXPECT_LT(Deg(worst_rad), 2.0);
  RecordProperty("carry_worst_error_mm", std::to_string(worst_m * 1000));
  RecordProperty("carry_worst_error_deg", std::to_string(Deg(worst_rad)));
}

// Parts at rest on the table: a cube, a second cube against its side, an
// upright cylinder. 10 s (500 ticks) with no hands: none moves 1 mm or turns
// 0.5° from where it was placed (placed exactly touching, not settled first).
TEST(SceneMotion, PartsAtRestStayWithinAMillimetreForTenSeconds) {
  auto model = ModelFromText(R"pb(
    name: "rest"
    classes { name: "cube" mesh: "box:0.02,0.02,0.02" }
    classes { name: "cylinder" mesh: "cylinder:0.015,0.03" }
    instances {
      name: "cube"
      part_class: "cube"
      initial_pose { position_m { y: 0.02 } }
    }
    instances {
      name: "beside"
      part_class: "cube"
      initial_pose { position_m { x: 0.04 y: 0.02 } }
    }
    instances {
      name: "cylinder"
      part_class: "cylinder"
      initial_pose {
        position_m { x: -0.1 y: 0.03 }
        orientation { w: 0.70710678118654752 x: -0.70710678118654752 }  # axis z up
      }
    }
  )pb");
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  std::vector<Eigen::Isometry3d> start;
  for (int p = 0; p < d.scene().part_count(); ++p) start.push_back(d.scene().PartPose(p));
  std::vector<double> worst_m(start.size()), worst_deg(start.size());
  for (int t = 0; t < 500; ++t) {
    d.StepRight(std::nullopt);
    for (size_t p = 0; p < start.size(); ++p) {
      const Eigen::Isometry3d now = d.scene().PartPose(static_cast<int>(p));
      worst_m[p] = std::max(worst_m[p], (now.translation() - start[p].translation()).norm());
      worst_deg[p] = std::max(worst_deg[p], Deg(AngleRad(now.rotation(), start[p].rotation())));
    }
  }
  for (size_t p = 0; p < start.size(); ++p) {
    SCOPED_TRACE(model->instances[p].name);
    EXPECT_LT(worst_m[p], 0.001);
    EXPECT_LT(worst_deg[p], 0.5);
    RecordProperty(model->instances[p].name + "_worst_mm", std::to_string(worst_m[p] * 1000));
    RecordProperty(model->instances[p].name + "_worst_deg", std::to_string(worst_deg[p]));
  }
}

// A 2 cm cube on the 4 cm cube: it stays on top for 10 s, within 2 mm. Its
// turn about the vertical is recorded, not bounded: sphere-on-sphere contacts
// jitter and a stacked part creeps round by several degrees in 10 s
// (docs/physics.md, "Known limits").
TEST(SceneMotion, StackedPartStaysOnTop) {
  auto model = ModelFromText(R"pb(
    name: "stack"
    classes { name: "cube" mesh: "box:0.02,0.02,0.02" }
    classes { name: "small" mesh: "box:0.01,0.01,0.01" }
    instances {
      name: "cube"
      part_class: "cube"
      initial_pose { position_m { y: 0.02 } }
    }
    instances {
      name: "small"
      part_class: "small"
      initial_pose { position_m { y: 0.05 } }
    }
  )pb");
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  const Eigen::Isometry3d start = d.scene().PartPose(1);
  double worst_m = 0, worst_deg = 0;
  for (int t = 0; t < 500; ++t) {
    d.StepRight(std::nullopt);
    const Eigen::Isometry3d now = d.scene().PartPose(1);
    worst_m = std::max(worst_m, (now.translation() - start.translation()).norm());
    worst_deg = std::max(worst_deg, Deg(AngleRad(now.rotation(), start.rotation())));
  }
  EXPECT_LT(worst_m, 0.002);
  EXPECT_GT(d.scene().PartPose(1).translation().y(), 0.049);
  RecordProperty("stacked_worst_mm", std::to_string(worst_m * 1000));
  RecordProperty("stacked_worst_deg", std::to_string(worst_deg));
}

// A grasped cube is carried sideways into a free one and on, 14 cm past
// touching: penetration is measured on the meshes (separating axes on the
// two boxes), not on the colliders. The free cube is light (45 g, shoved
// along) or heavy (20 kg on mu = 0.8, does not slide, so the held cube is
// stopped at its face while the hand goes on and lets go of it). At a
// fine-motion approach speed of 0.05-0.1 m/s neither is entered by 2 mm (the
// slow push into the heavy cube is the case the servo's speed cap is for:
// 8.7 mm without it); at a brisk 0.5 m/s contacts between sphere shells are
// found only once they overlap (5 mm of travel per 10 ms substep), so a few
// millimetres, but the held cube still does not pass through (that is 40 mm).
TEST(SceneMotion, GraspedPartPushedIntoAFreePartDoesNotPassThroughIt) {
  struct Case {
    const char* free_class;
    double speed_m_s;
    double bound_m;
  };
  for (const Case& c : {Case{"density_kg_m3: 700", 0.1, 0.002}, Case{"mass_kg: 20", 0.05, 0.002},
                        Case{"mass_kg: 20", 0.1, 0.002}, Case{"density_kg_m3: 700", 0.5, 0.01},
                        Case{"mass_kg: 20", 0.5, 0.01}}) {
    const bool heavy = c.free_class[0] == 'm';
    const std::string name =
        std::string(heavy ? "heavy" : "light") + "_at_" + std::to_string(c.speed_m_s);
    SCOPED_TRACE(name);
    auto model =
        ModelFromText(std::string(R"pb(
                        name: "push"
                        classes { name: "cube" mesh: "box:0.02,0.02,0.02" density_kg_m3: 700 }
                        classes { name: "free" mesh: "box:0.02,0.02,0.02")pb") +
                      c.free_class + R"pb(}
                                          instances { name: "held" part_class: "cube" initial_pose { position_m { x: -0.1 y: 0.02 } } }
      instances { name: "free" part_class: "free" initial_pose { position_m { y: 0.02 } } }
    )pb");
    ASSERT_TRUE(model);
    SceneDriver d(*model);
    for (int i = 0; i < 25; ++i) d.StepRight(std::nullopt);
    const Eigen::Vector3d c0 = d.scene().PartPose(0).translation();
    const Eigen::Vector3d free0 = d.scene().PartPose(1).translation();
    Grasp(d, c0);
    const Eigen::Vector3d half(0.02, 0.02, 0.02);
    double worst = 0;
    // Lift 2 mm off the table, then 20 cm along +x (the free cube's near
    // face is 6 cm away), then hold there 0.2 s.
    for (int i = 1; i <= 5; ++i) d.StepRight(PinchAt(Grip(c0 + Eigen::Vector3d(0, 0.0004 * i, 0))));
    Hand hand;
    const int ticks = static_cast<int>(0.2 / (c.speed_m_s * kTickS)) + 10;
    for (int i = 1; i <= ticks; ++i) {
      const double x = std::min(0.2, c.speed_m_s * kTickS * i);
      hand = PinchAt(Grip(c0 + Eigen::Vector3d(x, 0.002, 0)));
      d.StepRight(hand);
      ASSERT_TRUE(Finite(d.scene().PartPose(0)) && Finite(d.scene().PartPose(1)));
      worst =
          std::max(worst, BoxPenetration(d.scene().PartPose(0), half, d.scene().PartPose(1), half));
    }
    EXPECT_LT(worst, c.bound_m);
    RecordProperty("penetration_mm_" + name, std::to_string(worst * 1000));
    const double pushed = d.scene().PartPose(1).translation().x() - free0.x();
    if (!heavy) {
      EXPECT_GT(pushed, 0.05) << "the light cube is shoved along";
    } else {
      EXPECT_LT(std::abs(pushed), 0.002) << "the heavy cube stays";
      EXPECT_GT((PalmPose(hand).translation() - d.scene().PartPose(0).translation()).x(), 0.1);
    }
  }
}

// Dropped from 15 cm (1.7 m/s at impact, 17 mm per 10 ms substep): it lands
// on the table, never deeper than 2 mm into it, and comes to rest on it.
TEST(SceneMotion, DroppedPartLandsOnTheTableNotInIt) {
  auto model = ModelFromText(kCube);
  ASSERT_TRUE(model);
  SceneDriver d(*model);
  for (int i = 0; i < 25; ++i) d.StepRight(std::nullopt);
  const Eigen::Vector3d c0 = d.scene().PartPose(0).translation();
  Grasp(d, c0);
  for (int i = 1; i <= 30; ++i) d.StepRight(PinchAt(Grip(c0 + Eigen::Vector3d(0, 0.005 * i, 0))));
  ASSERT_NEAR(d.scene().PartPose(0).translation().y(), 0.17, 0.002);
  const Hand open = PinchAt(Grip(c0 + Eigen::Vector3d(0, 0.15, 0)), kOpen);
  double lowest = 1;
  for (int i = 0; i < 80; ++i) {
    d.StepRight(open);
    lowest = std::min(lowest, d.scene().PartPose(0).translation().y());
  }
  EXPECT_EQ(d.scene().Holder(0), GRASP_HOLDER_NONE);
  EXPECT_GT(lowest, 0.02 - 0.002);
  EXPECT_NEAR(d.scene().PartPose(0).translation().y(), 0.02, 0.001);
  RecordProperty("drop_deepest_mm", std::to_string((0.02 - lowest) * 1000));
}

}  // namespace
}  // namespace democap::testing
