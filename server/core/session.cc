#include "server/core/session.h"

#include <spdlog/spdlog.h>
#include <time.h>

#include "server/common/clock.h"
#include "server/core/transforms.h"

namespace democap::core {
namespace {

using democap::v1::Event;
using democap::v1::EventKind;
using democap::v1::HandAck;
using democap::v1::HandSide;

constexpr uint32_t SideBit(HandSide side) { return side == democap::v1::HAND_SIDE_LEFT ? 1u : 2u; }

// This thread's CPU time: what a tick costs, however busy the machine is.
int64_t ThreadCpuUs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

const char* SideName(HandSide side) {
  return side == democap::v1::HAND_SIDE_LEFT ? "left" : "right";
}

Event MakeEvent(int64_t tick, EventKind kind, std::string detail,
                HandSide hand = democap::v1::HAND_SIDE_UNSPECIFIED) {
  Event e;
  e.set_tick(tick);
  e.set_kind(kind);
  e.set_hand(hand);
  e.set_detail(std::move(detail));
  return e;
}

HandAck MakeAck(uint64_t sequence, HandAck::Result result, int64_t tick) {
  HandAck a;
  a.set_sequence(sequence);
  a.set_result(result);
  a.set_tick(tick);
  return a;
}

}  // namespace

Session::Session(SessionInfo info, std::shared_ptr<const AssemblyModel> model,
                 storage::Database* db, SessionOptions options, Clock* clock)
    : info_(std::move(info)),
      model_(std::move(model)),
      db_(db),
      options_(options),
      clock_(clock),
      T_world_tracker_(ToEigen(info_.tracker_to_world)),
      scene_(model_->NewScene()),
      hand_mapping_(info_.hand_mapping) {
  if (hand_mapping_) scene_->SetHandMapping(*hand_mapping_);
}

Status Session::SetHandMapping(const democap::v1::HandMapping& resolved) {
  std::lock_guard lock(mu_);
  if (end_requested_) return FailedPrecondition("session " + id_string() + " has ended");
  if (hand_mapping_ && hand_mapping_->SerializeAsString() == resolved.SerializeAsString())
    return Status::Ok();
  hand_mapping_ = resolved;
  hand_mapping_changed_ = true;
  return Status::Ok();
}

Result<int64_t> Session::AttachTracker(std::shared_ptr<AckQueue> acks, const std::string& peer) {
  std::lock_guard lock(mu_);
  if (end_requested_) return FailedPrecondition("session " + id_string() + " is ending");
  const int64_t id = next_stream_++;
  Stream& s = streams_[id];
  s.acks = std::move(acks);
  s.peer = peer;
  return id;
}

Status Session::Submit(int64_t stream, democap::v1::HandFrame sample, int64_t received_us) {
  std::lock_guard lock(mu_);
  if (end_requested_) return FailedPrecondition("session " + id_string() + " has ended");
  auto it = streams_.find(stream);
  if (it == streams_.end() || it->second.closed)
    return FailedPrecondition("tracker stream is not attached");
  Stream& s = it->second;
  uint32_t want = 0;
  for (const auto& hand : sample.hands()) want |= SideBit(hand.side());
  for (const auto& [other_id, other] : streams_) {
    if (other_id == stream || other.closed) continue;
    if (uint32_t clash = other.sides & want) {
      const HandSide side =
          (clash & 1u) ? democap::v1::HAND_SIDE_LEFT : democap::v1::HAND_SIDE_RIGHT;
      return AlreadyExists(
          std::string("hands[].side: the ") + SideName(side) + " hand of session " + id_string() +
          " is already streamed by another tracker (" + other.peer + "); one tracker per hand");
    }
  }
  if (s.pending.size() >= options_.max_pending_per_stream)
    return ResourceExhausted("sample rate: more than " +
                             std::to_string(options_.max_pending_per_stream) +
                             " samples within one 20 ms tick");
  s.sides |= want;
  s.pending.emplace_back(std::move(sample), received_us);
  return Status::Ok();
}

void Session::DetachTracker(int64_t stream) {
  std::lock_guard lock(mu_);
  auto it = streams_.find(stream);
  if (it == streams_.end()) return;
  it->second.closed = true;
  if (finished_) {  // no tick will come to close it
    it->second.acks->Close();
    streams_.erase(it);
  }
}

std::shared_ptr<FrameQueue> Session::Subscribe(size_t capacity) {
  auto q = std::make_shared<FrameQueue>(capacity);
  std::lock_guard lock(mu_);
  if (finished_)
    q->Close();
  else
    subscribers_.push_back(q);
  return q;
}

void Session::Unsubscribe(const std::shared_ptr<FrameQueue>& queue) {
  std::lock_guard lock(mu_);
  std::erase(subscribers_, queue);
}

// Under mu_. Aligns tracker input to this tick: per stream the newest sample
// since the last tick is applied, older ones are superseded (DESIGN "Inputs are
// aligned to ticks"); a silent stream loses its hands after hand_timeout_us.
void Session::CollectInputs(int64_t tick, int64_t now_us, TickHands* hands,
                            democap::v1::Frame* frame, std::vector<storage::InputRecord>* inputs) {
  for (auto it = streams_.begin(); it != streams_.end();) {
    Stream& s = it->second;
    if (!s.announced) {
      frame->add_events()->CopyFrom(
          MakeEvent(tick, democap::v1::EVENT_KIND_TRACKER_CONNECTED, "tracker " + s.peer));
      s.announced = true;
    }
    for (size_t i = 0; i < s.pending.size(); ++i) {
      // A stream that closed before this tick has its hands removed now, so
      // not even its newest sample is applied (it was acked APPLIED without
      // reaching a frame when the last sample and the close met in one tick).
      const bool applied = i + 1 == s.pending.size() && !s.closed;
      auto& [sample, received_us] = s.pending[i];
      s.acks->Push(MakeAck(sample.sequence(),
                           applied ? HandAck::RESULT_APPLIED : HandAck::RESULT_SUPERSEDED, tick));
      storage::InputRecord rec;
      rec.session_id = info_.id;
      rec.tick = tick;
      rec.sequence = sample.sequence();
      rec.applied = applied;
      rec.received_us = received_us;
      for (const auto& h : sample.hands()) rec.side |= static_cast<int32_t>(SideBit(h.side()));
      sample.clear_session_id();
      rec.data = sample.SerializeAsString();
      inputs->push_back(std::move(rec));
      if (applied) {
        s.current = std::move(sample);
        s.current_received_us = received_us;
        s.has_current = true;
      }
    }
    s.pending.clear();
    const bool silent = s.has_current && now_us - s.current_received_us > options_.hand_timeout_us;
    if (s.has_current && !s.closed && !silent) {
      const Eigen::Isometry3d T =
          s.current.has_tracker_pose() ? ToEigen(s.current.tracker_pose()) : T_world_tracker_;
      for (const auto& h : s.current.hands()) {
        auto& slot = h.side() == democap::v1::HAND_SIDE_LEFT ? hands->left : hands->right;
        slot = h;
        TransformHand(T, &*slot);
      }
    }
    if (s.closed) {
      frame->add_events()->CopyFrom(
          MakeEvent(tick, democap::v1::EVENT_KIND_TRACKER_DISCONNECTED, "tracker " + s.peer));
      s.acks->Close();
      it = streams_.erase(it);
    } else {
      ++it;
    }
  }
  // HandState per tracked hand, left first, with the applied sample's identity.
  for (const auto* slot : {&hands->left, &hands->right}) {
    if (!*slot) continue;
    auto* hs = frame->add_hands();
    *hs->mutable_hand() = **slot;
  }
  // Fill input identity after the fact: find the stream that owns each side.
  for (auto& hs : *frame->mutable_hands()) {
    for (const auto& [id, s] : streams_) {
      if (s.has_current && (s.sides & SideBit(hs.hand().side()))) {
        hs.set_input_sequence(s.current.sequence());
        hs.set_input_age_us(now_us - s.current_received_us);
      }
    }
  }
}

bool Session::Tick(int64_t deadline_us) {
  const int64_t start_us = clock_->SteadyUs();
  const int64_t start_cpu_us = ThreadCpuUs();
  const int64_t tick = next_tick_++;
  auto frame = std::make_shared<democap::v1::Frame>();
  frame->set_tick(tick);
  frame->set_time_us(tick * kTickUs);
  frame->set_wall_time_us(clock_->WallUs());
  frame->set_lateness_us(std::max<int64_t>(0, start_us - deadline_us));
  if (tick == 0)
    frame->add_events()->CopyFrom(
        MakeEvent(tick, democap::v1::EVENT_KIND_SESSION_STARTED, "assembly " + info_.assembly));

  TickHands hands;
  std::vector<storage::InputRecord> inputs;
  bool final_tick;
  std::optional<democap::v1::HandMapping> new_mapping;
  {
    std::lock_guard lock(mu_);
    final_tick = end_requested_;
    CollectInputs(tick, start_us, &hands, frame.get(), &inputs);
    if (hand_mapping_changed_) new_mapping = hand_mapping_;
    hand_mapping_changed_ = false;
  }
  if (new_mapping) scene_->SetHandMapping(*new_mapping);
  for (auto [had, now, side] :
       {std::tuple{&had_left_, hands.left.has_value(), democap::v1::HAND_SIDE_LEFT},
        std::tuple{&had_right_, hands.right.has_value(), democap::v1::HAND_SIDE_RIGHT}}) {
    if (*had != now)
      frame->add_events()->CopyFrom(MakeEvent(
          tick, now ? democap::v1::EVENT_KIND_HAND_FOUND : democap::v1::EVENT_KIND_HAND_LOST,
          std::string(SideName(side)) + " hand", side));
    *had = now;
  }

  scene_->Step(hands, frame.get());

  if (final_tick)
    frame->add_events()->CopyFrom(MakeEvent(tick, democap::v1::EVENT_KIND_SESSION_ENDED, ""));

  Record(*frame, std::move(inputs), start_us);

  std::lock_guard lock(mu_);
  for (const auto& e : frame->events())
    if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED && !e.mate().empty())
      assembled_mates_.insert(e.mate());
  for (const auto& q : subscribers_) q->Push(frame);
  stats_.Add(start_us - deadline_us, clock_->SteadyUs() - start_us, ThreadCpuUs() - start_cpu_us);
  if (final_tick) {
    for (const auto& q : subscribers_) q->Close();
    subscribers_.clear();
    for (auto& [id, s] : streams_) s.acks->Close();
    streams_.clear();
    finished_ = true;
    finished_cv_.notify_all();
    return false;
  }
  return true;
}

