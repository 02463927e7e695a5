// The catalog's airplane assembled by a scripted hand in a valid order,
// directly on the physical scene: the body, wing and cockpit mates, then the
// bolt (picked up lying by its head, turned upright, inserted and turned home
// by the hand, 10° a tick) ASSEMBLED in order, nothing refused, nothing below
// the table; the same script twice gives identical frames. (The ratchet
// screwdriver is tested in assembly_scene_test and, through the server, by
// the synthetic demonstrator's tests.)
#include <gtest/gtest.h>

#include "airplane_script.h"
#include "scene_harness.h"

namespace democap::scene {
namespace {

std::shared_ptr<PhysicsAssemblyModel> Airplane() {
  auto m = LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/airplane",
                              testing::SharedColliderCache());
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return m.ok() ? *m : nullptr;
}

std::vector<democap::v1::Frame> RunScript(const PhysicsAssemblyModel& model,
                                          const std::vector<democap::v1::Hand>& script) {
  testing::SceneDriver d(model);
  std::vector<democap::v1::Frame> frames;
  for (const auto& h : script) frames.push_back(d.StepRight(h));
  for (int i = 0; i < 50; ++i) frames.push_back(d.StepRight(std::nullopt));
  return frames;
}

TEST(AirplaneScene, ScriptedHandAssemblesTheWholeAirplaneBoltIncluded) {
  auto model = Airplane();
  ASSERT_TRUE(model);
  const auto script = testing::ScriptAssembly(*model, {"bu_bl", "wt_bu", "c_wt", "bolt"});
  auto frames = RunScript(*model, script);
  std::vector<std::string> assembled;
  for (const auto& f : frames) {
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
      EXPECT_NE(e.kind(), democap::v1::EVENT_KIND_REFUSED) << e.detail();
    }
    for (const auto& p : f.parts()) {
      EXPECT_GT(p.pose().position_m().y(), -0.001)
          << p.instance() << " below the table at tick " << f.tick();
      EXPECT_LT(std::abs(p.pose().position_m().x()) + std::abs(p.pose().position_m().z()), 1.0);
    }
  }
  EXPECT_EQ(assembled, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
  // Body, wing and cockpit are one body at the end.
  const auto& last = frames.back();
  for (const auto& p : last.parts()) {
    if (p.instance() != "screwdriver") {
      EXPECT_EQ(p.body(), last.parts(0).body()) << p.instance();
    }
  }
  // Deterministic: the same script again gives the same frames, byte for byte.
  auto again = RunScript(*model, script);
  ASSERT_EQ(again.size(), frames.size());
  for (size_t i = 0; i < frames.size(); ++i)
    ASSERT_EQ(again[i].SerializeAsString(), frames[i].SerializeAsString()) << "tick " << i;
}

}  // namespace
}  // namespace democap::scene
