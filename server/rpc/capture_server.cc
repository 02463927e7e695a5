#include "server/rpc/capture_server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <spdlog/spdlog.h>

#include "server/robot/workcell_loader.h"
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

}  // namespace

grpc::Status ToGrpc(const Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(ToGrpcCode(status.code()), status.message());
}

struct CaptureServer::Services {
  Services(core::SessionManager* m, const robot::WorkcellCatalog* cells)
      : session(m), tracker(m), viewer(m), archive(m), workcell(m, cells) {}
  SessionServiceImpl session;
  TrackerServiceImpl tracker;
  ViewerServiceImpl viewer;
  ArchiveServiceImpl archive;
  WorkcellServiceImpl workcell;
};

Result<std::unique_ptr<CaptureServer>> CaptureServer::Start(const ServerConfig& config) {
  if (!IsLoopback(config.listen) && !config.insecure_remote)
    return FailedPrecondition(
        "--listen " + config.listen +
        ": listening off loopback needs TLS and tokens, which this build does "
        "not have; pass --insecure-remote to accept plaintext, unauthenticated "
        "connections from the network");
  std::unique_ptr<CaptureServer> s(new CaptureServer());
  s->config_ = config;
  auto db = storage::Database::Open(config.db_path, config.storage);
  if (!db.ok()) return db.status();
  s->db_ = std::move(db).value();
  if (int n = s->db_->interrupted_on_open())
    SPDLOG_WARN("{} session(s) left live by an earlier run are now 'interrupted'", n);
  auto catalog = scene::LoadCatalog(config.catalog_dir);
  if (!catalog.ok()) return catalog.status();
  s->catalog_ = std::move(catalog).value();
  for (const auto& model : s->catalog_->All()) {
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
  s->services_ = std::make_unique<Services>(s->manager_.get(), s->workcells_.get());

  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  builder.AddListeningPort(config.listen, grpc::InsecureServerCredentials(), &s->port_);
  builder.SetMaxReceiveMessageSize(1 << 20);
  builder.RegisterService(&s->services_->session);
  builder.RegisterService(&s->services_->tracker);
  builder.RegisterService(&s->services_->viewer);
  builder.RegisterService(&s->services_->archive);
  builder.RegisterService(&s->services_->workcell);
  s->server_ = builder.BuildAndStart();
  if (!s->server_ || s->port_ == 0)
    return Unavailable("--listen " + config.listen +
                       ": cannot listen there (address in use or invalid)");
  if (auto* health = s->server_->GetHealthCheckService()) health->SetServingStatus(true);
  SPDLOG_INFO("democap-server listening on {} (database {}, {} tick threads)", s->address(),
              config.db_path, config.tick_threads);
  return s;
}

std::string CaptureServer::address() const {
  auto colon = config_.listen.rfind(':');
  return config_.listen.substr(0, colon) + ":" + std::to_string(port_);
}

void CaptureServer::Shutdown() {
  std::lock_guard lock(shutdown_mu_);
  if (shut_down_) return;
  shut_down_ = true;
  if (auto* health = server_->GetHealthCheckService()) health->SetServingStatus(false);
  manager_->Shutdown();
  server_->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(2));
  scheduler_->Stop();
  if (Status st = db_->Flush(); !st.ok()) SPDLOG_ERROR("final flush failed: {}", st.ToString());
  SPDLOG_INFO("democap-server stopped");
}

void CaptureServer::Wait() { server_->Wait(); }

CaptureServer::~CaptureServer() {
  if (server_) Shutdown();
}

}  // namespace democap::rpc
