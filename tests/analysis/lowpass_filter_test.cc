#include "server/analysis/lowpass_filter.h"

#include <cmath>
#include <random>

#include <gtest/gtest.h>

namespace democap::analysis {
namespace {

constexpr double kRateHz = 50.0;  // democap's 20 ms tick

std::vector<double> Sinusoid(double f_hz, double rate_hz, int n, double phase) {
  std::vector<double> x(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k)
    x[static_cast<size_t>(k)] = std::sin(2 * M_PI * f_hz * k / rate_hz + phase);
  return x;
}

double MaxAbs(const std::vector<double>& x, size_t from, size_t to) {
  double m = 0;
  for (size_t k = from; k < to; ++k) m = std::max(m, std::abs(x[k]));
  return m;
}

TEST(LowPassFilter, TwoHertzPassesWithUnderTwoPercentChange) {
  for (int n : {101, 250, 257, 1000}) {
    const auto x = Sinusoid(2.0, kRateHz, n, 0.3);
    auto y = LowPass(x, kRateHz, kDefaultCutoffHz);
    ASSERT_TRUE(y.ok()) << y.status().ToString();
    ASSERT_EQ(y->size(), x.size());
    for (size_t k = 0; k < x.size(); ++k)
      EXPECT_NEAR((*y)[k], x[k], 0.02) << "n " << n << " k " << k;
    EXPECT_NEAR(MaxAbs(*y, 0, y->size()), 1.0, 0.02) << n;
  }
}

TEST(LowPassFilter, TwentyFiveHertzIsAttenuatedOverNinetyFivePercent) {
  // At 50 Hz sampling 25 Hz is Nyquist (cosine phase, else all samples are 0);
  // at 200 Hz it is an ordinary tone. The filter keeps end samples as
  // recorded, so the steady state is measured two cut-off periods (0.2 s)
  // in from the ends.
  for (double rate : {50.0, 200.0}) {
    for (double phase : {M_PI / 2, 0.7}) {
      const auto x = Sinusoid(25.0, rate, 400, phase);
      auto y = LowPass(x, rate, kDefaultCutoffHz);
      ASSERT_TRUE(y.ok());
      const size_t edge = static_cast<size_t>(0.2 * rate);
      EXPECT_LT(MaxAbs(*y, edge, y->size() - edge), 0.05 * MaxAbs(x, edge, x.size() - edge))
          << rate;
    }
  }
}

TEST(LowPassFilter, ZeroPhasePeakTimesUnchanged) {
  // 2 Hz tone plus seeded 20 Hz jitter and noise: peaks stay where they were.
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 0.02);
  const int n = 500;
  auto clean = Sinusoid(1.5, kRateHz, n, 0.1);
  auto x = clean;
  const auto jitter = Sinusoid(20.0, kRateHz, n, 0.0);
  for (size_t k = 0; k < x.size(); ++k) x[k] += 0.2 * jitter[k] + noise(rng);
  auto y = LowPass(x, kRateHz, kDefaultCutoffHz);
  ASSERT_TRUE(y.ok());
  int peaks = 0;
  for (size_t k = 1; k + 1 < clean.size(); ++k) {
    if (clean[k] > clean[k - 1] && clean[k] >= clean[k + 1]) {
      ++peaks;
      size_t best = k;
      for (size_t j = k - 5; j <= k + 5; ++j) {
        if ((*y)[j] > (*y)[best]) best = j;
      }
      EXPECT_LE(std::abs(static_cast<long>(best) - static_cast<long>(k)), 1)
          << "peak at sample " << k;
    }
  }
  EXPECT_GE(peaks, 10);
}

TEST(LowPassFilter, EndsDoNotRingOnARamp) {
  std::vector<double> x(137);
  for (size_t k = 0; k < x.size(); ++k) x[k] = 0.01 * static_cast<double>(k);
  auto y = LowPass(x, kRateHz, kDefaultCutoffHz);
  ASSERT_TRUE(y.ok());
  for (size_t k = 0; k < x.size(); ++k) EXPECT_NEAR((*y)[k], x[k], 1e-9) << k;
}

TEST(LowPassFilter, AnyLengthAndBadInput) {
  for (int n = 1; n < 40; ++n) {
    auto y = LowPass(std::vector<double>(static_cast<size_t>(n), 3.0), kRateHz, 5.0);
    ASSERT_TRUE(y.ok());
    ASSERT_EQ(y->size(), static_cast<size_t>(n));
    for (double v : *y) EXPECT_NEAR(v, 3.0, 1e-12);
  }
  EXPECT_FALSE(LowPass({1, 2, 3}, kRateHz, 0).ok());
  EXPECT_FALSE(LowPass({1, 2, 3}, -1, 10).ok());
  EXPECT_FALSE(LowPass({1, NAN, 3}, kRateHz, 10).ok());
}

TEST(LowPassFilter, GainIsHalfAtCutoff) {
  EXPECT_DOUBLE_EQ(LowPassGain(7.5, 10), 1.0);
  EXPECT_NEAR(LowPassGain(10, 10), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(LowPassGain(12.5, 10), 0.0);
}

TEST(LowPassFilter, TrajectoryOrientationStaysUnitAndSmooth) {
  // A slow 3-turn rotation about y with 20 Hz wobble on position and angle.
  Trajectory tr;
  for (int k = 0; k < 300; ++k) {
    const double t = k * 0.02;
    TimedPose p;
    p.t_s = t;
    const double angle = 2 * M_PI * 3 * t / 6.0 + 0.05 * std::sin(2 * M_PI * 20 * t);
    p.T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.T.translation() = Eigen::Vector3d(0.1 * t, 0.001 * std::sin(2 * M_PI * 20 * t), 0);
    tr.push_back(p);
  }
  auto f = LowPassTrajectory(tr, kDefaultCutoffHz);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  // Ends keep their recorded jitter (see the header); look 0.2 s inside.
  for (size_t k = 10; k + 10 < f->size(); ++k) {
    const double t = (*f)[k].t_s;
    const Eigen::AngleAxisd want(2 * M_PI * 3 * t / 6.0, Eigen::Vector3d::UnitY());
    const Eigen::Quaterniond q((*f)[k].T.rotation());
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_LT(q.angularDistance(Eigen::Quaterniond(want)), 0.005) << k;
    EXPECT_NEAR((*f)[k].T.translation().y(), 0.0, 5e-5) << k;
    EXPECT_NEAR((*f)[k].T.translation().x(), 0.1 * t, 1e-6) << k;
  }
}

TEST(LowPassFilter, TrajectoryRejectsNonUniformTimes) {
  Trajectory tr(5);
  for (int k = 0; k < 5; ++k) tr[static_cast<size_t>(k)].t_s = 0.02 * k;
  tr[3].t_s = 0.07;
  EXPECT_FALSE(LowPassTrajectory(tr, 10).ok());
}

}  // namespace
}  // namespace democap::analysis
