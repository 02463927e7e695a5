#include <thread>

#include "server/common/clock.h"
#include "server/common/input_text.h"
#include "server/core/hand_validation.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {

// One handler thread reads samples; a second one writes the acks the ticks
// produce, so a tracker never waits for an ack to send its next sample.
grpc::Status TrackerServiceImpl::StreamHands(
    grpc::ServerContext* ctx,
    grpc::ServerReaderWriter<democap::v1::HandAck, democap::v1::HandFrame>* stream) {
  std::string session_id;
  const auto& md = ctx->client_metadata();
  if (auto it = md.find("democap-session"); it != md.end())
    session_id.assign(it->second.data(), it->second.size());
  democap::v1::HandFrame msg;
  if (!stream->Read(&msg)) return grpc::Status::OK;  // empty stream
  if (session_id.empty()) session_id = msg.session_id();
  if (session_id.empty())
    return ToGrpc(InvalidArgument(
        "session_id: required on the first HandFrame (or as call metadata 'democap-session')"));
  // A tracker token streams only into its sessions (server/rpc/auth/).
  if (auto scope = auth::CheckSessionScope(*ctx, session_id); !scope.ok()) return scope;
  auto session = m_->FindLive(session_id);
  if (!session.ok()) return ToGrpc(session.status());
  grpc::Status refusal;
  auto slot = limits_->Stream(*ctx, &refusal);
  if (!slot) return refusal;
  auto acks = std::make_shared<core::AckQueue>();
  auto stream_id = (*session)->AttachTracker(acks, ctx->peer());
  if (!stream_id.ok()) return ToGrpc(stream_id.status());

  std::thread writer([&] {
    bool client_gone = false;
    while (!acks->closed_and_empty()) {
      auto ack = acks->Pop(std::chrono::milliseconds(100));
      if (ack && !client_gone) client_gone = !stream->Write(*ack);
    }
  });

  // A sample that is invalid by itself, or out of order in this stream, is
  // RESULT_REJECTED with the reason and the stream goes on (hand.proto);
  // what concerns the stream as a whole ends it with the status.
  Status end;
  bool first = true;
  uint64_t last_sequence = 0;
  int64_t last_capture_us = 0;
  const auto reject = [&](uint64_t sequence, const std::string& reason) {
    democap::v1::HandAck ack;
    ack.set_sequence(sequence);
    ack.set_result(democap::v1::HandAck::RESULT_REJECTED);
    ack.set_reason(reason);
    acks->Push(std::move(ack));
  };
  do {
    const int64_t received = (*session)->clock().SteadyUs();
    const uint64_t sequence = msg.sequence();
    const std::string where = " (HandFrame sequence " + std::to_string(msg.sequence()) + ")";
    if (!msg.session_id().empty() && msg.session_id() != session_id) {
      end = InvalidArgument("session_id: " + QuoteInput(msg.session_id()) +
                            " differs from the stream's session '" + session_id + "'" + where);
      break;
    }
    if (Status v = core::ValidateHandFrame(msg); !v.ok()) {
      reject(sequence, v.message() + where);
    } else if (!first && sequence <= last_sequence) {
      reject(sequence, "sequence: " + std::to_string(sequence) +
                           " does not increase (the stream's last accepted is " +
                           std::to_string(last_sequence) + ")");
    } else if (msg.capture_time_us() < 0 || (!first && msg.capture_time_us() < last_capture_us)) {
      reject(sequence,
             "capture_time_us: " + std::to_string(msg.capture_time_us()) +
                 (msg.capture_time_us() < 0 ? " is negative"
                                            : " goes back (the stream's last accepted is " +
                                                  std::to_string(last_capture_us) + ")") +
                 where);
    } else {
      const int64_t capture_us = msg.capture_time_us();
      Status s = (*session)->Submit(*stream_id, std::move(msg), received);
      if (s.code() == Code::kResourceExhausted) {
        reject(sequence, s.message());
      } else if (!s.ok()) {
        end = s;
        break;
      } else {
        first = false;
        last_sequence = sequence;
        last_capture_us = capture_us;
      }
    }
    msg.Clear();
  } while (stream->Read(&msg));

  (*session)->DetachTracker(*stream_id);
  writer.join();
  return ToGrpc(end);
}

}  // namespace democap::rpc
