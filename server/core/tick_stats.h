// Lateness and duration figures of a session's ticks.
#pragma once

#include <cstdint>
#include <vector>

#include "democap/v1/session.pb.h"

namespace democap::core {

class TickStatsAccumulator {
 public:
  // A tick is "late" when it starts more than this after its deadline.
  static constexpr int64_t kLateUs = 2'000;

  // duration_us: the tick's wall time; cpu_us: its thread's CPU time.
  void Add(int64_t lateness_us, int64_t duration_us, int64_t cpu_us);
  void AddRebase() { ++rebased_; }
  // Records of one tick that the storage queue refused (Database::Enqueue* returned false).
  void AddDropped(int64_t frames, int64_t inputs, int64_t events) {
    frames_dropped_ += frames;
    inputs_dropped_ += inputs;
    events_dropped_ += events;
  }
  // Percentiles over the last kWindow ticks; counts and mean over all.
  democap::v1::TickStats ToProto() const;

 private:
  static constexpr size_t kWindow = 4096;
  int64_t ticks_ = 0, late_ = 0, rebased_ = 0;
  int64_t frames_dropped_ = 0, inputs_dropped_ = 0, events_dropped_ = 0;
  double lateness_sum_us_ = 0, lateness_max_us_ = 0, cpu_sum_us_ = 0;
  std::vector<int64_t> lateness_window_, duration_window_, cpu_window_;  // rings of kWindow
};

}  // namespace democap::core
