// ArchiveService.GetFrameArrays: a stored session's frames as the HDF5
// export's obs/ columns (server/export/obs_row.h), 1024 rows a message, so a
// client builds arrays from ~30 messages per 30,000 frames rather than
// parsing 30,000 Frames (docs/python.md: Python's frames()).
#include "server/export/hdf5_dataset.h"
#include "server/export/obs_row.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {

grpc::Status ArchiveServiceImpl::GetFrameArrays(
    grpc::ServerContext* ctx, const democap::v1::GetFrameArraysRequest* req,
    grpc::ServerWriter<democap::v1::FrameArrays>* writer) {
  grpc::Status refusal;
  auto slot = limits_->ArchiveRead(&refusal);
  if (!slot) return refusal;
  auto session = m_->Get(req->session_id());
  if (!session.ok()) return ToGrpc(session.status());
  if (req->from_tick() < 0 || req->to_tick() < 0)
    return ToGrpc(InvalidArgument("from_tick/to_tick: negative"));
  if (req->to_tick() != 0 && req->to_tick() < req->from_tick())
    return ToGrpc(InvalidArgument("to_tick: before from_tick"));
  democap::v1::Assembly no_parts;
  auto model = m_->catalog().Find(session->assembly());
  const exporter::ObsRowMaker maker(model.ok() ? (*model)->proto : no_parts);
  exporter::ObsColumns columns(maker.part_names().size());
  exporter::ObsRow row;
  democap::v1::Frame f;
  democap::v1::FrameArrays block;
  Status parse_error;
  bool client_gone = false;
  auto send = [&] {
    block.Clear();
    block.set_rows(columns.rows());
    for (const auto& name : maker.part_names()) block.add_part_names(name);
    for (auto& [key, bytes] : columns.Take()) (*block.mutable_columns())[key] = std::move(bytes);
    client_gone = ctx->IsCancelled() || !writer->Write(block);
    return !client_gone;
  };
  Status s = m_->db().ReadFrames(
      std::stoll(session->id()), req->from_tick(), req->to_tick() == 0 ? -1 : req->to_tick(),
      [&](const storage::FrameRecord& rec) {
        if (!f.ParseFromString(rec.data)) {
          parse_error =
              Internal("stored frame of tick " + std::to_string(rec.tick) + " does not parse");
          return false;
        }
        maker.Fill(f, &row);
        columns.Append(row);
        return columns.rows() < exporter::kBlockRows || send();
      });
  if (!s.ok()) return ToGrpc(s);
  if (!parse_error.ok()) return ToGrpc(parse_error);
  if (!client_gone && columns.rows() > 0) send();
  return grpc::Status::OK;
}

}  // namespace democap::rpc
