// The planner: valid orders (precedence, joins of two sub-assemblies) for
// the catalog's assemblies, given or random; grips and screw strokes.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "clients/synthetic/planner.h"
#include "server/scene/assembly_loader.h"

namespace democap::synthetic {
namespace {

PlanModel Load(const std::string& name) {
  auto m = scene::LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/" + name,
                                     std::make_shared<geometry::PointColliderCache>());
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  auto p = FromAssemblyProto((*m)->proto);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return *p;
}

TEST(Planner, DefaultAndRandomOrdersAreValidAndComplete) {
  for (const std::string name : {"airplane", "cassette"}) {
    const PlanModel m = Load(name);
    auto def = PlanOrder(m, {});
    ASSERT_TRUE(def.ok()) << def.status().ToString();
    EXPECT_TRUE(CheckOrder(m, *def).ok()) << CheckOrder(m, *def).message();
    EXPECT_EQ(def->size(), m.mates.size()) << name;  // trees: every mate is a join
    std::set<std::vector<std::string>> seen;
    for (uint64_t seed = 1; seed <= 40; ++seed) {
      auto r = PlanOrder(m, {{}, true, seed});
      ASSERT_TRUE(r.ok());
      EXPECT_TRUE(CheckOrder(m, *r).ok()) << CheckOrder(m, *r).message();
      EXPECT_EQ(r->size(), m.mates.size());
      seen.insert(*r);
    }
    EXPECT_GT(seen.size(), 3u) << name;  // random means more than one order
    EXPECT_EQ(*PlanOrder(m, {{}, true, 7}), *PlanOrder(m, {{}, true, 7}));  // seeded
  }
}

TEST(Planner, AirplaneOrdersRespectPrecedenceAndJoins) {
  const PlanModel m = Load("airplane");
  EXPECT_TRUE(CheckOrder(m, {"bu_bl", "wt_bu", "c_wt", "bolt"}).ok());
  EXPECT_TRUE(CheckOrder(m, {"c_wt", "wt_bu", "bu_bl", "bolt"}).ok());
  const auto before = CheckOrder(m, {"bolt", "bu_bl"});
  EXPECT_FALSE(before.ok());
  EXPECT_NE(before.message().find("after mate 'bu_bl'"), std::string::npos) << before.message();
  EXPECT_FALSE(CheckOrder(m, {"bu_bl", "bu_bl"}).ok());
  EXPECT_FALSE(CheckOrder(m, {"nope"}).ok());
  auto given = PlanOrder(m, {{"wt_bu", "bu_bl"}, false, 0});
  ASSERT_TRUE(given.ok());
  EXPECT_EQ(*given, (std::vector<std::string>{"wt_bu", "bu_bl"}));
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    const auto r = *PlanOrder(m, {{}, true, seed});
    const auto bolt = std::find(r.begin(), r.end(), "bolt"),
               bu = std::find(r.begin(), r.end(), "bu_bl");
    EXPECT_LT(bu - r.begin(), bolt - r.begin());
  }
}

// The kit's parts all turn by at most 90° to their mates (the bolt lies on
// its side: 84°), so none needs a regrasp; the same bolt standing on its
// head would.
TEST(Planner, OnlyAnUpsideDownPartNeedsARegrasp) {
  const PlanModel m = Load("airplane");
  for (const auto& mate : m.mates) {
    Eigen::Isometry3d goal = m.Part(mate.part_a)->T_world_initial * mate.T_a_b;
    EXPECT_FALSE(NeedsRegrasp(m.Part(mate.part_b)->T_world_initial, goal)) << mate.name;
  }
  Eigen::Isometry3d on_its_head = Eigen::Isometry3d::Identity();
  on_its_head.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  EXPECT_TRUE(NeedsRegrasp(on_its_head, Eigen::Isometry3d::Identity()));
}

