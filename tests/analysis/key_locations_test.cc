#include "server/analysis/key_locations.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "server/analysis/lowpass_filter.h"

namespace democap::analysis {
namespace {

// Polyline through `corners` sampled every `step_m`, at 50 Hz.
Trajectory Polyline(const std::vector<Eigen::Vector3d>& corners, double step_m) {
  Trajectory tr;
  double t = 0;
  for (size_t c = 0; c + 1 < corners.size(); ++c) {
    const Eigen::Vector3d d = corners[c + 1] - corners[c];
    const int n = static_cast<int>(std::ceil(d.norm() / step_m));
    for (int k = (c == 0 ? 0 : 1); k <= n; ++k) {
      TimedPose p;
      p.t_s = t;
      t += 0.02;
      p.T.translation() = corners[c] + d * (static_cast<double>(k) / n);
      tr.push_back(p);
    }
  }
  return tr;
}

std::vector<KeyLocation> Keys(const Trajectory& tr) {
  auto r = ResampleByArcLength(tr, 1000);
  EXPECT_TRUE(r.ok());
  auto k = ExtractKeyLocations(*r);
  EXPECT_TRUE(k.ok()) << k.status().ToString();
  return *k;
}

double Gap(const std::vector<KeyLocation>& k, size_t i) {
  return (k[i].T.translation() - k[i - 1].T.translation()).norm();
}

TEST(KeyLocations, StraightFourCentimetresGivesKeysFourMillimetresApart) {
  // §5.1: a 4 cm strategy, straight: keys ~4 mm apart. Seeded 0.02 mm noise.
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 2e-5);
  Trajectory tr = Polyline({{0, 0, 0}, {0, -0.04, 0}}, 0.0004);
  for (size_t k = 1; k + 1 < tr.size(); ++k)
    tr[k].T.translation() += Eigen::Vector3d(noise(rng), 0, noise(rng));
  auto f = LowPassTrajectory(tr, kDefaultCutoffHz);
  ASSERT_TRUE(f.ok());
  const auto keys = Keys(*f);
  ASSERT_EQ(keys.size(), 11u);  // 0, 4, ..., 40 mm
  EXPECT_DOUBLE_EQ(keys.front().s_fraction, 0.0);
  EXPECT_DOUBLE_EQ(keys.back().s_fraction, 1.0);
  for (size_t i = 1; i < keys.size(); ++i) {
    EXPECT_NEAR(Gap(keys, i), 0.004, 0.0004) << i;
    EXPECT_GE(Gap(keys, i), 0.0004) << i;
  }
}

TEST(KeyLocations, SharpBendGetsTheDensestKeys) {
  // 4 cm straight, a right-angle bend, 4 cm straight: 8 cm in all.
  const Eigen::Vector3d bend(0, -0.04, 0);
  const auto keys = Keys(Polyline({{0, 0, 0}, bend, {0, -0.04, 0.04}}, 0.0004));
  ASSERT_GE(keys.size(), 3u);
  double min_gap = 1, max_gap = 0;
  for (size_t i = 1; i < keys.size(); ++i) {
    const double g = keys[i].s_fraction - keys[i - 1].s_fraction;
    EXPECT_GE(g, 0.01 - 1e-9) << i;
    EXPECT_GE(Gap(keys, i), 0.0008 * 0.99) << i;  // 1 % of 8 cm, as chord
    max_gap = std::max(max_gap, g);
    min_gap = std::min(min_gap, g);
    const Eigen::Vector3d mid = 0.5 * (keys[i].T.translation() + keys[i - 1].T.translation());
    const double from_bend = (mid - bend).norm();
    // Dense within the curvature window (Δmax/2 = 4 mm) plus the look-ahead.
    if (g < 0.02 && i + 1 < keys.size()) {
      EXPECT_LT(from_bend, 0.01) << "dense gap " << g << " at " << mid.transpose();
    }
    if (from_bend > 0.015 && i + 1 < keys.size()) {
      EXPECT_GT(g, 0.05) << "sparse part at " << mid.transpose();
    }
  }
  EXPECT_NEAR(min_gap, 0.01, 0.002);
  EXPECT_NEAR(max_gap, 0.10, 0.011);
  // The gap that spans the bend is among the densest.
  for (size_t i = 1; i < keys.size(); ++i) {
    if (keys[i - 1].T.translation().z() < 1e-9 && keys[i].T.translation().z() > 1e-9) {
      EXPECT_LT(keys[i].s_fraction - keys[i - 1].s_fraction, 0.015);
    }
  }
}

TEST(KeyLocations, KeysCarryVelocityAndPose) {
  Trajectory tr = Polyline({{0, 0, 0}, {0.05, 0, 0}}, 0.002);  // 0.1 m/s
  for (auto& p : tr)
    p.T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto keys = Keys(tr);
  for (const auto& k : keys) {
    EXPECT_NEAR(k.velocity_m_s.x(), 0.1, 1e-9);
    EXPECT_TRUE(k.T.rotation().isApprox(tr[0].T.rotation(), 1e-12));
    EXPECT_NEAR(k.T.translation().x(), 0.05 * k.s_fraction, 1e-9);
  }
}

TEST(KeyLocations, BadSettings) {
  auto r = ResampleByArcLength(Polyline({{0, 0, 0}, {0.05, 0, 0}}, 0.002), 100);
  ASSERT_TRUE(r.ok());
  KeyLocationSettings s;
  s.min_spacing_fraction = 0.2;
  EXPECT_FALSE(ExtractKeyLocations(*r, s).ok());
  s.min_spacing_fraction = 0;
  EXPECT_FALSE(ExtractKeyLocations(*r, s).ok());
}

}  // namespace
}  // namespace democap::analysis
