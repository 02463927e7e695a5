// Runs every live session's tick at a fixed 50 Hz on a small pool of threads,
// on absolute deadlines (tick n of a session is due at start + n * 20 ms).
// A late tick runs at once and is counted; a session that falls a whole tick
// behind has its schedule moved on (counted as "rebased") instead of running
// a burst of catch-up ticks — no tick is ever skipped, the session's time is
// tick * 20 ms whatever the wall clock did.
//
// Time comes from a Clock: the real one in the server, a FakeClock in tests.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <queue>
#include <thread>
#include <vector>

#include "server/common/clock.h"
#include "server/core/session.h"

namespace democap::core {

class TickScheduler {
 public:
  // Starts `threads` named worker threads ("democap-tick-N") that wait on `clock`'s deadlines.
  // `clock` must outlive the scheduler.
  explicit TickScheduler(int threads, Clock* clock = Clock::Real());
  ~TickScheduler();  // Stop()s
  TickScheduler(const TickScheduler&) = delete;
  TickScheduler& operator=(const TickScheduler&) = delete;

  // Schedules `session`'s first tick: now when no other session is
  // scheduled, else within one tick, at the phase farthest from the other
  // sessions' deadlines (so that sessions started together do not all tick
  // at the same instant). The scheduler keeps it until its Tick() returns
  // false (its final tick). Thread-safe.
  void Add(std::shared_ptr<Session> session);
  // Stops the workers; sessions still scheduled are not ticked again.
  void Stop();
  size_t scheduled() const;

  // What the worker threads did (issue 17 item 4): totals since construction and the last
  // whole window of kLoadWindowUs that had ticks (the current one if that is older than two
  // windows). CPU is each worker's thread CPU around Session::Tick. Thread-safe.
  struct Load {
    int64_t ticks = 0, late_ticks = 0, rebased = 0;
    int64_t tick_cpu_ns = 0;
    int64_t window_us = 0, window_ticks = 0, window_cpu_ns = 0;
  };
  static constexpr int64_t kLoadWindowUs = 1'000'000;
  Load GetLoad() const;

 private:
  struct Entry {
    int64_t deadline_us;
    uint64_t order;  // FIFO among equal deadlines
    std::shared_ptr<Session> session;
    bool operator>(const Entry& o) const {
      return deadline_us != o.deadline_us ? deadline_us > o.deadline_us : order > o.order;
    }
  };
  void Run();
  void NoteLoadLocked(bool late, bool rebased, int64_t cpu_ns, int64_t now_us);  // mu_ held

  Clock* const clock_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  int64_t PhaseDelayLocked(int64_t now_us) const;

  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> heap_;  // guarded by mu_
  // Each scheduled session's deadline modulo the tick, also while it ticks.
  std::map<const Session*, int64_t> phase_of_;    // guarded by mu_
  uint64_t order_ = 0;                            // guarded by mu_
  bool stop_ = false;                             // guarded by mu_
  Load load_;                                     // guarded by mu_; window_* of the last window
  int64_t window_start_us_ = -1;                  // guarded by mu_; the current window's
  int64_t window_ticks_ = 0, window_cpu_ns_ = 0;  // guarded by mu_; the current window's
  std::vector<std::thread> threads_;
};

}  // namespace democap::core