// The bolt lying on its side is pinched by its head across its axis, and
// horizontally; the screwdriver by the end of its handle, across it.
TEST(Planner, LyingBoltByItsHeadAndScrewdriverByItsHandle) {
  const PlanModel m = Load("airplane");
  const auto& bolt = *m.Part("bolt");
  const Grip g = PlanGrip(bolt, bolt.T_world_initial, true);
  const Eigen::Isometry3d grip = bolt.T_world_initial * g.T_part_grip;
  const Eigen::Vector3d pinch = grip.rotation().col(0);  // the grip frame's x: the pinch axis
  EXPECT_NEAR(pinch.y(), 0, 1e-9) << "horizontal";
  EXPECT_NEAR(pinch.dot(bolt.T_world_initial.rotation().col(1)), 0, 1e-6) << "across the axis";
  EXPECT_NEAR(g.T_part_grip.translation().y(), bolt.hi_m.y() - 0.002, 1e-9) << "at the head";
  EXPECT_NEAR(g.opening_m, 0.007, 3e-4) << "head 8 mm across (a 16-gon)";
  const auto& sd = *m.Part("screwdriver");
  const Grip t = PlanGrip(sd, sd.T_world_initial, false);
  EXPECT_NEAR(t.T_part_grip.translation().y(), sd.hi_m.y() - 0.015, 1e-9);
  const Eigen::Vector3d tpinch = (sd.T_world_initial * t.T_part_grip).rotation().col(0);
  EXPECT_NEAR(tpinch.dot(sd.T_world_initial.rotation().col(1)), 0, 1e-6) << "across the handle";
}

TEST(Planner, GripPinchesAcrossTheNarrowSideLowOnThePart) {
  const PlanModel m = Load("airplane");
  const auto& wing = *m.Part("wing_top");  // 160 span × 44 chord × 6, span along world x
  const Grip g = PlanGrip(wing, wing.T_world_initial, false);
  EXPECT_NEAR(g.opening_m, 0.043, 1e-3);
  const Eigen::Isometry3d T = wing.T_world_initial * g.T_part_grip;
  EXPECT_NEAR(T.translation().y(), wing.T_world_initial.translation().y(),
              1e-6);  // thinner than 8 mm: its middle
  // Upright hand (grip y up), pinch axis (grip x) across the chord: world z.
  EXPECT_GT(T.rotation().col(1).y(), 1 - 1e-9);
  EXPECT_GT(std::abs(T.rotation().col(0).z()), 1 - 1e-9);
  // Fingers (grip -z) point away from the operator.
  EXPECT_LE((T.rotation() * Eigen::Vector3d(0, 0, -1)).z(), 1e-9);
}

TEST(Planner, PickWaitsForTheGraspAndScrewStrokesTurnTheThreadIn) {
  Eigen::Isometry3d now = Eigen::Isometry3d::Identity(), grip = Eigen::Isometry3d::Identity();
  now.translation() = Eigen::Vector3d(0.1, 0.15, 0.1);
  grip.translation() = Eigen::Vector3d(0, 0.01, 0);
  const auto pick = PlanPick(now, grip, 0.02);
  ASSERT_EQ(pick.size(), 4u);
  EXPECT_EQ(pick[2].wait, Wait::kGrasp);
  EXPECT_GT(pick[3].T_world_grip.translation().y(),
            grip.translation().y() + 0.05);         // lift after the grasp
  EXPECT_GT(pick[1].opening_m, pick[2].opening_m);  // open before closing

  const double pitch = 0.0007, tl = 0.008;
  const auto strokes = PlanScrew(grip, Eigen::Vector3d::UnitY(), pitch, tl, 0.008);
  double turned = 0;
  Eigen::Isometry3d prev = grip;
  double prev_open = 0.008;
  for (const auto& w : strokes) {
    const double angle =
        Eigen::AngleAxisd(prev.rotation().transpose() * w.T_world_grip.rotation()).angle();
    const bool closed = w.opening_m <= 0.008 + 1e-12 && prev_open <= 0.008 + 1e-12;
    if (w.phase == Phase::kTurn) {
      EXPECT_TRUE(closed);
      turned += angle;
    }
    if (w.phase == Phase::kTurnBack && &w != &strokes.front()) {
      EXPECT_GT(w.opening_m, 0.008);  // open going back
    }
    EXPECT_LE(angle, 60 * M_PI / 180 + 1e-9);
    prev = w.T_world_grip;
    prev_open = w.opening_m;
  }
  EXPECT_NEAR(turned, 2 * M_PI * tl / pitch, 1e-6);
  EXPECT_EQ(strokes.back().wait, Wait::kScrewDone);
  EXPECT_NEAR(grip.translation().y() - strokes.back().T_world_grip.translation().y(), tl, 1e-9);
}

}  // namespace
}  // namespace democap::synthetic
