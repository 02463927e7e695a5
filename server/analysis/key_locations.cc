#include "server/analysis/key_locations.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace democap::analysis {
namespace {

double Angle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace

std::vector<double> PathCurvature(const std::vector<ArcSample>& path, int window) {
  const int n = static_cast<int>(path.size());
  std::vector<double> kappa(path.size(), 0.0);
  // Full-length chords only; within w of an end the nearest full estimate holds.
  window = std::min(window, (n - 1) / 2);
  if (window < 1) return kappa;
  for (int i = window; i + window < n; ++i) {
    const Eigen::Vector3d in = path[i].T.translation() - path[i - window].T.translation();
    const Eigen::Vector3d out = path[i + window].T.translation() - path[i].T.translation();
    const double len = 0.5 * (in.norm() + out.norm());
    if (in.norm() > 0 && out.norm() > 0) kappa[i] = Angle(in, out) / len;
  }
  for (int i = 0; i < window; ++i) {
    kappa[i] = kappa[window];
    kappa[n - 1 - i] = kappa[n - 1 - window];
  }
  return kappa;
}

Result<std::vector<KeyLocation>> ExtractKeyLocations(const std::vector<ArcSample>& path,
                                                     const KeyLocationSettings& settings) {
  if (path.size() < 2) return InvalidArgument("key locations: a path needs at least 2 samples");
  if (path.front().s_m != 0)
    return InvalidArgument("key locations: the path does not start at s = 0");
  const double lo = settings.min_spacing_fraction;
  const double hi = settings.max_spacing_fraction;
  if (!(lo > 0 && lo <= hi && hi <= 1)) {
    return InvalidArgument("key locations: spacing fractions " + std::to_string(lo) + ".." +
                           std::to_string(hi) + " are not within 0 < min <= max <= 1");
  }
  const double length = path.back().s_m;
  if (!(length > 0)) return InvalidArgument("key locations: the path has zero length");
  const int n = static_cast<int>(path.size());
  const double h = length / (n - 1);
  const double d_min = lo * length;
  const double d_max = hi * length;

  const std::vector<double> kappa =
      PathCurvature(path, std::max(1, static_cast<int>(std::lround(0.5 * d_max / h))));
  const double kappa_max = *std::max_element(kappa.begin(), kappa.end());
  const double kappa_straight = settings.straight_turn_rad / d_max;
  std::vector<double> spacing(path.size(), d_max);
  if (kappa_max > kappa_straight) {
    for (size_t i = 0; i < path.size(); ++i) {
      const double c =
          std::clamp((kappa[i] - kappa_straight) / (kappa_max - kappa_straight), 0.0, 1.0);
      spacing[i] = d_max - (d_max - d_min) * c;
    }
  }

  auto index_at = [&](double s) {
    return std::clamp(static_cast<int>(std::lround(s / h)), 0, n - 1);
  };
  auto min_spacing = [&](double from, double to) {
    double m = d_max;
    for (int i = index_at(from); i <= index_at(to); ++i)
      m = std::min(m, spacing[static_cast<size_t>(i)]);
    return m;
  };

  std::vector<int> keys = {0};
  double s = 0;
  const double eps = 1e-9 * length;
  while (true) {
    double step = spacing[static_cast<size_t>(index_at(s))];
    for (int iter = 0; iter < 64; ++iter) {
      const double m = min_spacing(s, s + step);
      if (m >= step - eps) break;
      step = m;
    }
    if (s + step >= length - eps) break;
    s += step;
    // Round up to a sample so no gap ends up below the rule's spacing.
    const int next = std::max(keys.back() + 1, static_cast<int>(std::ceil(s / h - 1e-6)));
    if (next >= n - 1) break;
    keys.push_back(next);
    s = path[static_cast<size_t>(keys.back())].s_m;  // snap to the sample the key is at
  }
  if (length - path[static_cast<size_t>(keys.back())].s_m < d_min - eps && keys.size() > 1)
    keys.pop_back();
  keys.push_back(n - 1);

  std::vector<KeyLocation> out;
  out.reserve(keys.size());
  for (int i : keys) {
    const ArcSample& a = path[static_cast<size_t>(i)];
    KeyLocation k;
    k.s_fraction = a.s_m / length;
    k.t_s = a.t_s;
    k.T = a.T;
    k.velocity_m_s = a.velocity_m_s;
    k.curvature_1_m = kappa[static_cast<size_t>(i)];
    out.push_back(k);
  }
  return out;
}

}  // namespace democap::analysis
