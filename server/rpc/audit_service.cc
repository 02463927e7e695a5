// The audit (issue 15 item 3): the record every successful create, end,
// export, plan, re-simulation, robot compile/run and delete leaves, the
// AuditService that lists it, and SessionService.DeleteSession.
#include <spdlog/spdlog.h>

#include "server/common/input_text.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {

void RecordAudit(core::SessionManager* m, const grpc::ServerContext& ctx, const char* action,
                 std::string_view session_id, std::string detail) {
  storage::AuditRecord r;
  r.principal = auth::CallerName(ctx);
  r.peer = ctx.peer();
  r.action = action;
  if (auto id = ParseSessionId(session_id, "session_id"); id.ok()) r.session = *id;
  r.detail = std::move(detail);
  // A read-only archive server (--read-only, a replica) cannot store it: the primary's servers
  // audit what is written; reads on a replica are not audited.
  if (m->db().read_only()) {
    SPDLOG_DEBUG("audit of {} {} by '{}' ({}) not stored: read-only", action, session_id,
                 r.principal, r.peer);
    return;
  }
  // The action is done: a failed audit write is logged, not the caller's error.
  if (Status s = m->db().AddAudit(r); !s.ok())
    SPDLOG_ERROR("audit of {} {} by '{}' ({}) not stored: {}", action, session_id, r.principal,
                 r.peer, s.ToString());
}

grpc::Status AuditServiceImpl::ListAudit(grpc::ServerContext*,
                                         const democap::v1::ListAuditRequest* req,
                                         democap::v1::ListAuditResponse* out) {
  int64_t session = 0;
  if (!req->session_id().empty()) {
    auto id = ParseSessionId(req->session_id(), "session_id");
    if (!id.ok()) return ToGrpc(id.status());
    session = *id;
  }
  if (req->limit() < 0 || req->limit() > 10000)
    return ToGrpc(
        InvalidArgument("limit: " + std::to_string(req->limit()) + " outside [0, 10000] (0: 100)"));
  if (req->before_id() < 0) return ToGrpc(InvalidArgument("before_id: negative"));
  auto rows = m_->db().ListAudit(session, req->limit() == 0 ? 100 : req->limit(), req->before_id());
  if (!rows.ok()) return ToGrpc(rows.status());
  for (const auto& r : *rows) {
    auto* e = out->add_entries();
    e->set_id(r.id);
    e->mutable_time()->set_seconds(r.time_us / 1'000'000);
    e->mutable_time()->set_nanos(static_cast<int32_t>(r.time_us % 1'000'000) * 1000);
    e->set_principal(r.principal);
    e->set_peer(r.peer);
    e->set_action(r.action);
    if (r.session != 0) e->set_session_id(std::to_string(r.session));
    e->set_detail(r.detail);
  }
  return grpc::Status::OK;
}

grpc::Status SessionServiceImpl::DeleteSession(grpc::ServerContext* ctx,
                                               const democap::v1::DeleteSessionRequest* req,
                                               democap::v1::DeleteSessionResponse* out) {
  auto id = ParseSessionId(req->id(), "id");
  if (!id.ok()) return ToGrpc(id.status());
  // A live session is the tick's: SessionManager's view first (the stored
  // status of a live one is 'live' too, checked again under the writer).
  if (auto live = m_->FindLive(req->id()); live.ok())
    return ToGrpc(FailedPrecondition("session " + req->id() + " is live; end it first"));
  auto r = m_->db().DeleteSession(*id, WallNowUs());
  if (!r.ok()) return ToGrpc(r.status());
  out->set_id(req->id());
  out->set_frames_deleted(r->frames);
  out->set_inputs_deleted(r->inputs);
  out->set_events_deleted(r->events);
  out->set_file_bytes_before(r->file_bytes_before);
  out->set_file_bytes_after(r->file_bytes_after);
  out->set_reclaim(r->reclaim);
  RecordAudit(m_, *ctx, "delete", req->id(),
              std::to_string(r->frames) + " frames; file " + std::to_string(r->file_bytes_before) +
                  " -> " + std::to_string(r->file_bytes_after) + " bytes (" + r->reclaim + ")");
  return grpc::Status::OK;
}

}  // namespace democap::rpc
