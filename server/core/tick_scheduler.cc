#include "server/core/tick_scheduler.h"

#include <pthread.h>
#include <time.h>

#include <algorithm>
#include <string>

#include "server/common/clock.h"
#include "server/core/tick_stats.h"

namespace democap::core {
namespace {

int64_t ThreadCpuNs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

TickScheduler::TickScheduler(int threads, Clock* clock) : clock_(clock) {
  if (threads < 1) threads = 1;
  for (int i = 0; i < threads; ++i) {
    threads_.emplace_back([this] { Run(); });
    std::string name = "democap-tick-" + std::to_string(i);
    pthread_setname_np(threads_.back().native_handle(), name.c_str());
  }
}

TickScheduler::~TickScheduler() { Stop(); }

void TickScheduler::Add(std::shared_ptr<Session> session) {
  {
    std::lock_guard lock(mu_);
    const int64_t now = clock_->SteadyUs();
    const int64_t first = now + PhaseDelayLocked(now);
    phase_of_[session.get()] = first % kTickUs;
    heap_.push(Entry{first, order_++, std::move(session)});
  }
  cv_.notify_all();
}

// Sessions created together (a lab starting its stations, a load client)
// would all be due at the same instant of every tick and wait for each
// other: the last of n on a thread starts (n - 1) ticks' work late. The new
// session's ticks are put in the middle of the widest gap between the
// scheduled sessions' deadlines (modulo the tick), so n sessions end up
// kTickUs / n apart; its first tick waits at most one tick for it.
int64_t TickScheduler::PhaseDelayLocked(int64_t now_us) const {
  if (phase_of_.empty()) return 0;
  std::vector<int64_t> phases;
  phases.reserve(phase_of_.size());
  for (const auto& [session, phase] : phase_of_) phases.push_back(phase);
  std::sort(phases.begin(), phases.end());
  int64_t best_start = phases.back(), best_gap = phases.front() + kTickUs - phases.back();
  for (size_t i = 1; i < phases.size(); ++i)
    if (phases[i] - phases[i - 1] > best_gap) {
      best_gap = phases[i] - phases[i - 1];
      best_start = phases[i - 1];
    }
  const int64_t phase = (best_start + best_gap / 2) % kTickUs;
  return ((phase - now_us % kTickUs) % kTickUs + kTickUs) % kTickUs;
}

void TickScheduler::Stop() {
  {
    std::lock_guard lock(mu_);
    if (stop_ && threads_.empty()) return;
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
  std::lock_guard lock(mu_);
  while (!heap_.empty()) heap_.pop();
  phase_of_.clear();
}

size_t TickScheduler::scheduled() const {
  std::lock_guard lock(mu_);
  return heap_.size();
}

void TickScheduler::NoteLoadLocked(bool late, bool rebased, int64_t cpu_ns, int64_t now_us) {
  ++load_.ticks;
  load_.late_ticks += late;
  load_.rebased += rebased;
  load_.tick_cpu_ns += cpu_ns;
  if (window_start_us_ < 0) window_start_us_ = now_us;
  if (now_us - window_start_us_ >= kLoadWindowUs) {
    load_.window_us = now_us - window_start_us_;
    load_.window_ticks = window_ticks_;
    load_.window_cpu_ns = window_cpu_ns_;
    window_start_us_ = now_us;
    window_ticks_ = window_cpu_ns_ = 0;
  }
  ++window_ticks_;
  window_cpu_ns_ += cpu_ns;
}

TickScheduler::Load TickScheduler::GetLoad() const {
  std::lock_guard lock(mu_);
  Load l = load_;
  const int64_t now = clock_->SteadyUs();
  if (window_start_us_ >= 0 && now - window_start_us_ >= 2 * kLoadWindowUs) {
    // No tick has closed a window for a while: the current one is the recent figure.
    l.window_us = now - window_start_us_;
    l.window_ticks = window_ticks_;
    l.window_cpu_ns = window_cpu_ns_;
  }
  return l;
}

void TickScheduler::Run() {
  std::unique_lock lock(mu_);
  while (!stop_) {
    if (heap_.empty()) {
      cv_.wait(lock);
      continue;
    }
    if (heap_.top().deadline_us > clock_->SteadyUs()) {
      clock_->WaitUntil(lock, cv_, heap_.top().deadline_us);
      continue;
    }
    Entry e = heap_.top();
    heap_.pop();
    lock.unlock();
    const int64_t started = clock_->SteadyUs();
    const int64_t cpu0 = ThreadCpuNs();
    const bool more = e.session->Tick(e.deadline_us);
    const int64_t cpu_ns = ThreadCpuNs() - cpu0;
    int64_t next = e.deadline_us + kTickUs;
    const int64_t after = clock_->SteadyUs();
    const bool rebased = more && after - next >= kTickUs;
    if (rebased) {
      // A whole tick behind: move the schedule on rather than spiral.
      e.session->NoteRebased();
      next = after;
    }
    lock.lock();
    NoteLoadLocked(started - e.deadline_us > TickStatsAccumulator::kLateUs, rebased, cpu_ns, after);
    if (more) {
      phase_of_[e.session.get()] = next % kTickUs;
      heap_.push(Entry{next, order_++, std::move(e.session)});
      cv_.notify_one();
    } else {
      phase_of_.erase(e.session.get());
    }
  }
}

}  // namespace democap::core