void Session::Record(const democap::v1::Frame& frame, std::vector<storage::InputRecord> inputs,
                     int64_t now_us) {
  Refused refused;
  refused.frames = !db_->EnqueueFrame(
      storage::FrameRecord{info_.id, frame.tick(), frame.time_us(), frame.SerializeAsString()});
  for (auto& in : inputs) refused.inputs += !db_->EnqueueInput(std::move(in));
  for (const auto& e : frame.events())
    refused.events += !db_->EnqueueEvent(
        storage::EventRecord{info_.id, frame.tick(), static_cast<int32_t>(e.kind()),
                             e.SerializeAsString(), frame.wall_time_us(), e.mate()});
  if (!refused.frames && !refused.inputs && !refused.events) return;
  {
    std::lock_guard lock(mu_);
    stats_.AddDropped(refused.frames, refused.inputs, refused.events);
  }
  unlogged_refused_.frames += refused.frames;
  unlogged_refused_.inputs += refused.inputs;
  unlogged_refused_.events += refused.events;
  if (now_us < next_refused_log_us_) return;
  // At most once a second: a full queue refuses every tick until the writer catches up.
  SPDLOG_WARN(
      "session {}: storage queue full (tick {}): {} frames, {} inputs, {} events not stored "
      "since the last warning",
      info_.id, frame.tick(), unlogged_refused_.frames, unlogged_refused_.inputs,
      unlogged_refused_.events);
  unlogged_refused_ = {};
  next_refused_log_us_ = now_us + 1'000'000;
}

