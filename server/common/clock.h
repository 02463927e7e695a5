// Clocks used across democap: steady time for scheduling and latency, Unix
// time for records. Code that schedules or times out (TickScheduler, Session)
// reads time through a `Clock` so that tests can drive it with a FakeClock.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <vector>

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

// A source of time. Implementations are thread-safe.
class Clock {
 public:
  virtual ~Clock() = default;
  // Steady microseconds: never goes back; the time of deadlines and timeouts.
  virtual int64_t SteadyUs() const = 0;
  // Unix microseconds: the time stamped on records.
  virtual int64_t WallUs() const = 0;
  // Called with `lock` (on the mutex that guards the caller's state) held; returns with it
  // held once SteadyUs() >= deadline_us, `cv` was notified, or spuriously. Callers re-check
  // their state and the time in a loop, as with std::condition_variable::wait_until.
  virtual void WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                         int64_t deadline_us) const = 0;

  // The process's real clock (SteadyNowUs, WallNowUs); never destroyed.
  static Clock* Real();
};

// A manually advanced clock for tests. Time moves only by Advance(); a thread in WaitUntil
// is woken by every Advance() (which takes the waiter's mutex, so no wake-up is lost).
// Thread-safe, except that an object waiting on it must not be destroyed during an Advance().
class FakeClock final : public Clock {
 public:
  // Steady time starts at `steady_start_us`; wall time is steady time + `wall_offset_us`.
  explicit FakeClock(int64_t steady_start_us = 1'000'000,
                     int64_t wall_offset_us = 1'700'000'000'000'000);

  int64_t SteadyUs() const override;
  int64_t WallUs() const override;
  void WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                 int64_t deadline_us) const override;

  // Moves time on by `us` (>= 0) and wakes every waiter.
  void Advance(int64_t us);
  // Blocks (for at most `real_timeout`) until `n` threads wait in WaitUntil for a deadline
  // still in the future, i.e. have done everything due up to now. False on timeout.
  bool AwaitWaiters(size_t n, std::chrono::milliseconds real_timeout = std::chrono::seconds(10));

 private:
  struct Waiter {
    std::mutex* mu;
    std::condition_variable* cv;
    int64_t deadline_us;
  };

  const int64_t wall_offset_us_;
  mutable std::mutex mu_;
  mutable std::condition_variable waiters_changed_;
  int64_t now_us_;                        // guarded by mu_
  mutable std::vector<Waiter*> waiters_;  // guarded by mu_
};

}  // namespace democap
