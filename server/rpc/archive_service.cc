#include "server/analysis/assembly_plan.h"

#include <cmath>
#include <map>
#include <string>

#include "server/core/csv_export.h"
#include "server/core/resimulate.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"
#include "server/rpc/stored_plan.h"
#include "server/scene/assembly_model.h"

namespace democap::rpc {
namespace {

// The stored session, or NOT_FOUND / INVALID_ARGUMENT naming session_id.
Result<democap::v1::Session> StoredSession(core::SessionManager* m, const std::string& id) {
  return m->Get(id);
}

}  // namespace

grpc::Status ArchiveServiceImpl::GetFrames(grpc::ServerContext* ctx,
                                           const democap::v1::GetFramesRequest* req,
                                           grpc::ServerWriter<democap::v1::Frame>* writer) {
  grpc::Status refusal;
  auto slot = limits_->ArchiveRead(&refusal);
  if (!slot) return refusal;
  auto session = StoredSession(m_, req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  const int64_t sid = std::stoll(session->id());
  const bool by_time = req->from_time_us() != 0 || req->to_time_us() != 0;
  if (by_time && (req->from_tick() != 0 || req->to_tick() != 0))
    return ToGrpc(
        InvalidArgument("from_tick/to_tick and from_time_us/to_time_us: give one range, not both"));
  if (req->from_tick() < 0 || req->to_tick() < 0 || req->from_time_us() < 0 ||
      req->to_time_us() < 0)
    return ToGrpc(InvalidArgument(by_time ? "from_time_us/to_time_us: negative"
                                          : "from_tick/to_tick: negative"));
  if (req->to_tick() != 0 && req->to_tick() < req->from_tick())
    return ToGrpc(InvalidArgument("to_tick: before from_tick"));
  if (req->to_time_us() != 0 && req->to_time_us() < req->from_time_us())
    return ToGrpc(InvalidArgument("to_time_us: before from_time_us"));
  Status parse_error;
  auto emit = [&](const storage::FrameRecord& rec) {
    democap::v1::Frame f;
    if (!f.ParseFromString(rec.data)) {
      parse_error =
          Internal("stored frame of tick " + std::to_string(rec.tick) + " does not parse");
      return false;
    }
    return !ctx->IsCancelled() && writer->Write(f);
  };
  Status s = by_time ? m_->db().ReadFramesByTime(
                           sid, req->from_time_us(),
                           req->to_time_us() == 0 ? INT64_MAX : req->to_time_us(), emit)
                     : m_->db().ReadFrames(sid, req->from_tick(),
                                           req->to_tick() == 0 ? -1 : req->to_tick(), emit);
  if (!s.ok()) return ToGrpc(s);
  return ToGrpc(parse_error);
}

grpc::Status ArchiveServiceImpl::GetEvents(grpc::ServerContext*,
                                           const democap::v1::GetEventsRequest* req,
                                           democap::v1::GetEventsResponse* out) {
  auto session = StoredSession(m_, req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  std::vector<int32_t> kinds;
  for (int i = 0; i < req->kinds_size(); ++i) {
    if (!democap::v1::EventKind_IsValid(req->kinds(i)) || req->kinds(i) == 0)
      return ToGrpc(InvalidArgument("kinds[" + std::to_string(i) + "]: unknown event kind " +
                                    std::to_string(req->kinds(i))));
    kinds.push_back(req->kinds(i));
  }
  Status s =
      m_->db().ReadEvents(std::stoll(session->id()), kinds, [&](const storage::EventRecord& rec) {
        return out->add_events()->ParseFromString(rec.data);
      });
  return ToGrpc(s);
}

grpc::Status ArchiveServiceImpl::ExportCsv(grpc::ServerContext* ctx,
                                           const democap::v1::ExportCsvRequest* req,
                                           grpc::ServerWriter<democap::v1::CsvChunk>* writer) {
  grpc::Status refusal;
  auto slot = limits_->ArchiveRead(&refusal);
  if (!slot) return refusal;
  auto session = StoredSession(m_, req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  std::vector<std::string> parts;
  if (auto model = m_->catalog().Find(session->assembly()); model.ok())
    for (const auto& inst : (*model)->proto.instances()) parts.push_back(inst.name());
  core::CsvExporter csv(parts);
  democap::v1::CsvChunk chunk;
  chunk.set_data(csv.Header());
  constexpr size_t kChunkBytes = 64 * 1024;
  bool client_gone = false;
  Status s =
      m_->db().ReadFrames(std::stoll(session->id()), 0, -1, [&](const storage::FrameRecord& rec) {
        democap::v1::Frame f;
        if (!f.ParseFromString(rec.data)) return true;
        chunk.mutable_data()->append(csv.Row(f));
        chunk.set_rows(chunk.rows() + 1);
        if (chunk.data().size() >= kChunkBytes) {
          if (ctx->IsCancelled() || !writer->Write(chunk)) {
            client_gone = true;
            return false;
          }
          chunk.Clear();
        }
        return true;
      });
  if (!s.ok()) return ToGrpc(s);
  if (!client_gone && !chunk.data().empty()) writer->Write(chunk);
  if (!client_gone) RecordAudit(m_, *ctx, "export-csv", session->id());
  return grpc::Status::OK;
}

grpc::Status ArchiveServiceImpl::ExtractPlan(grpc::ServerContext* ctx,
                                             const democap::v1::ExtractPlanRequest* req,
                                             democap::v1::AssemblyPlan* out) {
  auto session = StoredSession(m_, req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  if (session->status() == democap::v1::SESSION_STATUS_LIVE)
    return ToGrpc(FailedPrecondition("session " + session->id() +
                                     " is live; end it before extracting its plan"));
  analysis::PlanOptions options;
  for (auto [v, name, lo, hi] :
       {std::tuple{req->cutoff_hz(), "cutoff_hz", 0.5, 24.9},
        std::tuple{req->max_key_spacing(), "max_key_spacing", 0.001, 1.0},
        std::tuple{req->min_key_spacing(), "min_key_spacing", 0.001, 1.0},
        std::tuple{req->fine_radius_m(), "fine_radius_m", 0.001, 1.0},
        std::tuple{req->straight_turn_deg(), "straight_turn_deg", 0.1, 90.0}})
    if (v != 0 && !(v >= lo && v <= hi))
      return ToGrpc(InvalidArgument(std::string(name) + ": " + std::to_string(v) + " outside [" +
                                    std::to_string(lo) + ", " + std::to_string(hi) +
                                    "] (0: default)"));
  if (req->cutoff_hz() > 0) options.cutoff_hz = req->cutoff_hz();
  if (req->max_key_spacing() > 0) options.keys.max_spacing_fraction = req->max_key_spacing();
  if (req->min_key_spacing() > 0) options.keys.min_spacing_fraction = req->min_key_spacing();
  if (req->straight_turn_deg() > 0)
    options.keys.straight_turn_rad = req->straight_turn_deg() * M_PI / 180;
  if (req->fine_radius_m() > 0) {
    options.segmentation.grasp_radius_m = req->fine_radius_m();
    options.segmentation.mate_radius_m = req->fine_radius_m();
  }
  options.include_samples = req->include_samples();
  auto plan = BuildStoredPlan(m_, req->session_id(), options, "extracting its plan",
                              req->allow_changed_assembly());
  if (!plan.ok()) return ToGrpc(plan.status());
  *out = std::move(plan->plan);
  RecordAudit(m_, *ctx, "plan", session->id());
  return grpc::Status::OK;
}

grpc::Status ArchiveServiceImpl::Resimulate(grpc::ServerContext* ctx,
                                            const democap::v1::ResimulateRequest* req,
                                            democap::v1::ResimulateResponse* out) {
  auto r = core::Resimulate(*m_, *req);
  if (!r.ok()) return ToGrpc(r.status());
  *out = std::move(r).value();
  RecordAudit(m_, *ctx, "resim", req->session_id(), "into session " + out->new_session_id());
  return grpc::Status::OK;
}

}  // namespace democap::rpc
