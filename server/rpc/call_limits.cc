#include "server/rpc/call_limits.h"

#include "server/rpc/auth/authorizer.h"

namespace democap::rpc {

CallLimits::Slot::~Slot() { owner_->Release(key_); }

std::string PeerHost(const std::string& peer) {
  const size_t colon = peer.rfind(':');
  const size_t scheme = peer.find(':');
  if (colon == std::string::npos || colon == scheme) return peer;  // "unix:/path"
  return peer.substr(0, colon);
}

std::unique_ptr<CallLimits::Slot> CallLimits::Take(const std::string& key, int max,
                                                   const std::string& what, const char* flag,
                                                   grpc::Status* refusal) {
  std::lock_guard lock(mu_);
  int& n = held_[key];
  if (max > 0 && n >= max) {
    if (n == 0) held_.erase(key);
    *refusal = grpc::Status(grpc::StatusCode::RESOURCE_EXHAUSTED,
                            what + ": " + std::to_string(n) + " already, the limit is " +
                                std::to_string(max) + " (democap-server " + flag + ")");
    return nullptr;
  }
  ++n;
  return std::make_unique<Slot>(this, key);
}

void CallLimits::Release(const std::string& key) {
  std::lock_guard lock(mu_);
  auto it = held_.find(key);
  if (it != held_.end() && --it->second <= 0) held_.erase(it);
}

int CallLimits::Held(const std::string& key) {
  std::lock_guard lock(mu_);
  auto it = held_.find(key);
  return it == held_.end() ? 0 : it->second;
}

std::unique_ptr<CallLimits::Slot> CallLimits::Viewer(const std::string& session_id,
                                                     grpc::Status* refusal) {
  return Take("viewer:" + session_id, config_.max_viewers_per_session,
              "viewers of session " + session_id, "--max-viewers-per-session", refusal);
}

std::unique_ptr<CallLimits::Slot> CallLimits::Stream(const grpc::ServerContext& ctx,
                                                     grpc::Status* refusal) {
  std::string peer = auth::CallerName(ctx);
  peer = peer.empty() ? PeerHost(ctx.peer()) : "caller '" + peer + "'";
  return Take("stream:" + peer, config_.max_streams_per_peer, "hand streams of " + peer,
              "--max-streams-per-peer", refusal);
}

std::unique_ptr<CallLimits::Slot> CallLimits::ArchiveRead(grpc::Status* refusal) {
  return Take("archive", config_.max_archive_reads,
              "archive reads at once (GetFrames, GetFrameArrays, ExportCsv, ExportHdf5)",
              "--max-archive-reads", refusal);
}

}  // namespace democap::rpc
