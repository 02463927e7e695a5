// Small thread-safe queues between a session's tick and the gRPC handler
// threads that serve its viewers and trackers. The tick side never blocks.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>

#include "democap/v1/hand.pb.h"
#include "democap/v1/scene.pb.h"

namespace democap::core {

// Live states for one viewer. When full, the oldest state is dropped and
// counted: a slow viewer loses old states and never slows the tick.
class FrameQueue {
 public:
  explicit FrameQueue(size_t capacity) : capacity_(capacity < 1 ? 1 : capacity) {}

  // Tick thread. Never blocks (beyond the short queue mutex).
  void Push(std::shared_ptr<const democap::v1::Frame> frame);
  // No more frames will come (session ended or server stopping).
  void Close();

  struct Item {
    std::shared_ptr<const democap::v1::Frame> frame;
    int64_t dropped_before = 0;  // states dropped since the previous Pop
  };
  // Handler thread. Waits up to `timeout`; nullopt on timeout or when closed and drained.
  std::optional<Item> Pop(std::chrono::milliseconds timeout);
  bool closed_and_empty() const;
  int64_t dropped_total() const;

 private:
  const size_t capacity_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::shared_ptr<const democap::v1::Frame>> frames_;  // guarded by mu_
  int64_t dropped_pending_ = 0;                                   // guarded by mu_
  int64_t dropped_total_ = 0;                                     // guarded by mu_
  bool closed_ = false;                                           // guarded by mu_
};

// Acks for one tracker stream, written by its handler thread. Unbounded but
// bounded in practice by the stream's own send rate (one ack per sample).
class AckQueue {
 public:
  void Push(democap::v1::HandAck ack);
  void Close();
  // Waits up to `timeout`; nullopt on timeout or when closed and drained.
  std::optional<democap::v1::HandAck> Pop(std::chrono::milliseconds timeout);
  bool closed_and_empty() const;

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::deque<democap::v1::HandAck> acks_;  // guarded by mu_
  bool closed_ = false;                    // guarded by mu_
};

}  // namespace democap::core
