// The gRPC service implementations (internal to server/rpc). Each handler
// validates its request, calls into core/ or storage/, and converts the
// resulting democap::Status with ToGrpc(); nothing throws across a handler.
#pragma once

#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/audit.grpc.pb.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/core/session_manager.h"
#include "server/robot/workcell_loader.h"
#include "server/rpc/call_limits.h"

namespace democap::rpc {

class SessionServiceImpl final : public democap::v1::SessionService::Service {
 public:
  explicit SessionServiceImpl(core::SessionManager* m) : m_(m) {}
  grpc::Status CreateSession(grpc::ServerContext*, const democap::v1::CreateSessionRequest*,
                             democap::v1::Session*) override;
  grpc::Status GetSession(grpc::ServerContext*, const democap::v1::GetSessionRequest*,
                          democap::v1::Session*) override;
  grpc::Status ListSessions(grpc::ServerContext*, const democap::v1::ListSessionsRequest*,
                            democap::v1::ListSessionsResponse*) override;
  grpc::Status EndSession(grpc::ServerContext*, const democap::v1::EndSessionRequest*,
                          democap::v1::Session*) override;
  grpc::Status ListAssemblies(grpc::ServerContext*, const democap::v1::ListAssembliesRequest*,
                              democap::v1::ListAssembliesResponse*) override;
  grpc::Status GetAssembly(grpc::ServerContext*, const democap::v1::GetAssemblyRequest*,
                           democap::v1::Assembly*) override;
  // audit_service.cc: admin only (the authorizer), not a live session.
  grpc::Status DeleteSession(grpc::ServerContext*, const democap::v1::DeleteSessionRequest*,
                             democap::v1::DeleteSessionResponse*) override;
  grpc::Status SetHandMapping(grpc::ServerContext*, const democap::v1::SetHandMappingRequest*,
                              democap::v1::SetHandMappingResponse*) override;

 private:
  core::SessionManager* m_;
};

class TrackerServiceImpl final : public democap::v1::TrackerService::Service {
 public:
  TrackerServiceImpl(core::SessionManager* m, CallLimits* limits) : m_(m), limits_(limits) {}
  grpc::Status StreamHands(
      grpc::ServerContext*,
      grpc::ServerReaderWriter<democap::v1::HandAck, democap::v1::HandFrame>*) override;

 private:
  core::SessionManager* m_;
  CallLimits* limits_;  // call_limits.h
};

class ViewerServiceImpl final : public democap::v1::ViewerService::Service {
 public:
  ViewerServiceImpl(core::SessionManager* m, CallLimits* limits) : m_(m), limits_(limits) {}
  grpc::Status Subscribe(grpc::ServerContext*, const democap::v1::SubscribeRequest*,
                         grpc::ServerWriter<democap::v1::SceneUpdate>*) override;

 private:
  core::SessionManager* m_;
  CallLimits* limits_;  // call_limits.h
};

class ArchiveServiceImpl final : public democap::v1::ArchiveService::Service {
 public:
  ArchiveServiceImpl(core::SessionManager* m, CallLimits* limits) : m_(m), limits_(limits) {}
  grpc::Status GetFrames(grpc::ServerContext*, const democap::v1::GetFramesRequest*,
                         grpc::ServerWriter<democap::v1::Frame>*) override;
  grpc::Status GetEvents(grpc::ServerContext*, const democap::v1::GetEventsRequest*,
                         democap::v1::GetEventsResponse*) override;
  grpc::Status ExportCsv(grpc::ServerContext*, const democap::v1::ExportCsvRequest*,
                         grpc::ServerWriter<democap::v1::CsvChunk>*) override;
  grpc::Status ExtractPlan(grpc::ServerContext*, const democap::v1::ExtractPlanRequest*,
                           democap::v1::AssemblyPlan*) override;
  grpc::Status Resimulate(grpc::ServerContext*, const democap::v1::ResimulateRequest*,
                          democap::v1::ResimulateResponse*) override;
  // archive_hdf5.cc: NOT_FOUND / INVALID_ARGUMENT naming session_ids[i],
  // FAILED_PRECONDITION for a live session, INTERNAL naming libhdf5's cause.
  grpc::Status ExportHdf5(grpc::ServerContext*, const democap::v1::ExportHdf5Request*,
                          grpc::ServerWriter<democap::v1::Hdf5Chunk>*) override;
  // archive_arrays.cc: GetFrames' checks, frames as obs/ columns in 1024-row blocks.
  grpc::Status GetFrameArrays(grpc::ServerContext*, const democap::v1::GetFrameArraysRequest*,
                              grpc::ServerWriter<democap::v1::FrameArrays>*) override;
  // archive_query.cc: events across sessions; INVALID_ARGUMENT naming the field.
  grpc::Status QueryEvents(grpc::ServerContext*, const democap::v1::QueryEventsRequest*,
                           democap::v1::QueryEventsResponse*) override;

 private:
  core::SessionManager* m_;
  CallLimits* limits_;  // call_limits.h
};

// Workcells and robot programs (workcell_service.cc). `cells` is filled
// before serving and only read after.
class WorkcellServiceImpl final : public democap::v1::WorkcellService::Service {
 public:
  WorkcellServiceImpl(core::SessionManager* m, const robot::WorkcellCatalog* cells)
      : m_(m), cells_(cells) {}
  grpc::Status ListWorkcells(grpc::ServerContext*, const democap::v1::ListWorkcellsRequest*,
                             democap::v1::ListWorkcellsResponse*) override;
  grpc::Status GetWorkcell(grpc::ServerContext*, const democap::v1::GetWorkcellRequest*,
                           democap::v1::WorkcellInfo*) override;
  // NOT_FOUND: unknown session or workcell; FAILED_PRECONDITION: a live
  // session; the compile's errors with their codes.
  grpc::Status CompileRobotProgram(grpc::ServerContext*,
                                   const democap::v1::CompileRobotProgramRequest*,
                                   democap::v1::RobotProgram*) override;
  // CompileRobotProgram's errors, INVALID_ARGUMENT for bad run settings;
  // the run's report (robot_run.h).
  grpc::Status RunRobotProgram(grpc::ServerContext*, const democap::v1::RunRobotProgramRequest*,
                               democap::v1::RobotRunReport*) override;

 private:
  core::SessionManager* m_;
  const robot::WorkcellCatalog* cells_;
};

// The audit (audit_service.cc): lists what RecordAudit stored.
class AuditServiceImpl final : public democap::v1::AuditService::Service {
 public:
  explicit AuditServiceImpl(core::SessionManager* m) : m_(m) {}
  grpc::Status ListAudit(grpc::ServerContext*, const democap::v1::ListAuditRequest*,
                         democap::v1::ListAuditResponse*) override;

 private:
  core::SessionManager* m_;
};

// Stores who (auth::CallerName, peer) did `action` to `session_id` (not a
// canonical id: none). Called by the handlers after success; a failure to
// store is logged.
void RecordAudit(core::SessionManager* m, const grpc::ServerContext& ctx, const char* action,
                 std::string_view session_id, std::string detail = "");

}  // namespace democap::rpc
