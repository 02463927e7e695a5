#include "server/analysis/lowpass_filter.h"

#include <cmath>
#include <complex>
#include <string>

#include <unsupported/Eigen/FFT>

namespace democap::analysis {
namespace {

bool IsSmooth(size_t n) {
  for (size_t p : {2u, 3u, 5u}) {
    while (n % p == 0) n /= p;
  }
  return n == 1;
}

size_t NextSmooth(size_t n) {
  while (!IsSmooth(n)) ++n;
  return n;
}

Status CheckRates(double sample_rate_hz, double cutoff_hz) {
  if (!std::isfinite(sample_rate_hz) || sample_rate_hz <= 0) {
    return InvalidArgument("low-pass: sample rate " + std::to_string(sample_rate_hz) +
                           " Hz is not positive");
  }
  if (!std::isfinite(cutoff_hz) || cutoff_hz <= 0) {
    return InvalidArgument("low-pass: cut-off " + std::to_string(cutoff_hz) +
                           " Hz is not positive");
  }
  return Status::Ok();
}

// The filter proper, rates already checked.
std::vector<double> Filter(const std::vector<double>& x, double sample_rate_hz, double cutoff_hz) {
  const size_t n = x.size();
  if (n < 3) return x;
  // Residual about the line through the end samples: zero at both ends, so
  // its point reflections join the wrap-around continuously too, and a
  // constant-velocity motion passes exactly.
  const double x0 = x.front();
  const double slope = (x.back() - x.front()) / static_cast<double>(n - 1);
  std::vector<double> r(n);
  for (size_t k = 0; k < n; ++k) r[k] = x[k] - (x0 + slope * static_cast<double>(k));
  const size_t pad = n - 1;
  const size_t total = NextSmooth(n + 2 * pad);
  std::vector<double> padded(total, 0.0);
  for (size_t k = 0; k < pad; ++k) padded[pad - 1 - k] = -r[k + 1];
  for (size_t k = 0; k < n; ++k) padded[pad + k] = r[k];
  for (size_t k = 0; k < pad; ++k) padded[pad + n + k] = -r[n - 2 - k];

  Eigen::FFT<double> fft;
  std::vector<std::complex<double>> spectrum;
  fft.fwd(spectrum, padded);
  for (size_t k = 0; k < total; ++k) {
    const size_t bin = k <= total / 2 ? k : total - k;  // |frequency| of bin k
    spectrum[k] *= LowPassGain(
        static_cast<double>(bin) * sample_rate_hz / static_cast<double>(total), cutoff_hz);
  }
  std::vector<double> out;
  fft.inv(out, spectrum);
  std::vector<double> y(n);
  for (size_t k = 0; k < n; ++k) y[k] = out[pad + k] + x0 + slope * static_cast<double>(k);
  return y;
}

}  // namespace

double LowPassGain(double f_hz, double cutoff_hz) {
  const double lo = 0.75 * cutoff_hz;
  const double hi = 1.25 * cutoff_hz;
  f_hz = std::abs(f_hz);
  if (f_hz <= lo) return 1.0;
  if (f_hz >= hi) return 0.0;
  return 0.5 * (1.0 + std::cos(M_PI * (f_hz - lo) / (hi - lo)));
}

Result<std::vector<double>> LowPass(const std::vector<double>& x, double sample_rate_hz,
                                    double cutoff_hz) {
  DEMOCAP_RETURN_IF_ERROR(CheckRates(sample_rate_hz, cutoff_hz));
  for (size_t k = 0; k < x.size(); ++k) {
    if (!std::isfinite(x[k]))
      return InvalidArgument("low-pass: sample " + std::to_string(k) + " is not finite");
  }
  return Filter(x, sample_rate_hz, cutoff_hz);
}

Result<Trajectory> LowPassTrajectory(const Trajectory& in, double cutoff_hz) {
  const size_t n = in.size();
  if (n < 3) {
    DEMOCAP_RETURN_IF_ERROR(CheckRates(1.0, cutoff_hz));
    return in;
  }
  const double dt = (in.back().t_s - in.front().t_s) / static_cast<double>(n - 1);
  if (!(dt > 0)) return InvalidArgument("low-pass: trajectory times do not increase");
  for (size_t k = 1; k < n; ++k) {
    const double step = in[k].t_s - in[k - 1].t_s;
    if (!(std::abs(step - dt) <= 0.1 * dt)) {
      return InvalidArgument("low-pass: sample " + std::to_string(k) + " is " +
                             std::to_string(step) + " s after the previous one, not the uniform " +
                             std::to_string(dt) + " s");
    }
  }
  DEMOCAP_RETURN_IF_ERROR(CheckRates(1.0 / dt, cutoff_hz));

  std::vector<std::vector<double>> channels(7, std::vector<double>(n));
  Eigen::Quaterniond prev(in[0].T.rotation());
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d p = in[k].T.translation();
    Eigen::Quaterniond q(in[k].T.rotation());
    if (k > 0 && q.dot(prev) < 0) q.coeffs() = -q.coeffs();
    prev = q;
    for (int c = 0; c < 3; ++c) channels[c][k] = p[c];
    channels[3][k] = q.w();
    channels[4][k] = q.x();
    channels[5][k] = q.y();
    channels[6][k] = q.z();
  }
  for (auto& ch : channels) ch = Filter(ch, 1.0 / dt, cutoff_hz);

  Trajectory out(n);
  for (size_t k = 0; k < n; ++k) {
    out[k].t_s = in[k].t_s;
    out[k].T = Eigen::Isometry3d::Identity();
    out[k].T.translation() = Eigen::Vector3d(channels[0][k], channels[1][k], channels[2][k]);
    Eigen::Quaterniond q(channels[3][k], channels[4][k], channels[5][k], channels[6][k]);
    out[k].T.linear() = q.norm() >= 0.5 ? q.normalized().toRotationMatrix() : in[k].T.rotation();
  }
  return out;
}

}  // namespace democap::analysis
