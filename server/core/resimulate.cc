#include "server/core/resimulate.h"

#include <google/protobuf/io/zero_copy_stream_impl_lite.h>
#include <google/protobuf/util/message_differencer.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "server/common/clock.h"
#include "server/core/stored_tick.h"

namespace democap::core {
namespace {

// Waits (off the tick threads) while the storage queue is full.
template <typename Fn>
Status EnqueueWithRetry(Fn&& enqueue) {
  for (int i = 0; i < 10'000; ++i) {
    if (enqueue()) return Status::Ok();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return ResourceExhausted("storage queue stayed full for 10 s");
}

// The first field in which two frames differ, with both values, in
// MessageDifferencer's report form ("modified: parts[2].pose.position_m.x:
// 0.1 -> 0.2"); fields are compared in field-number order.
std::string FirstDifference(const democap::v1::Frame& original, const democap::v1::Frame& now) {
  std::string report;
  {
    google::protobuf::io::StringOutputStream stream(&report);
    google::protobuf::util::MessageDifferencer::StreamReporter reporter(&stream);
    google::protobuf::util::MessageDifferencer differencer;
    differencer.ReportDifferencesTo(&reporter);
    if (differencer.Compare(original, now)) return "equal fields, different bytes";
  }
  return report.substr(0, report.find('\n'));
}

}  // namespace

Result<democap::v1::ResimulateResponse> Resimulate(SessionManager& m,
                                                   const democap::v1::ResimulateRequest& req) {
  auto original = m.Get(req.session_id());
  if (!original.ok()) return original.status();
  if (original->status() == democap::v1::SESSION_STATUS_LIVE)
    return FailedPrecondition("session " + req.session_id() +
                              " is live; end it before re-simulating it");
  for (auto [v, name, hi] : {std::tuple{req.theta1_deg(), "theta1_deg", 180.0},
                             std::tuple{req.theta2_deg(), "theta2_deg", 180.0},
                             std::tuple{req.radius_m(), "radius_m", 1.0}})
    if (!std::isfinite(v) || v < 0 || v > hi)
      return InvalidArgument(std::string(name) + ": " + std::to_string(v) + " outside [0, " +
                             std::to_string(hi) + "] (0 keeps the assembly file's value)");
  auto model = m.catalog().Find(original->assembly());
  if (!model.ok())
    return FailedPrecondition("session " + req.session_id() +
                              "'s assembly is not in the catalog: " + model.status().message());
  DEMOCAP_RETURN_IF_ERROR(
      m.CheckAssemblyUnchanged(*original, req.allow_changed_assembly(), "re-simulating it"));
  SceneOverrides overrides{req.theta1_deg(), req.theta2_deg(), req.radius_m()};
  auto scene = (*model)->NewScene(overrides);

  storage::NewSession ns;
  ns.assembly = original->assembly();
  ns.name = "resim of " + original->id() +
            (original->name().empty() ? "" : " (" + original->name() + ")");
  ns.operator_name = original->operator_();
  ns.created_us = WallNowUs();
  ns.resimulated_from = original->id();
  // The new session ran with the catalog's assembly as it is now.
  ns.assembly_hash = (*model)->proto.content_hash();
  ns.server_version = SessionManager::ServerVersion();
  ns.mates_total = (*model)->proto.mates_size();
  democap::v1::CreateSessionRequest settings;
  settings.set_assembly(original->assembly());
  *settings.mutable_tracker_to_world() = original->tracker_to_world();
  if (original->has_hand_mapping()) *settings.mutable_hand_mapping() = original->hand_mapping();
  ns.settings = settings.SerializeAsString();
  auto new_id = m.db().CreateSession(ns);
  if (!new_id.ok()) return new_id.status();

  const int64_t source = std::stoll(original->id());
  democap::v1::ResimulateResponse resp;
  resp.set_new_session_id(std::to_string(*new_id));
  bool identical = true;
  resp.set_first_difference_tick(-1);
  Status failure;
  std::string mapping_applied;  // the hand mapping last given to the scene, serialised
  Status read = m.db().ReadFrames(source, 0, -1, [&](const storage::FrameRecord& rec) {
    democap::v1::Frame frame;
    if (!frame.ParseFromString(rec.data)) {
      failure = Internal("stored frame of tick " + std::to_string(rec.tick) + " does not parse");
      return false;
    }
    // A frame with a hand mapping recorded the tracked hands and the mapping
    // in effect: the scene maps them again (core/hand_mapping.h).
    StoredTickInput in = TakeStoredTickInput(&frame);
    if (in.mapping) {
      std::string mapping = in.mapping->SerializeAsString();
      if (mapping != mapping_applied) scene->SetHandMapping(*in.mapping);
      mapping_applied = std::move(mapping);
    }
    scene->Step(in.hands, &frame);
    if (in.ended) {
      auto* e = frame.add_events();
      e->set_tick(frame.tick());
      e->set_kind(democap::v1::EVENT_KIND_SESSION_ENDED);
    }
    std::string data = frame.SerializeAsString();
    if (identical && data != rec.data) {
      identical = false;
      democap::v1::Frame original_frame;
      if (!original_frame.ParseFromString(rec.data)) {
        failure = Internal("stored frame of tick " + std::to_string(rec.tick) + " does not parse");
        return false;
      }
      resp.set_first_difference_tick(frame.tick());
      resp.set_first_difference(FirstDifference(original_frame, frame));
    }
    failure = EnqueueWithRetry([&] {
      return m.db().EnqueueFrame(
          storage::FrameRecord{*new_id, frame.tick(), frame.time_us(), data});
    });
    for (const auto& e : frame.events()) {
      if (!failure.ok()) break;
      failure = EnqueueWithRetry([&] {
        return m.db().EnqueueEvent(
            storage::EventRecord{*new_id, frame.tick(), static_cast<int32_t>(e.kind()),
                                 e.SerializeAsString(), frame.wall_time_us(), e.mate()});
      });
    }
    resp.set_frames(resp.frames() + 1);
    return failure.ok();
  });
  if (read.ok()) read = failure;
  DEMOCAP_RETURN_IF_ERROR(m.db().Flush());
  DEMOCAP_RETURN_IF_ERROR(m.db().FinishSession(
      *new_id, read.ok() ? storage::SessionStatus::kEnded : storage::SessionStatus::kFailed,
      WallNowUs(), ""));
  if (!read.ok()) return read;
  resp.set_identical(identical);
  if (identical)
    SPDLOG_INFO("session {} re-simulated into {}: {} frames, identical", original->id(), *new_id,
                resp.frames());
  else
    SPDLOG_INFO("session {} re-simulated into {}: {} frames, first different at tick {}: {}",
                original->id(), *new_id, resp.frames(), resp.first_difference_tick(),
                resp.first_difference());
  return resp;
}

}  // namespace democap::core
