#include "server/geometry/sample_elimination_internal.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace democap::geometry::internal {
namespace {

std::vector<Eigen::Vector3d> RandomSquare(int n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3d> p;
  for (int i = 0; i < n; ++i) {
    const double x = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    const double y = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    p.emplace_back(x, y, 0.0);
  }
  return p;
}

// The algorithm as the paper states it, without grid or heap: recompute
// every weight, remove the heaviest (ties: larger index), repeat.
// *closest_call is the smallest relative gap seen between the heaviest and
// the runner-up, i.e. how near the run came to a tie.
std::vector<int> NaiveElimination(const std::vector<Eigen::Vector3d>& p, int target, double area,
                                  double* closest_call) {
  const int m = static_cast<int>(p.size());
  const double d_max = 2.0 * std::sqrt(area / (2.0 * std::sqrt(3.0) * target));
  const double d_min = d_max * 0.65 * (1.0 - std::pow(static_cast<double>(target) / m, 1.5));
  std::vector<bool> alive(m, true);
  *closest_call = 1.0;
  for (int remaining = m; remaining > target; --remaining) {
    int worst = -1;
    double worst_weight = -1.0;
    double runner_up = -1.0;
    for (int i = 0; i < m; ++i) {
      if (!alive[i]) continue;
      double w = 0.0;
      for (int j = 0; j < m; ++j) {
        if (j == i || !alive[j]) continue;
        const double d = (p[i] - p[j]).norm();
        if (d < d_max) w += std::pow(1.0 - std::max(d, d_min) / d_max, 8.0);
      }
      if (w >= worst_weight) {  // >=: the larger index wins a tie
        runner_up = worst_weight;
        worst_weight = w;
        worst = i;
      } else {
        runner_up = std::max(runner_up, w);
      }
    }
    *closest_call = std::min(*closest_call, (worst_weight - runner_up) / worst_weight);
    alive[worst] = false;
  }
  std::vector<int> kept;
  for (int i = 0; i < m; ++i) {
    if (alive[i]) kept.push_back(i);
  }
  return kept;
}

TEST(SampleElimination, MatchesTheNaiveAlgorithm) {
  // Weights are summed in another order here, so a near-tie (relative gap
  // of rounding size) may legitimately split (seeds 3 and 6 have one). These
  // seeds have none, which the test checks, and any heap or grid bug (a missed
  // neighbour, a stale heap position) shows up as a different set.
  for (uint64_t seed : {1u, 2u, 4u, 5u}) {
    SCOPED_TRACE(seed);
    const auto points = RandomSquare(400, seed);
    double closest_call = 0.0;
    const std::vector<int> naive = NaiveElimination(points, 80, 1.0, &closest_call);
    ASSERT_GT(closest_call, 1e-10);
    EXPECT_EQ(EliminateSamples(points, 80, 1.0), naive);
  }
}

TEST(SampleElimination, GivesAPoissonDiskSetOfExactlyTheTargetSize) {
  const int target = 1000;
  const auto points = RandomSquare(5 * target, 7);
  const std::vector<int> kept = EliminateSamples(points, target, 1.0);
  ASSERT_EQ(static_cast<int>(kept.size()), target);
  EXPECT_TRUE(std::is_sorted(kept.begin(), kept.end()));
  std::vector<Eigen::Vector3d> chosen;
  for (int i : kept) chosen.push_back(points[i]);
  const double r_max = MaxPoissonDiskRadius(1.0, target);
  const double closest = MinPairDistance(chosen, 2.0 * r_max);
  // Relative radius ρ = closest / (2 r_max). Uniform random points would give
  // ρ ≈ 0.02 here; Yuksel reports about 0.7–0.8 for this method.
  EXPECT_GT(closest / (2.0 * r_max), 0.6) << "closest pair " << closest << ", r_max " << r_max;
  // Without tiling the boundary keeps slightly more samples; the middle is
  // still covered: no empty disc of radius 2 r_max around a grid of probes.
  for (double x = 0.1; x < 0.9; x += 0.01) {
    for (double y = 0.1; y < 0.9; y += 0.01) {
      double nearest = 1.0;
      for (const auto& p : chosen)
        nearest = std::min(nearest, (p - Eigen::Vector3d(x, y, 0)).norm());
      ASSERT_LT(nearest, 2.0 * r_max) << x << ", " << y;
    }
  }
}

TEST(PointGrid, FindsEveryPointWithinOneCell) {
  const auto points = RandomSquare(2000, 11);
  const double cell = 0.03;
  const PointGrid grid(points, cell);
  for (int i = 0; i < 2000; i += 37) {
    std::vector<int> found;
    grid.ForEachNear(i, [&](int j, const Eigen::Vector3d& pj) {
      EXPECT_EQ(pj, points[j]);
      if ((points[j] - points[i]).norm() <= cell) found.push_back(j);
    });
    std::sort(found.begin(), found.end());
    std::vector<int> expected;
    for (int j = 0; j < 2000; ++j) {
      if ((points[j] - points[i]).norm() <= cell) expected.push_back(j);
    }
    EXPECT_EQ(found, expected);
  }
}

}  // namespace
}  // namespace democap::geometry::internal
