// The grasp heuristic and the 5-frame hysteresis on their own (capture
// framework §II-E; DESIGN "Grasp"): contacts written by hand, no physics.
#include "server/scene/grasp_classifier.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace democap::scene {
namespace {

constexpr int kThumb = 0, kIndex = 1, kMiddle = 2, kPinky = 4, kPalm = 5;

// Normals point from the part towards the finger.
HandPartContacts With(std::vector<std::pair<int, Eigen::Vector3d>> touches) {
  HandPartContacts c;
  for (const auto& [finger, normal] : touches) {
    c.touching[finger] = true;
    c.normal[finger] += normal;
  }
  return c;
}

const Eigen::Vector3d kLeft(-1, 0, 0), kRight(1, 0, 0), kUp(0, 1, 0);

TEST(ComputedAsGrasping, ThumbAndIndexOnOpposingFacesGrasp) {
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, kLeft}, {kIndex, kRight}})));
}

TEST(ComputedAsGrasping, ThumbAndAnyOtherOpposingFingerGrasp) {
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, kLeft}, {kMiddle, kRight}})));
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, kLeft}, {kPinky, kRight}})));
}

TEST(ComputedAsGrasping, OneDigitAloneIsNoGrasp) {
  EXPECT_FALSE(ComputedAsGrasping(With({{kIndex, kRight}})));
  EXPECT_FALSE(ComputedAsGrasping(With({{kThumb, kLeft}})));
  EXPECT_FALSE(ComputedAsGrasping(With({{kPalm, kUp}})));
  EXPECT_FALSE(ComputedAsGrasping(HandPartContacts{}));
}

TEST(ComputedAsGrasping, FingersWithoutThumbOrPalmAreNoGrasp) {
  // Index and middle on opposite faces, say around a thin edge: no anchor.
  EXPECT_FALSE(ComputedAsGrasping(With({{kIndex, kLeft}, {kMiddle, kRight}})));
}

TEST(ComputedAsGrasping, PalmRestingOnTopWithAFingerOnTheSameSideIsNoGrasp) {
  EXPECT_FALSE(ComputedAsGrasping(With({{kPalm, kUp}, {kIndex, kUp}})));
  EXPECT_FALSE(
      ComputedAsGrasping(With({{kPalm, kUp}, {kIndex, kUp}, {kMiddle, kUp}, {kPinky, kUp}})));
}

TEST(ComputedAsGrasping, ThumbAndFingerOnTheSameFaceAreNoGrasp) {
  EXPECT_FALSE(ComputedAsGrasping(With({{kThumb, kRight}, {kIndex, kRight}})));
}

TEST(ComputedAsGrasping, PalmAndOpposingFingerGrasp) {
  EXPECT_TRUE(ComputedAsGrasping(With({{kPalm, kLeft}, {kMiddle, kRight}})));
  // Palm under the part, finger on top.
  EXPECT_TRUE(ComputedAsGrasping(With({{kPalm, -kUp}, {kIndex, kUp}})));
}

TEST(ComputedAsGrasping, OpposingMeansMoreThanNinetyDegreesApart) {
  auto at = [](double deg) {
    return Eigen::Vector3d(std::cos(deg * M_PI / 180), std::sin(deg * M_PI / 180), 0);
  };
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, at(0)}, {kIndex, at(91)}})));
  EXPECT_FALSE(ComputedAsGrasping(With({{kThumb, at(0)}, {kIndex, at(89)}})));
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, at(0)}, {kIndex, at(180)}})));
}

TEST(ComputedAsGrasping, UsesTheSummedNormalsOfThumbPalmAndFingers) {
  // Thumb on the left face, palm on top: anchor (-1, 1). A finger on the
  // right face opposes it (dot -1); a finger on top does not (dot +1).
  EXPECT_TRUE(ComputedAsGrasping(With({{kThumb, kLeft}, {kPalm, kUp}, {kIndex, kRight}})));
  EXPECT_FALSE(ComputedAsGrasping(With({{kThumb, kLeft}, {kPalm, kUp}, {kIndex, kUp}})));
  // Several contact points of one segment add up (the sums are not unit):
  // thumb mostly on top (-1, 3), index over the right edge (1, 1): 63° apart.
  HandPartContacts c = With({{kThumb, kLeft}, {kIndex, kRight}});
  ASSERT_TRUE(ComputedAsGrasping(c));
  c.normal[kThumb] += 3 * kUp;
  c.normal[kIndex] += kUp;
  EXPECT_FALSE(ComputedAsGrasping(c));
}

TEST(GraspHysteresis, GraspsOnTheFifthConsecutiveFrameNotTheFourth) {
  GraspHysteresis h;
  for (int i = 1; i <= 4; ++i) {
    EXPECT_FALSE(h.Update(true)) << "frame " << i;
    EXPECT_FALSE(h.grasped()) << "frame " << i;
  }
  EXPECT_TRUE(h.Update(true));
  EXPECT_TRUE(h.grasped());
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(h.Update(true)) << "no change while it holds";
  EXPECT_TRUE(h.grasped());
}

TEST(GraspHysteresis, ReleasesOnTheFifthConsecutiveFrame) {
  GraspHysteresis h;
  for (int i = 0; i < 5; ++i) h.Update(true);
  ASSERT_TRUE(h.grasped());
  for (int i = 1; i <= 4; ++i) {
    EXPECT_FALSE(h.Update(false)) << "frame " << i;
    EXPECT_TRUE(h.grasped()) << "frame " << i;
  }
  EXPECT_TRUE(h.Update(false));
  EXPECT_FALSE(h.grasped());
}

TEST(GraspHysteresis, FlickerFourOnOneOffNeverGrasps) {
  GraspHysteresis h;
  for (int round = 0; round < 5; ++round) {
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(h.Update(true));
    EXPECT_FALSE(h.Update(false));
    EXPECT_FALSE(h.grasped()) << "round " << round;
  }
}

TEST(GraspHysteresis, FlickerFourOffOneOnNeverReleases) {
  GraspHysteresis h;
  for (int i = 0; i < 5; ++i) h.Update(true);
  for (int round = 0; round < 5; ++round) {
    for (int i = 0; i < 4; ++i) EXPECT_FALSE(h.Update(false));
    EXPECT_FALSE(h.Update(true));
    EXPECT_TRUE(h.grasped()) << "round " << round;
  }
}

}  // namespace
}  // namespace democap::scene
