#include "server/rpc/capture_server.h"

#include <grpcpp/ext/health_check_service_server_builder_option.h>
#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <malloc.h>
#include <pthread.h>
#include <spdlog/spdlog.h>

#include <fstream>
#include <sstream>

#include "server/robot/workcell_loader.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/services.h"
#include "server/scene/assembly_loader.h"

namespace democap::rpc {
namespace {

grpc::StatusCode ToGrpcCode(Code c) {
  switch (c) {
    case Code::kOk:
      return grpc::StatusCode::OK;
    case Code::kInvalidArgument:
      return grpc::StatusCode::INVALID_ARGUMENT;
    case Code::kNotFound:
      return grpc::StatusCode::NOT_FOUND;
    case Code::kAlreadyExists:
      return grpc::StatusCode::ALREADY_EXISTS;
    case Code::kFailedPrecondition:
      return grpc::StatusCode::FAILED_PRECONDITION;
    case Code::kResourceExhausted:
      return grpc::StatusCode::RESOURCE_EXHAUSTED;
    case Code::kUnavailable:
      return grpc::StatusCode::UNAVAILABLE;
    case Code::kIoError:
    case Code::kInternal:
      return grpc::StatusCode::INTERNAL;
  }
  return grpc::StatusCode::UNKNOWN;
}

bool IsLoopback(const std::string& listen) {
  for (const char* prefix : {"127.", "localhost:", "[::1]:", "unix:"})
    if (listen.rfind(prefix, 0) == 0) return true;
  return false;
}

// Drops the reflection plugin that InitProtoReflectionServerBuilderPlugin
// registers for every builder of the process.
class NoReflection final : public grpc::ServerBuilderOption {
 public:
  void UpdateArguments(grpc::ChannelArguments*) override {}
  void UpdatePlugins(std::vector<std::unique_ptr<grpc::ServerBuilderPlugin>>* plugins) override {
    std::erase_if(*plugins, [](const auto& p) { return p->name() == "proto_server_reflection"; });
  }
};

Result<std::string> ReadPem(const std::string& path, const char* flag) {
  std::ifstream in(path);
  if (!in) return NotFound(std::string(flag) + " " + path + ": cannot be read");
  std::stringstream text;
  text << in.rdbuf();
  if (text.str().find("-----BEGIN ") == std::string::npos)
    return InvalidArgument(std::string(flag) + " " + path + ": not a PEM file");
  return text.str();
}

// The listening port's credentials: plaintext, or TLS (mutual with a client
// CA) carrying the token authorizer. Refuses what would expose the server:
// tokens without TLS, off loopback without both unless insecure_remote.
Result<std::shared_ptr<grpc::ServerCredentials>> MakeCredentials(
    const ServerConfig& config, std::shared_ptr<auth::TokenAuthorizer>* authorizer) {
  const bool tls = !config.tls_cert.empty() || !config.tls_key.empty();
  if (tls && (config.tls_cert.empty() || config.tls_key.empty()))
    return InvalidArgument("--tls-cert and --tls-key: give both or neither");
  if (!tls && !config.tls_client_ca.empty())
    return InvalidArgument("--tls-client-ca needs --tls-cert and --tls-key");
  if (!tls && !config.tokens_file.empty())
    return FailedPrecondition(
        "--tokens needs --tls-cert and --tls-key: a token sent in "
        "plaintext can be read off the wire");
  if (!IsLoopback(config.listen)) {
    if (!config.insecure_remote && (!tls || config.tokens_file.empty()))
      return FailedPrecondition(
          "--listen " + config.listen +
          ": listening off loopback needs TLS and tokens (--tls-cert, --tls-key, --tokens; "
          "docs/security.md); pass --insecure-remote to accept anyone on the network");
    if (config.insecure_remote && (!tls || config.tokens_file.empty()))
      SPDLOG_WARN(
          "*** --insecure-remote: listening on {} {}: anyone who reaches the port may "
          "create, end, read and re-simulate every session ***",
          config.listen, tls ? "with TLS but no tokens" : "in plaintext without tokens");
  }
  if (!tls) return grpc::InsecureServerCredentials();
  grpc::SslServerCredentialsOptions options(
      config.tls_client_ca.empty() ? GRPC_SSL_DONT_REQUEST_CLIENT_CERTIFICATE
                                   : GRPC_SSL_REQUEST_AND_REQUIRE_CLIENT_CERTIFICATE_AND_VERIFY);
  auto cert = ReadPem(config.tls_cert, "--tls-cert");
  if (!cert.ok()) return cert.status();
  auto key = ReadPem(config.tls_key, "--tls-key");
  if (!key.ok()) return key.status();
  options.pem_key_cert_pairs.push_back({*key, *cert});
  if (!config.tls_client_ca.empty()) {
    auto ca = ReadPem(config.tls_client_ca, "--tls-client-ca");
    if (!ca.ok()) return ca.status();
    options.pem_root_certs = *ca;
  }
  auto creds = grpc::SslServerCredentials(options);
  if (!config.tokens_file.empty()) {
    auto tokens = auth::LoadTokens(config.tokens_file);
    if (!tokens.ok()) return tokens.status();
    if (tokens->empty())
      return InvalidArgument("--tokens " + config.tokens_file +
                             ": no tokens (democap-server token add NAME --role R)");
    SPDLOG_INFO("tokens: {} from {}", tokens->size(), config.tokens_file);
    *authorizer = std::make_shared<auth::TokenAuthorizer>(std::move(*tokens));
    creds->SetAuthMetadataProcessor(*authorizer);
  }
  return creds;
}

}  // namespace

grpc::Status ToGrpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(ToGrpcCode(status.code()), status.message());
}

