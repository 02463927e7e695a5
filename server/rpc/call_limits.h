// Caps on calls that hold server resources while they run (issue 15 item 4):
// viewers per live session (each one a queue fed by the tick), hand streams
// per peer (each one two handler threads), and archive reads at once
// (GetFrames, GetFrameArrays, ExportCsv, ExportHdf5: each one reads the
// database outside the writer and may hold a large result). Past a cap the
// call is RESOURCE_EXHAUSTED naming the cap, its value and its flag; the
// ones already running are not touched.
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <grpcpp/grpcpp.h>

namespace democap::rpc {

struct CallLimitsConfig {
  // 0: no cap. Defaults: a lab's wall of viewers, the synthetic load client's
  // 200 sessions from one host (tests/bench), two cores' worth of readers.
  int max_viewers_per_session = 32;  // --max-viewers-per-session
  int max_streams_per_peer = 256;    // --max-streams-per-peer
  int max_archive_reads = 4;         // --max-archive-reads
};

class CallLimits {
 public:
  // Released when destroyed (the call's end).
  class Slot {
   public:
    Slot(CallLimits* owner, std::string key) : owner_(owner), key_(std::move(key)) {}
    ~Slot();
    Slot(const Slot&) = delete;
    Slot& operator=(const Slot&) = delete;

   private:
    CallLimits* owner_;
    std::string key_;
  };

  explicit CallLimits(CallLimitsConfig config) : config_(config) {}

  // Each returns the slot, or nullptr with *refusal set to RESOURCE_EXHAUSTED.
  std::unique_ptr<Slot> Viewer(const std::string& session_id, grpc::Status* refusal);
  // The peer: the caller's token name when tokens are on, else its address
  // without the port (a new connection is not a new peer).
  std::unique_ptr<Slot> Stream(const grpc::ServerContext& ctx, grpc::Status* refusal);
  std::unique_ptr<Slot> ArchiveRead(grpc::Status* refusal);

  // For tests and logs: the count held under `key` ("viewer:ID",
  // "stream:PEER", "archive").
  int Held(const std::string& key);

 private:
  std::unique_ptr<Slot> Take(const std::string& key, int max, const std::string& what,
                             const char* flag, grpc::Status* refusal);
  void Release(const std::string& key);

  const CallLimitsConfig config_;
  std::mutex mu_;
  std::map<std::string, int> held_;  // guarded by mu_; no zero entries
};

// "ipv4:10.0.0.7:51234" -> "ipv4:10.0.0.7"; "ipv6:[::1]:5" -> "ipv6:[::1]".
std::string PeerHost(const std::string& peer);

}  // namespace democap::rpc
