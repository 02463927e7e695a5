#include "server/core/tick_scheduler.h"

#include <pthread.h>

#include <string>

#include "server/common/clock.h"

namespace democap::core {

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
    heap_.push(Entry{clock_->SteadyUs(), order_++, std::move(session)});
  }
  cv_.notify_all();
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
}

size_t TickScheduler::scheduled() const {
  std::lock_guard lock(mu_);
  return heap_.size();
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
    const bool more = e.session->Tick(e.deadline_us);
    int64_t next = e.deadline_us + kTickUs;
    const int64_t after = clock_->SteadyUs();
    if (more && after - next >= kTickUs) {
      // A whole tick behind: move the schedule on rather than spiral.
      e.session->NoteRebased();
      next = after;
    }
    lock.lock();
    if (more) {
      heap_.push(Entry{next, order_++, std::move(e.session)});
      cv_.notify_one();
    }
  }
}

}  // namespace democap::core
