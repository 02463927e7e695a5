#include "server/analysis/segmentation.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace democap::analysis {
namespace {

// Piecewise-linear palm path through (time, position) knots, 50 Hz, with seeded noise.
Trajectory Path(const std::vector<std::pair<double, Eigen::Vector3d>>& knots, std::mt19937* rng) {
  std::normal_distribution<double> noise(0, 2e-4);
  Trajectory tr;
  for (int k = 0;; ++k) {
    const double t = 0.02 * k;
    if (t > knots.back().first + 1e-9) break;
    size_t j = 0;
    while (j + 2 < knots.size() && knots[j + 1].first < t) ++j;
    const double u =
        std::clamp((t - knots[j].first) / (knots[j + 1].first - knots[j].first), 0.0, 1.0);
    TimedPose p;
    p.t_s = t;
    p.T.translation() = (1 - u) * knots[j].second + u * knots[j + 1].second +
                        Eigen::Vector3d(noise(*rng), noise(*rng), noise(*rng));
    tr.push_back(p);
  }
  return tr;
}

TEST(Segmentation, FindsApproachPauseCarryAndInsertion) {
  std::mt19937 rng(5);
  const Eigen::Vector3d start(0.1, 0.55, 0), grasp(0.1, 0.05, 0), lift(0.1, 0.15, 0);
  const Eigen::Vector3d above_mate(-0.2, 0.15, 0.1), mate(-0.2, 0.05, 0.1), away(-0.2, 0.3, 0.1);
  // Gross approach 0-2 s ending 3 cm short, then the 3 cm fine approach 2-3 s,
  // pause 3-4 s (grasp at 3.5 s), lift 10 cm 4-5 s, carry 5-7 s, insertion
  // down 10 cm 7-9 s (assembled 9 s), hold to 9.5 s (release), leave 9.5-10.5 s.
  const Eigen::Vector3d near_grasp = grasp + Eigen::Vector3d(0, 0.03, 0);
  const Trajectory g = Path({{0, start},
                             {2, near_grasp},
                             {3, grasp},
                             {4, grasp},
                             {5, lift},
                             {7, above_mate},
                             {9, mate},
                             {9.5, mate},
                             {10.5, away}},
                            &rng);
  SegmentationInput in;
  in.gripper = g;
  in.gripper_in_mate = g;  // mating part at the world origin, identity
  in.grasp_t_s = 3.5;
  in.assembled_t_s = 9.0;
  in.release_t_s = 9.5;
  auto r = SegmentOperation(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 6u);

  // Expected boundaries from the 5 cm rule on the knots above.
  const double approach_a = 2.0 - 0.02 / ((start - near_grasp).norm() / 2.0);  // 5 cm from grasp
  const double depart_a = 4.0 + 0.5;  // 5 cm up of a 10 cm lift
  const double approach_b = 8.0;      // 5 cm above of 10 cm down
  const double depart_b = 9.5 + 0.2;  // 5 cm of 25 cm
  const double want[7] = {0, approach_a, 3.5, depart_a, approach_b, 9.5, depart_b};
  const Step steps[6] = {Step::kApproachA,    Step::kGraspA,   Step::kDepartA,
                         Step::kApproachAToB, Step::kAssemble, Step::kDepartAssembly};
  for (size_t k = 0; k < 6; ++k) {
    const Segment& s = (*r)[k];
    EXPECT_EQ(s.step, steps[k]);
    EXPECT_NEAR(s.begin_t_s, want[k], 0.041) << StepName(s.step);
    EXPECT_NEAR(s.end_t_s, want[k + 1], 0.041) << StepName(s.step);
    if (k > 0) {
      EXPECT_EQ(s.begin, (*r)[k - 1].end);
    }
  }
  EXPECT_FALSE(IsFine(Step::kApproachA));
  EXPECT_TRUE(IsFine(Step::kGraspA));
  EXPECT_TRUE(IsFine(Step::kDepartA));
  EXPECT_FALSE(IsFine(Step::kApproachAToB));
  EXPECT_TRUE(IsFine(Step::kAssemble));
  EXPECT_TRUE(IsFine(Step::kDepartAssembly));
}

TEST(Segmentation, MateNextToGraspHasNoCarry) {
  std::mt19937 rng(9);
  const Trajectory g =
      Path({{0, {0.3, 0, 0}}, {1, {0, 0, 0}}, {2, {0.02, 0, 0}}, {3, {0.3, 0, 0}}}, &rng);
  SegmentationInput in{g, g, 1.0, 2.0, 2.0};
  auto r = SegmentOperation(in);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ((*r)[3].begin, (*r)[3].end);  // approach A to B is empty
}

TEST(Segmentation, BadInput) {
  Trajectory g(10);
  for (size_t k = 0; k < g.size(); ++k) g[k].t_s = 0.02 * static_cast<double>(k);
  EXPECT_FALSE(SegmentOperation({g, Trajectory(3), 0.02, 0.04, 0.06}).ok());
  EXPECT_FALSE(SegmentOperation({g, g, 0.1, 0.04, 0.06}).ok());
  EXPECT_FALSE(SegmentOperation({g, g, 0.02, 0.04, 1.0}).ok());
  EXPECT_TRUE(SegmentOperation({g, g, 0.02, 0.04, 0.06}).ok());
}

}  // namespace
}  // namespace democap::analysis
