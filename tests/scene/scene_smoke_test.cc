// The physical scene: a scripted pinch closes on the 4 cm cube, grasps it
// after exactly 5 frames, carries it and releases it after 5 more.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include "scripted_hand.h"
#include "server/scene/assembly_loader.h"
#include "server/scene/physics_scene.h"

namespace democap::scene {
namespace {

std::shared_ptr<PhysicsAssemblyModel> CubeModel() {
  democap::v1::AssemblySpec spec;
  google::protobuf::TextFormat::ParseFromString(
      R"pb(
        name: "cube"
        classes { name: "cube" mesh: "box:0.02,0.02,0.02" density_kg_m3: 700 }
        instances {
          name: "cube"
          part_class: "cube"
          initial_pose { position_m { y: 0.02 } }
        }
      )pb",
      &spec);
  auto m = BuildAssemblyModel(spec, ".", "test", std::make_shared<geometry::PointColliderCache>());
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return *m;
}

TEST(PhysicsScene, PinchGraspsOnTheFifthFrameCarriesAndReleasesOnTheFifth) {
  auto model = CubeModel();
  PhysicsScene scene(*model);
  const Eigen::Vector3d grip(0, 0.02, 0);
  const Eigen::Vector3d palm = grip + Eigen::Vector3d(0, 0.08, 0.03);
  int64_t tick = 0;
  auto step = [&](const std::optional<democap::v1::Hand>& hand) {
    democap::v1::Frame f;
    f.set_tick(tick++);
    core::TickHands hands;
    hands.right = hand;
    if (hand) *f.add_hands()->mutable_hand() = *hand;
    scene.Step(hands, &f);
    return f;
  };
  // Open hand: gap 6 cm, nothing touches.
  for (int i = 0; i < 10; ++i)
    step(testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm, grip, 0.06));
  EXPECT_EQ(scene.Holder(0), democap::v1::GRASP_HOLDER_NONE);
  // Closed on the 4 cm cube (gap 3.9 cm: 0.5 mm into each face).
  for (int i = 1; i <= 5; ++i) {
    auto f = step(testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm, grip, 0.039));
    ASSERT_EQ(f.parts_size(), 1);
    ASSERT_EQ(f.hands(0).contacts_size(), 2) << "thumb and index touch, frame " << i;
    EXPECT_EQ(f.parts(0).grasped_by() != democap::v1::GRASP_HOLDER_NONE, i == 5) << "frame " << i;
    EXPECT_EQ(f.parts(0).collider(),
              i == 5 ? democap::v1::COLLIDER_LEVEL_FAST : democap::v1::COLLIDER_LEVEL_ACCURATE);
  }
  const Eigen::Isometry3d start = scene.PartPose(0);
  // Carry 20 cm along +x and 5 cm up over 1 s.
  const Eigen::Vector3d move(0.2, 0.05, 0);
  for (int i = 1; i <= 50; ++i) {
    const Eigen::Vector3d d = move * (i / 50.0);
    step(testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm + d, grip + d, 0.039));
  }
  for (int i = 0; i < 10; ++i)
    step(testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm + move, grip + move, 0.039));
  const Eigen::Isometry3d end = scene.PartPose(0);
  EXPECT_LT((end.translation() - (start.translation() + move)).norm(), 0.005);
  EXPECT_LT(Eigen::AngleAxisd(end.rotation() * start.rotation().transpose()).angle(),
            2 * M_PI / 180);
  // Open: released on the 5th frame.
  for (int i = 1; i <= 5; ++i) {
    auto f =
        step(testing::ScriptedPinch(democap::v1::HAND_SIDE_RIGHT, palm + move, grip + move, 0.08));
    EXPECT_EQ(f.parts(0).grasped_by() == democap::v1::GRASP_HOLDER_NONE, i == 5) << "frame " << i;
  }
  // It falls back to the table.
  for (int i = 0; i < 100; ++i) step(std::nullopt);
  EXPECT_NEAR(scene.PartPose(0).translation().y(), 0.02, 0.002);
}

}  // namespace
}  // namespace democap::scene