void Session::NoteRebased() {
  std::lock_guard lock(mu_);
  stats_.AddRebase();
}

void Session::RequestEnd(storage::SessionStatus status) {
  std::lock_guard lock(mu_);
  if (end_requested_) return;
  end_requested_ = true;
  final_status_ = status;
}

void Session::WaitFinished() {
  std::unique_lock lock(mu_);
  finished_cv_.wait(lock, [&] { return finished_; });
}

storage::SessionStatus Session::final_status() const {
  std::lock_guard lock(mu_);
  return final_status_;
}

bool Session::finished() const {
  std::lock_guard lock(mu_);
  return finished_;
}

democap::v1::TickStats Session::Stats() const {
  std::lock_guard lock(mu_);
  return stats_.ToProto();
}

democap::v1::Session Session::Describe() const {
  democap::v1::Session s;
  s.set_id(id_string());
  s.set_assembly(info_.assembly);
  s.set_name(info_.name);
  s.set_operator_(info_.operator_name);
  s.set_status(democap::v1::SESSION_STATUS_LIVE);
  s.mutable_created()->set_seconds(info_.created_us / 1'000'000);
  s.mutable_created()->set_nanos(static_cast<int32_t>(info_.created_us % 1'000'000) * 1000);
  *s.mutable_tracker_to_world() = info_.tracker_to_world;
  s.set_resimulated_from(info_.resimulated_from);
  s.set_robot_run_of(info_.robot_run_of);
  s.set_workcell(info_.workcell);
  s.set_assembly_hash(info_.assembly_hash);
  s.set_server_version(info_.server_version);
  s.set_mates_total(info_.mates_total);
  std::lock_guard lock(mu_);
  s.set_mates_assembled(static_cast<int32_t>(assembled_mates_.size()));
  if (hand_mapping_) *s.mutable_hand_mapping() = *hand_mapping_;
  *s.mutable_tick_stats() = stats_.ToProto();
  s.set_frame_count(stats_.ToProto().ticks());
  s.set_trackers(static_cast<int32_t>(streams_.size()));
  s.set_viewers(static_cast<int32_t>(subscribers_.size()));
  return s;
}

}  // namespace democap::core
