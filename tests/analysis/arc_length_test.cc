#include "server/analysis/arc_length.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "server/analysis/lowpass_filter.h"

namespace democap::analysis {
namespace {

TEST(ArcLength, ConsecutiveSamplesEquidistantToOnePercent) {
  // A helix traversed at a speed varying 15:1 (seeded phases) that slows
  // smoothly to a 0.4 s stop in the middle, as a hand does.
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI);
  const double p1 = phase(rng), p2 = phase(rng);
  Trajectory tr;
  double u = 0;
  for (int k = 0; k < 400; ++k) {
    TimedPose p;
    p.t_s = 0.02 * k;
    const double t = p.t_s;
    double speed =
        1.6 + 0.7 * std::sin(2 * M_PI * 0.7 * t + p1) + 0.7 * std::sin(2 * M_PI * 0.3 * t + p2);
    if (t > 2.5 && t < 4.0)
      speed *= std::pow(std::abs(t - 3.25) < 0.2 ? 0.0 : (std::abs(t - 3.25) - 0.2) / 0.55, 2);
    u += 0.004 * speed;
    p.T.translation() = Eigen::Vector3d(0.03 * std::cos(u), 0.01 * u, 0.03 * std::sin(u));
    tr.push_back(p);
  }
  auto f = LowPassTrajectory(tr, kDefaultCutoffHz);
  ASSERT_TRUE(f.ok());
  auto r = ResampleByArcLength(*f, 200);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->size(), 201u);
  const double length = CumulativeArcLength(*f).back();
  EXPECT_NEAR(r->back().s_m, length, 1e-12);
  EXPECT_LT(((*r)[0].T.translation() - (*f)[0].T.translation()).norm(), 1e-12);
  EXPECT_LT((r->back().T.translation() - f->back().T.translation()).norm(), 1e-12);
  const double step = length / 200;
  for (size_t i = 1; i < r->size(); ++i) {
    const double d = ((*r)[i].T.translation() - (*r)[i - 1].T.translation()).norm();
    EXPECT_NEAR(d, step, 0.01 * step) << i;
    EXPECT_GE((*r)[i].t_s, (*r)[i - 1].t_s);
  }
}

TEST(ArcLength, VelocityComesFromTheTiming) {
  // Straight line at 0.1 m/s: every resampled velocity is 0.1 m/s along x.
  Trajectory tr;
  for (int k = 0; k < 50; ++k) {
    TimedPose p;
    p.t_s = 0.02 * k;
    p.T.translation() = Eigen::Vector3d(0.1 * p.t_s, 0, 0);
    tr.push_back(p);
  }
  auto r = ResampleByArcLength(tr, 37);
  ASSERT_TRUE(r.ok());
  for (const auto& s : *r) {
    EXPECT_NEAR(s.velocity_m_s.x(), 0.1, 1e-9);
    EXPECT_NEAR(s.t_s, s.s_m / 0.1, 1e-9);
  }
}

TEST(ArcLength, BadInput) {
  Trajectory one(1);
  EXPECT_FALSE(ResampleByArcLength(one, 10).ok());
  Trajectory still(5);
  for (int k = 0; k < 5; ++k) still[static_cast<size_t>(k)].t_s = k;
  EXPECT_EQ(ResampleByArcLength(still, 10).status().code(), Code::kFailedPrecondition);
  still[4].T.translation().x() = 1;
  EXPECT_FALSE(ResampleByArcLength(still, 0).ok());
}

}  // namespace
}  // namespace democap::analysis
