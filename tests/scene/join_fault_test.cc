// A step of a tick never half-applies: when the order state refuses a join
// after the mate's conditions hold (forced through PhysicsOptions::join_fault),
// B is not snapped, the bodies stay apart, no mate is made, and an ERROR
// event names the cause.
#include <gtest/gtest.h>

#include "airplane_script.h"
#include "scene_harness.h"

namespace democap::scene {
namespace {

TEST(JoinFault, RefusedJoinLeavesThePartWhereItWasAndRecordsAnError) {
  auto model = LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/airplane",
                                  testing::SharedColliderCache());
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const MateModel* mate = nullptr;
  for (const auto& m : (*model)->mates)
    if (m.spec.name() == "bu_bl") mate = &m;
  ASSERT_NE(mate, nullptr);
  PhysicsOptions options;
  options.join_fault = [](const std::string& name) {
    return name == "bu_bl" ? Internal("injected: order state refuses bu_bl") : Status::Ok();
  };
  testing::SceneDriver d(**model, options);
  const auto script = testing::ScriptAssembly(**model, {"bu_bl"});
  int errors = 0;
  for (const auto& hand : script) {
    const auto f = d.StepRight(hand);
    EXPECT_TRUE(testing::EventsOf(f, democap::v1::EVENT_KIND_ASSEMBLED).empty());
    for (const auto& e : testing::EventsOf(f, democap::v1::EVENT_KIND_ERROR)) {
      ++errors;
      EXPECT_EQ(e.mate(), "bu_bl");
      EXPECT_NE(e.detail().find("injected: order state refuses bu_bl"), std::string::npos)
          << e.detail();
      // Not snapped: B is still away from its mated pose relative to A.
      const PhysicsScene& s = d.scene();
      const Eigen::Isometry3d mated = s.PartPose(mate->part_a) * mate->T_a_b;
      EXPECT_GT((s.PartPose(mate->part_b).translation() - mated.translation()).norm(), 1e-4);
      EXPECT_NE(s.BodyOf(mate->part_a), s.BodyOf(mate->part_b));
    }
  }
  EXPECT_GE(errors, 1);
  EXPECT_TRUE(d.scene().order()->mates_done().empty());
  EXPECT_NE(d.scene().BodyOf(mate->part_a), d.scene().BodyOf(mate->part_b));
}

}  // namespace
}  // namespace democap::scene
