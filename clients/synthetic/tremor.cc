#include "clients/synthetic/tremor.h"

#include <cmath>
#include <random>

namespace democap::synthetic {

Tremor::Tremor(double amplitude_m, uint64_t seed) : amplitude_m_(amplitude_m) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> band(8.0, 12.0), phase(0, 2 * M_PI);
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < kComponents; ++k) {
      freq_hz_[a][k] = band(rng);
      phase_[a][k] = phase(rng);
    }
}

Eigen::Vector3d Tremor::Offset(double t_s) const {
  if (amplitude_m_ <= 0) return Eigen::Vector3d::Zero();
  // A sum of K unit sinusoids has RMS sqrt(K/2).
  const double scale = amplitude_m_ / std::sqrt(kComponents / 2.0);
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int a = 0; a < 3; ++a)
    for (int k = 0; k < kComponents; ++k)
      out[a] += scale * std::sin(2 * M_PI * freq_hz_[a][k] * t_s + phase_[a][k]);
  return out;
}

}  // namespace democap::synthetic
