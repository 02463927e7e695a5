// One live session: one assembly being demonstrated. It owns its scene, its
// tracker input buffers and its viewer queues; the TickScheduler calls Tick()
// every 20 ms on one of its threads, never two at once for one session.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/hand.pb.h"
#include "democap/v1/scene.pb.h"
#include "democap/v1/session.pb.h"
#include "server/common/clock.h"
#include "server/common/status.h"
#include "server/core/queues.h"
#include "server/core/scene_simulator.h"
#include "server/core/tick_stats.h"
#include "storage/database.h"

namespace democap::core {

struct SessionOptions {
  // A tracker stream with no sample for this long loses its hands (they come
  // back with its next sample). 250 ms: 27 missed samples of a 110 Hz Leap.
  int64_t hand_timeout_us = 250'000;
  // Samples a stream may queue between two ticks (beyond: RESOURCE_EXHAUSTED
  // for that sample). 32 per 20 ms is 1600 Hz, 14x a Leap Motion.
  size_t max_pending_per_stream = 32;

  // Admission (SessionManager::Create refuses a session past these with
  // RESOURCE_EXHAUSTED naming the limit, so the sessions running keep their
  // 50 Hz). Live sessions at once; 0: no cap.
  int max_sessions = 64;
  // The tick CPU the live sessions may use together: this fraction of
  // min(tick_threads, cores) × 20 ms per tick (more threads than cores add
  // no CPU). A session costs its tick thread's CPU p99 (TickStats
  // tick_cpu_p99_ms) once it has run 50 ticks, before that its assembly's
  // last measured one in this process, or the estimates below. CPU time, not
  // wall time: on a busy machine a tick's wall time counts the other
  // processes too (a loaded machine measured 80-195 ms "per airplane tick").
  double tick_budget_fraction = 0.8;
  int tick_threads = 2;  // the scheduler's threads (--tick-threads)
  int cores = 0;         // CPUs the ticks may use; 0: std::thread::hardware_concurrency()
  // Estimates for an assembly not measured yet: the airplane's tick CPU p99
  // was 1.2-1.4 ms without the server (bench_capture_tick), its live tick
  // p99 2.05 ms on a quiet machine; a hands-only session's 0.50-0.71 ms
  // (docs/benchmarks.md, democap-loadgen).
  double physics_cost_ms = 3.0;
  double hands_only_cost_ms = 0.7;
};

struct SessionInfo {
  int64_t id = 0;
  std::string assembly;
  std::string name;
  std::string operator_name;
  int64_t created_us = 0;  // Unix time
  democap::v1::Pose tracker_to_world;
  std::string resimulated_from;
  std::string robot_run_of;  // a robot run: the captured session and the workcell
  std::string workcell;
  std::string assembly_hash;  // the model's content hash
  std::string server_version;
  int32_t mates_total = 0;
  std::optional<democap::v1::HandMapping> hand_mapping;  // resolved; absent: none
};

class Session {
 public:
  // `db` and `clock` must outlive the session. The model is shared with other sessions.
  // `clock` gives the tick's start (lateness, the hand timeout) and the frames' wall time.
  Session(SessionInfo info, std::shared_ptr<const AssemblyModel> model, storage::Database* db,
          SessionOptions options = {}, Clock* clock = Clock::Real());
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  int64_t id() const { return info_.id; }
  std::string id_string() const { return std::to_string(info_.id); }
  const SessionInfo& info() const { return info_; }
  // The session's time source: Submit()'s `received_steady_us` is on its steady scale.
  const Clock& clock() const { return *clock_; }

  // --- Trackers (gRPC handler threads) ---
  // Registers a stream; its acks go to `acks`. FAILED_PRECONDITION once ending.
  Result<int64_t> AttachTracker(std::shared_ptr<AckQueue> acks, const std::string& peer);
  // Queues a validated sample for the next tick. ALREADY_EXISTS if another
  // stream of this session owns one of its hand sides (the stream should end);
  // RESOURCE_EXHAUSTED if the stream sends faster than max_pending_per_stream.
  Status Submit(int64_t stream, democap::v1::HandFrame sample, int64_t received_steady_us);
  // The stream closed: its hands go at the next tick, which also sends its
  // last acks and then closes its AckQueue.
  void DetachTracker(int64_t stream);

