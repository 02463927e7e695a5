// SceneState is the scene's one comparable value (scene_state.h): copied
// mid-capture into two scenes, the same inputs give equal states, hashes and
// frames; every frame carries its state's hash; one grasp hysteresis counter
// changed changes the hash.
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

// One tick of `scene` with the right hand only, as SceneDriver does.
democap::v1::Frame StepRight(PhysicsScene& scene, int64_t tick,
                             const std::optional<democap::v1::Hand>& right) {
  democap::v1::Frame f;
  f.set_tick(tick);
  f.set_time_us(tick * 20'000);
  core::TickHands hands;
  hands.right = right;
  if (right) *f.add_hands()->mutable_hand() = *right;
  scene.Step(hands, &f);
  return f;
}

int GraspedBodies(const SceneState& s) {
  int n = 0;
  for (const BodyState& b : s.bodies) n += b.alive() && b.grasped();
  return n;
}

TEST(SceneState, CopiedMidCaptureTwoScenesStepToEqualStatesAndHashes) {
  auto model = Airplane();
  ASSERT_TRUE(model);
  const auto script = testing::ScriptAssembly(*model, {"bu_bl", "wt_bu", "c_wt", "bolt"});
  PhysicsScene original(*model);
  // Copy while a part is held, after the first mate is made.
  size_t tick = 0;
  int assembled = 0;
  for (; tick < script.size(); ++tick) {
    const auto f = StepRight(original, tick, script[tick]);
    EXPECT_EQ(f.state_hash(), original.state().Hash()) << "tick " << tick;
    assembled += testing::EventsOf(f, democap::v1::EVENT_KIND_ASSEMBLED).size();
    if (assembled >= 1 && GraspedBodies(original.state()) > 0) break;
  }
  ASSERT_LT(tick, script.size()) << "the script never holds a part after its first mate";
  ++tick;
  const SceneState copy = original.state();
  EXPECT_EQ(copy, original.state());
  EXPECT_EQ(copy.Hash(), original.state().Hash());

  PhysicsScene a(*model, copy), b(*model, copy);
  EXPECT_EQ(a.state(), b.state());
  int assembled_after = 0;
  for (size_t t = tick; t < script.size() + 50; ++t) {
    const auto hand = t < script.size() ? std::optional(script[t]) : std::nullopt;
    const auto fa = StepRight(a, t, hand);
    const auto fb = StepRight(b, t, hand);
    ASSERT_EQ(a.state(), b.state()) << "tick " << t;
    ASSERT_EQ(a.state().Hash(), b.state().Hash()) << "tick " << t;
    ASSERT_EQ(fa.state_hash(), a.state().Hash()) << "tick " << t;
    ASSERT_EQ(fa.SerializeAsString(), fb.SerializeAsString()) << "tick " << t;
    assembled_after += testing::EventsOf(fa, democap::v1::EVENT_KIND_ASSEMBLED).size();
  }
  // The copies finish the airplane: the remaining three mates.
  EXPECT_EQ(assembled_after, 3);
}

TEST(SceneState, OneGraspHysteresisCounterChangesTheHash) {
  auto model = Airplane();
  ASSERT_TRUE(model);
  PhysicsScene scene(*model);
  for (int t = 0; t < 5; ++t) StepRight(scene, t, std::nullopt);
  SceneState changed = scene.state();
  ASSERT_EQ(changed, scene.state());
  BodyState* body = nullptr;
  for (BodyState& b : changed.bodies)
    if (b.alive()) body = body ? body : &b;
  ASSERT_NE(body, nullptr);
  ASSERT_EQ(body->grasp[1].run(), 0);
  EXPECT_FALSE(body->grasp[1].Update(true));  // one frame of a grasp: counted, not yet grasped
  EXPECT_EQ(body->grasp[1].run(), 1);
  EXPECT_FALSE(changed == scene.state());
  EXPECT_NE(changed.Hash(), scene.state().Hash());
}

}  // namespace
}  // namespace democap::scene
