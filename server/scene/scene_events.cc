#include "server/scene/scene_events.h"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>

namespace democap::scene {

void RecordError(democap::v1::Frame* frame, const std::string& part, const std::string& mate,
                 const std::string& cause) {
  auto* e = AddEvent(frame, democap::v1::EVENT_KIND_ERROR, part, cause);
  e->set_mate(mate);
  // Logging only (wall clock): the event, not the log, is the record.
  static std::atomic<int64_t> last_log_us{-1'000'000'000};
  static std::atomic<int> suppressed{0};
  const int64_t now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                             std::chrono::steady_clock::now().time_since_epoch())
                             .count();
  int64_t last = last_log_us.load();
  if (now_us - last < 1'000'000 || !last_log_us.compare_exchange_strong(last, now_us)) {
    ++suppressed;
    return;
  }
  SPDLOG_ERROR("tick {}: {} (not applied; {} more not logged)", frame->tick(), cause,
               suppressed.exchange(0));
}

Status Join(const PhysicsOptions& options, const std::string& mate,
            const assembly::AndOrGraph& graph, assembly::OrderState* order,
            std::vector<std::string>* made) {
  if (options.join_fault) DEMOCAP_RETURN_IF_ERROR(options.join_fault(mate));
  return order->Join(graph, mate, made);
}

}  // namespace democap::scene