struct CaptureServer::Services {
  Services(core::SessionManager* m, const robot::WorkcellCatalog* cells, CallLimitsConfig caps)
      : limits(caps),
        session(m),
        tracker(m, &limits),
        viewer(m, &limits),
        archive(m, &limits),
        workcell(m, cells),
        audit(m) {}
  CallLimits limits;
  SessionServiceImpl session;
  TrackerServiceImpl tracker;
  ViewerServiceImpl viewer;
  ArchiveServiceImpl archive;
  WorkcellServiceImpl workcell;
  AuditServiceImpl audit;
};

Result<std::unique_ptr<CaptureServer>> CaptureServer::Start(const ServerConfig& config) {
  std::shared_ptr<auth::TokenAuthorizer> authorizer;
  auto credentials = MakeCredentials(config, &authorizer);
  if (!credentials.ok()) return credentials.status();
  std::unique_ptr<CaptureServer> s(new CaptureServer());
  s->authorizer_ = std::move(authorizer);
  s->config_ = config;
  auto db = storage::Database::Open(config.db_path, config.storage);
  if (!db.ok()) return db.status();
  s->db_ = std::move(db).value();
  if (int n = s->db_->interrupted_on_open())
    SPDLOG_WARN("{} session(s) left live by an earlier run are now 'interrupted'", n);
  auto catalog = scene::LoadCatalog(config.catalog_dir);
  if (!catalog.ok()) return catalog.status();
  s->catalog_ = std::move(catalog).value();
  // A read-only archive server (--read-only) writes nothing: its catalog stays in memory only.
  for (const auto& model : s->catalog_->All()) {
    if (s->db_->read_only()) break;
    if (Status st = s->db_->UpsertAssembly(model->name, model->proto.SerializeAsString(),
                                           model->proto.content_hash());
        !st.ok())
      return st;
  }
  auto workcells = robot::LoadWorkcells(config.workcells_dir);
  if (!workcells.ok()) return workcells.status();
  s->workcells_ = std::move(workcells).value();
  s->scheduler_ = std::make_unique<core::TickScheduler>(config.tick_threads, config.clock);
  core::SessionOptions session = config.session;
  session.tick_threads = config.tick_threads;
  s->manager_ = std::make_unique<core::SessionManager>(s->db_.get(), s->catalog_.get(),
                                                       s->scheduler_.get(), session, config.clock);
  s->services_ = std::make_unique<Services>(s->manager_.get(), s->workcells_.get(), config.limits);

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  if (!config.health)
    builder.SetOption(std::make_unique<grpc::HealthCheckServiceServerBuilderOption>(nullptr));
  const bool reflection =
      config.reflection == ServerConfig::Reflection::kOn ||
      (config.reflection == ServerConfig::Reflection::kAuto && config.tokens_file.empty());
  if (!reflection) builder.SetOption(std::make_unique<NoReflection>());
  builder.AddListeningPort(config.listen, *credentials, &s->port_);
  builder.SetMaxReceiveMessageSize(1 << 20);
  builder.RegisterService(&s->services_->session);
  builder.RegisterService(&s->services_->tracker);
  builder.RegisterService(&s->services_->viewer);
  builder.RegisterService(&s->services_->archive);
  builder.RegisterService(&s->services_->workcell);
  builder.RegisterService(&s->services_->audit);
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0)
    return Unavailable("--listen " + config.listen +
                       ": cannot listen there (address in use or invalid)");
  if (auto* health = s->server_->GetHealthCheckService()) health->SetServingStatus(true);
  s->UpdateAdmissionHealth(s->manager_->Capacity());
  SPDLOG_INFO("democap-server listening on {} (database {}{}, {} tick threads)", s->address(),
              s->db_->path(), s->db_->read_only() ? ", read-only" : "", config.tick_threads);
  s->trimmer_ = std::thread([p = s.get()] { p->TrimLoop(); });
  return s;
}

