// Physiological tremor: a small, seeded, band-limited oscillation of the
// hand (8–12 Hz, the physiological tremor band, e.g. Elble & Koller 1990),
// added to the palm position. Each axis is a sum of a few sinusoids with
// frequencies drawn in the band and random phases; deterministic for a seed.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace democap::synthetic {

class Tremor {
 public:
  // amplitude_m: the RMS displacement per axis (0: no tremor).
  Tremor(double amplitude_m, uint64_t seed);
  // Displacement at time t_s.
  Eigen::Vector3d Offset(double t_s) const;
  double amplitude_m() const { return amplitude_m_; }

 private:
  static constexpr int kComponents = 4;
  double amplitude_m_;
  std::array<std::array<double, kComponents>, 3> freq_hz_{}, phase_{};
};

}  // namespace democap::synthetic