  // --- Viewers (gRPC handler threads) ---
  std::shared_ptr<FrameQueue> Subscribe(size_t capacity);
  void Unsubscribe(const std::shared_ptr<FrameQueue>& queue);

  // --- Scheduler thread ---
  // Runs one tick that was due at `deadline_us` (steady clock) and records it. The records
  // go to the storage queue without waiting; those it refuses (full) are counted in Stats()
  // (frames_dropped, inputs_dropped, events_dropped) and logged at most once a second.
  // Returns false after the final tick (the session asked to end).
  bool Tick(int64_t deadline_us);
  void NoteRebased();

  // --- Ending (any thread but the scheduler's) ---
  // Asks for a final tick; idempotent. `status` is what the session will be
  // stored with (ended, or interrupted on server shutdown).
  void RequestEnd(storage::SessionStatus status);
  // Blocks until the final tick has run and been queued for storage.
  void WaitFinished();
  storage::SessionStatus final_status() const;
  bool finished() const;

  // Replaces the hand mapping (resolved: core/hand_mapping.h) from the next
  // tick on; FAILED_PRECONDITION once the session is ending. A mapping equal
  // to the one in effect changes nothing (re-simulation relies on it).
  Status SetHandMapping(const democap::v1::HandMapping& resolved);

  // A snapshot for GetSession (status LIVE).
  democap::v1::Session Describe() const;
  democap::v1::TickStats Stats() const;

 private:
  struct Stream {
    std::shared_ptr<AckQueue> acks;
    std::string peer;
    uint32_t sides = 0;  // bit 1 left, bit 2 right: sides this stream owns
    std::vector<std::pair<democap::v1::HandFrame, int64_t>> pending;  // sample, received_us
    democap::v1::HandFrame current;                                   // last applied sample
    int64_t current_received_us = 0;
    bool has_current = false;
    bool closed = false;
    bool announced = false;  // TRACKER_CONNECTED emitted
  };

  void CollectInputs(int64_t tick, int64_t now_us, TickHands* hands, democap::v1::Frame* frame,
                     std::vector<storage::InputRecord>* inputs);
  // Queues the tick's records for storage; counts and logs what the queue refuses.
  void Record(const democap::v1::Frame& frame, std::vector<storage::InputRecord> inputs,
              int64_t now_us);

  const SessionInfo info_;
  const std::shared_ptr<const AssemblyModel> model_;
  storage::Database* const db_;
  const SessionOptions options_;
  Clock* const clock_;
  const Eigen::Isometry3d T_world_tracker_;

  // Touched by the tick only (one thread at a time, ordered by the scheduler).
  std::unique_ptr<SceneSimulator> scene_;
  int64_t next_tick_ = 0;
  bool had_left_ = false, had_right_ = false;
  struct Refused {
    int64_t frames = 0, inputs = 0, events = 0;
  } unlogged_refused_;               // since the last warning
  int64_t next_refused_log_us_ = 0;  // steady time before which no warning is logged

  mutable std::mutex mu_;
  std::map<int64_t, Stream> streams_;                                     // guarded by mu_
  int64_t next_stream_ = 1;                                               // guarded by mu_
  std::vector<std::shared_ptr<FrameQueue>> subscribers_;                  // guarded by mu_
  std::optional<democap::v1::HandMapping> hand_mapping_;                  // guarded by mu_
  bool hand_mapping_changed_ = false;                                     // guarded by mu_
  bool end_requested_ = false;                                            // guarded by mu_
  bool finished_ = false;                                                 // guarded by mu_
  storage::SessionStatus final_status_ = storage::SessionStatus::kEnded;  // guarded by mu_
  TickStatsAccumulator stats_;                                            // guarded by mu_
  std::set<std::string> assembled_mates_;  // guarded by mu_; as the writer counts them
  std::condition_variable finished_cv_;
};

}  // namespace democap::core