// glibc keeps what the sessions' threads freed in its arenas (one per
// thread, up to 8 per core) instead of giving it back: 200 hands-only
// sessions left ~270 MB resident after they ended (docs/security.md
// "Memory"). When the live sessions fall, malloc_trim(0) returns the free
// pages of every arena. Checked once a second, on this thread: never on a
// tick, and not on each EndSession of a burst.
// The same thread sets the admission health status (UpdateAdmissionHealth)
// every kHealthPeriod.
void CaptureServer::TrimLoop() {
  pthread_setname_np(pthread_self(), "democap-trim");
  constexpr auto kHealthPeriod = std::chrono::milliseconds(500);
  constexpr int kTrimEvery = 2;  // health periods: once a second
  int64_t last_live = 0;
  std::unique_lock lock(trim_mu_);
  for (int round = 1; !trim_cv_.wait_for(lock, kHealthPeriod, [this] { return trim_stop_; });
       ++round) {
    lock.unlock();
    const democap::v1::TickCapacity capacity = manager_->Capacity();
    UpdateAdmissionHealth(capacity);
    if (round % kTrimEvery == 0) {
      const int64_t live = capacity.live_sessions();
      if (live < last_live) {
        const auto t0 = std::chrono::steady_clock::now();
        malloc_trim(0);
        SPDLOG_INFO("live sessions {} -> {}: malloc_trim in {} us", last_live, live,
                    std::chrono::duration_cast<std::chrono::microseconds>(
                        std::chrono::steady_clock::now() - t0)
                        .count());
      }
      last_live = live;
    }
    lock.lock();
  }
}

// grpc.health.v1 service kAdmissionHealthService: SERVING while one more
// physics session fits (TickCapacity.admits_physics), NOT_SERVING while the
// server is at capacity. Logged when it changes.
void CaptureServer::UpdateAdmissionHealth(const democap::v1::TickCapacity& c) {
  grpc::HealthCheckServiceInterface* health = server_->GetHealthCheckService();
  if (!health) return;
  const int serving = c.admits_physics() ? 1 : 0;
  if (serving == admission_serving_.exchange(serving)) return;
  health->SetServingStatus(kAdmissionHealthService, serving == 1);
  SPDLOG_INFO(
      "admission health {}: {} live of {} max, {:.2f} ms used + {:.2f} ms for a physics session "
      "of the {:.2f} ms budget",
      serving ? "SERVING" : "NOT_SERVING", c.live_sessions(), c.max_sessions(), c.used_ms(),
      c.physics_next_ms(), c.budget_ms());
}

std::string CaptureServer::address() const {
  auto colon = config_.listen.rfind(':');
  return config_.listen.substr(0, colon) + ":" + std::to_string(port_);
}

void CaptureServer::Shutdown() {
  std::lock_guard lock(shutdown_mu_);
  if (shut_down_) return;
  shut_down_ = true;
  {
    std::lock_guard trim_lock(trim_mu_);
    trim_stop_ = true;
  }
  trim_cv_.notify_all();
  if (trimmer_.joinable()) trimmer_.join();
  if (auto* health = server_->GetHealthCheckService()) health->SetServingStatus(false);
  manager_->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  scheduler_->Stop();
  if (Status st = db_->Flush(); !st.ok()) SPDLOG_ERROR("final flush failed: {}", st.ToString());
  SPDLOG_INFO("democap-server stopped");
}

void CaptureServer::Wait() { server_->Wait(); }

Status CaptureServer::ReloadTokens() {
  if (!authorizer_) return FailedPrecondition("no --tokens file: nothing to reload");
  auto tokens = auth::LoadTokens(config_.tokens_file);
  if (!tokens.ok()) return tokens.status();
  if (tokens->empty())
    return InvalidArgument("--tokens " + config_.tokens_file + ": no tokens; the old ones stay");
  SPDLOG_INFO("tokens reloaded: {} from {}", tokens->size(), config_.tokens_file);
  authorizer_->Replace(std::move(tokens).value());
  return Status::Ok();
}

CaptureServer::~CaptureServer() {
  if (server_) Shutdown();
  // The authorizer's last Process() ran on one of gRPC's auth threads, ordered before this by
  // the server's Shutdown inside gRPC, where ThreadSanitizer cannot see it (Debian's gRPC is
  // not instrumented: 25 reports in security_test, docs/security.md "ThreadSanitizer").
  // Emptying it under its lock makes that order visible; no call is checked after Shutdown.
  if (authorizer_) authorizer_->Replace({});
}

}  // namespace democap::rpc
