#include "server/common/clock.h"

#include <algorithm>

namespace democap {
namespace {

class RealClock final : public Clock {
 public:
  int64_t SteadyUs() const override { return SteadyNowUs(); }
  int64_t WallUs() const override { return WallNowUs(); }
  void WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                 int64_t deadline_us) const override {
    const int64_t now = SteadyNowUs();
    if (deadline_us > now) cv.wait_for(lock, std::chrono::microseconds(deadline_us - now));
  }
};

}  // namespace

Clock* Clock::Real() {
  static RealClock* const clock = new RealClock();
  return clock;
}

FakeClock::FakeClock(int64_t steady_start_us, int64_t wall_offset_us)
    : wall_offset_us_(wall_offset_us), now_us_(steady_start_us) {}

int64_t FakeClock::SteadyUs() const {
  std::lock_guard lock(mu_);
  return now_us_;
}

int64_t FakeClock::WallUs() const { return SteadyUs() + wall_offset_us_; }

void FakeClock::WaitUntil(std::unique_lock<std::mutex>& lock, std::condition_variable& cv,
                          int64_t deadline_us) const {
  Waiter self{lock.mutex(), &cv, deadline_us};
  {
    std::lock_guard guard(mu_);
    if (now_us_ >= deadline_us) return;
    waiters_.push_back(&self);
  }
  waiters_changed_.notify_all();
  // Advance() sets the time before it takes *self.mu to notify, and the caller holds *self.mu
  // until wait() releases it: a notify cannot fall between the check above and the wait.
  cv.wait(lock);
  std::lock_guard guard(mu_);
  std::erase(waiters_, &self);
}

void FakeClock::Advance(int64_t us) {
  std::vector<std::pair<std::mutex*, std::condition_variable*>> wake;
  {
    std::lock_guard guard(mu_);
    now_us_ += std::max<int64_t>(0, us);
    for (const Waiter* w : waiters_) wake.emplace_back(w->mu, w->cv);
  }
  // Not under mu_: a waiter takes mu_ while holding its own mutex.
  for (auto [mu, cv] : wake) {
    std::lock_guard guard(*mu);
    cv->notify_all();
  }
}

bool FakeClock::AwaitWaiters(size_t n, std::chrono::milliseconds real_timeout) {
  std::unique_lock lock(mu_);
  return waiters_changed_.wait_for(lock, real_timeout, [&] {
    return static_cast<size_t>(std::count_if(waiters_.begin(), waiters_.end(), [&](Waiter* w) {
             return w->deadline_us > now_us_;
           })) >= n;
  });
}

}  // namespace democap
