#include "server/core/tick_stats.h"

#include <algorithm>

namespace democap::core {
namespace {

double PercentileMs(std::vector<int64_t> v, size_t percent) {
  if (v.empty()) return 0;
  size_t k = (v.size() * percent) / 100;
  if (k >= v.size()) k = v.size() - 1;
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k] / 1000.0;
}

}  // namespace

void TickStatsAccumulator::Add(int64_t lateness_us, int64_t duration_us, int64_t cpu_us) {
  if (lateness_us < 0) lateness_us = 0;
  const size_t slot = static_cast<size_t>(ticks_) % kWindow;
  if (lateness_window_.size() < kWindow) {
    lateness_window_.push_back(lateness_us);
    duration_window_.push_back(duration_us);
    cpu_window_.push_back(cpu_us);
  } else {
    lateness_window_[slot] = lateness_us;
    duration_window_[slot] = duration_us;
    cpu_window_[slot] = cpu_us;
  }
  cpu_sum_us_ += cpu_us;
  ++ticks_;
  if (lateness_us > kLateUs) ++late_;
  lateness_sum_us_ += lateness_us;
  lateness_max_us_ = std::max<double>(lateness_max_us_, lateness_us);
}

democap::v1::TickStats TickStatsAccumulator::ToProto() const {
  democap::v1::TickStats s;
  s.set_ticks(ticks_);
  s.set_late_ticks(late_);
  s.set_rebased(rebased_);
  s.set_frames_dropped(frames_dropped_);
  s.set_inputs_dropped(inputs_dropped_);
  s.set_events_dropped(events_dropped_);
  s.set_lateness_mean_ms(ticks_ ? lateness_sum_us_ / ticks_ / 1000.0 : 0);
  s.set_lateness_max_ms(lateness_max_us_ / 1000.0);
  s.set_lateness_p99_ms(PercentileMs(lateness_window_, 99));
  s.set_tick_duration_p99_ms(PercentileMs(duration_window_, 99));
  s.set_tick_duration_p50_ms(PercentileMs(duration_window_, 50));
  s.set_tick_duration_max_ms(PercentileMs(duration_window_, 100));
  s.set_tick_cpu_p50_ms(PercentileMs(cpu_window_, 50));
  s.set_tick_cpu_p99_ms(PercentileMs(cpu_window_, 99));
  s.set_tick_cpu_mean_ms(ticks_ ? cpu_sum_us_ / ticks_ / 1000.0 : 0);
  return s;
}

}  // namespace democap::core
