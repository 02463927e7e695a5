#include "server/core/queues.h"

namespace democap::core {

void FrameQueue::Push(std::shared_ptr<const democap::v1::Frame> frame) {
  {
    std::lock_guard lock(mu_);
    if (closed_) return;
    if (frames_.size() >= capacity_) {
      frames_.pop_front();
      ++dropped_pending_;
      ++dropped_total_;
    }
    frames_.push_back(std::move(frame));
  }
  cv_.notify_one();
}

void FrameQueue::Close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

std::optional<FrameQueue::Item> FrameQueue::Pop(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return !frames_.empty() || closed_; });
  if (frames_.empty()) return std::nullopt;
  Item item{std::move(frames_.front()), dropped_pending_};
  frames_.pop_front();
  dropped_pending_ = 0;
  return item;
}

bool FrameQueue::closed_and_empty() const {
  std::lock_guard lock(mu_);
  return closed_ && frames_.empty();
}

int64_t FrameQueue::dropped_total() const {
  std::lock_guard lock(mu_);
  return dropped_total_;
}

void AckQueue::Push(democap::v1::HandAck ack) {
  {
    std::lock_guard lock(mu_);
    if (closed_) return;
    acks_.push_back(std::move(ack));
  }
  cv_.notify_one();
}

void AckQueue::Close() {
  {
    std::lock_guard lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

std::optional<democap::v1::HandAck> AckQueue::Pop(std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return !acks_.empty() || closed_; });
  if (acks_.empty()) return std::nullopt;
  auto ack = std::move(acks_.front());
  acks_.pop_front();
  return ack;
}

bool AckQueue::closed_and_empty() const {
  std::lock_guard lock(mu_);
  return closed_ && acks_.empty();
}

}  // namespace democap::core
