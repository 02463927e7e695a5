// Clocks used across democap: steady time for scheduling and latency, Unix
// time for records.
#pragma once

#include <chrono>
#include <cstdint>

namespace democap {

// Monotonic microseconds (CLOCK_MONOTONIC); comparable across threads and processes of one boot.
inline int64_t SteadyNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Unix time in microseconds.
inline int64_t WallNowUs() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// The fixed tick of every session: 50 Hz (capture framework §II-G, 50 fps record).
inline constexpr int64_t kTickUs = 20'000;
inline constexpr double kTickS = 0.02;

}  // namespace democap
