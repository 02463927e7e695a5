// democap-server as a library: the gRPC services over a SessionManager, the
// tick scheduler and the database. main() and the end-to-end tests both run
// this, so tests exercise the real server on loopback.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include <grpcpp/grpcpp.h>

#include "server/common/clock.h"
#include "server/common/status.h"
#include "server/core/catalog.h"
#include "server/core/session_manager.h"
#include "server/core/tick_scheduler.h"
#include "server/rpc/call_limits.h"
#include "storage/database.h"

namespace democap::robot {
class WorkcellCatalog;
}
namespace democap::rpc::auth {
class TokenAuthorizer;
}

namespace democap::rpc {

inline constexpr char kDefaultListen[] = "127.0.0.1:50551";
// The grpc.health.v1 service name whose status says whether the server can
// take one more physics session (TickCapacity.admits_physics): SERVING, or
// NOT_SERVING while it is at capacity (--max-sessions or --tick-budget).
// The whole server's status ("") stays SERVING until shutdown.
inline constexpr char kAdmissionHealthService[] = "democap.v1.Admission";

struct ServerConfig {
  std::string listen = kDefaultListen;  // "host:port"; port 0 picks a free one
  std::string db_path = "democap.db";
  std::string catalog_dir;    // assembly folders; empty: built-ins only
  std::string workcells_dir;  // workcell folders (server/robot/workcell_loader.h); empty: none
  int tick_threads = 2;
  // TLS (docs/security.md): PEM files; a client CA makes it mutual TLS
  // (clients must present a certificate it signed). Empty: plaintext.
  std::string tls_cert, tls_key, tls_client_ca;
  // Tokens file (server/rpc/auth/tokens.h); needs TLS. Empty: no tokens,
  // every caller may do everything (the loopback default).
  std::string tokens_file;
  // Listening off loopback needs TLS and tokens; without them it is refused
  // unless this is set (a lab that accepts anyone on its network).
  bool insecure_remote = false;
  // The gRPC health service (open to all: it tells only SERVING or not, for
  // the server "" and for kAdmissionHealthService) and
  // server reflection (role viewer when tokens are on). Reflection's
  // default: on without tokens (grpcurl on loopback, as before), off with.
  bool health = true;
  enum class Reflection { kAuto, kOn, kOff } reflection = Reflection::kAuto;
  core::SessionOptions session;
  CallLimitsConfig limits;  // viewers, streams, archive reads (call_limits.h)
  storage::DatabaseOptions storage;
  // Time of the ticks, timeouts and stored times; must outlive the server.
  Clock* clock = Clock::Real();
};

// The one place a democap::Status becomes a grpc::Status.
grpc::Status ToGrpc(const Status& status);

class CaptureServer {
 public:
  // Opens the database (marking sessions left live as interrupted), loads the
  // catalog, starts the tick threads and the gRPC server. Errors name the
  // cause (bad address, port in use, database).
  static Result<std::unique_ptr<CaptureServer>> Start(const ServerConfig& config);
  ~CaptureServer();  // Shutdown()s

  int port() const { return port_; }
  std::string address() const;
  // Ends live sessions as INTERRUPTED with every frame flushed, stops serving.
  // Idempotent; any thread.
  void Shutdown();
  void Wait();
  // Reads the tokens file again (SIGHUP): calls checked after it see only
  // its tokens. On an error (unreadable file, bad line, no tokens) the old
  // tokens stay. FAILED_PRECONDITION without --tokens.
  Status ReloadTokens();
  core::SessionManager& sessions() { return *manager_; }
  storage::Database& db() { return *db_; }

 private:
  CaptureServer() = default;
  struct Services;

  ServerConfig config_;
  std::unique_ptr<storage::Database> db_;
  std::unique_ptr<core::Catalog> catalog_;
  std::unique_ptr<robot::WorkcellCatalog> workcells_;
  std::unique_ptr<core::TickScheduler> scheduler_;
  std::unique_ptr<core::SessionManager> manager_;
  std::unique_ptr<Services> services_;
  std::shared_ptr<auth::TokenAuthorizer> authorizer_;  // with --tokens
  std::unique_ptr<grpc::Server> server_;
  int port_ = 0;
  std::mutex shutdown_mu_;
  bool shut_down_ = false;  // guarded by shutdown_mu_
  // Gives freed heap back to the system when sessions end, and keeps the
  // admission health status current (TrimLoop).
  void TrimLoop();
  void UpdateAdmissionHealth(const democap::v1::TickCapacity& capacity);
  std::atomic<int> admission_serving_{-1};  // the status last set: -1 none, 0, 1
  std::thread trimmer_;
  std::mutex trim_mu_;
  std::condition_variable trim_cv_;
  bool trim_stop_ = false;  // guarded by trim_mu_
};

}  // namespace democap::rpc
