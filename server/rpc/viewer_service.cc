#include "server/core/recommended_view.h"
#include "server/rpc/auth/authorizer.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {

grpc::Status ViewerServiceImpl::Subscribe(grpc::ServerContext* ctx,
                                          const democap::v1::SubscribeRequest* req,
                                          grpc::ServerWriter<democap::v1::SceneUpdate>* writer) {
  if (req->decimation() < 0 || req->decimation() > 50)
    return ToGrpc(
        InvalidArgument("decimation: " + std::to_string(req->decimation()) + " outside [0, 50]"));
  if (req->queue_size() < 0 || req->queue_size() > 1024)
    return ToGrpc(
        InvalidArgument("queue_size: " + std::to_string(req->queue_size()) + " outside [0, 1024]"));
  if (auto scope = auth::CheckSessionScope(*ctx, req->session_id()); !scope.ok()) return scope;
  auto session = m_->FindLive(req->session_id());
  if (!session.ok()) {
    if (session.status().code() == Code::kFailedPrecondition)
      return ToGrpc(FailedPrecondition(session.status().message() +
                                       "; stored frames are served by ArchiveService.GetFrames"));
    return ToGrpc(session.status());
  }
  grpc::Status refusal;
  auto slot = limits_->Viewer(req->session_id(), &refusal);
  if (!slot) return refusal;
  const int decimation = req->decimation() <= 1 ? 1 : req->decimation();
  auto queue = (*session)->Subscribe(req->queue_size() == 0 ? 16 : req->queue_size());
  int64_t dropped_total = 0, dropped_since = 0;
  std::vector<democap::v1::Event> carried;  // events of ticks skipped by decimation
  core::ViewEasing view;                    // this viewer's eased recommended view
  while (!ctx->IsCancelled()) {
    auto item = queue->Pop(std::chrono::milliseconds(200));
    if (!item) {
      if (queue->closed_and_empty()) break;
      continue;
    }
    dropped_total += item->dropped_before;
    dropped_since += item->dropped_before;
    const auto& frame = *item->frame;
    bool final_frame = false;
    for (const auto& e : frame.events())
      if (e.kind() == democap::v1::EVENT_KIND_SESSION_ENDED) final_frame = true;
    if (decimation > 1 && frame.tick() % decimation != 0 && !final_frame) {
      carried.insert(carried.end(), frame.events().begin(), frame.events().end());
      continue;
    }
    democap::v1::SceneUpdate update;
    *update.mutable_frame() = frame;
    if (democap::v1::RecommendedView v; core::UpdateView(frame, &view, &v))
      *update.mutable_view() = v;
    if (!carried.empty()) {
      google::protobuf::RepeatedPtrField<democap::v1::Event> merged;
      for (auto& e : carried) *merged.Add() = std::move(e);
      for (const auto& e : frame.events()) *merged.Add() = e;
      update.mutable_frame()->mutable_events()->Swap(&merged);
      carried.clear();
    }
    update.set_dropped_total(dropped_total);
    update.set_dropped_since_last(dropped_since);
    update.set_session_status(final_frame ? democap::v1::SESSION_STATUS_ENDED
                                          : democap::v1::SESSION_STATUS_LIVE);
    dropped_since = 0;
    if (!writer->Write(update)) break;
  }
  (*session)->Unsubscribe(queue);
  return grpc::Status::OK;
}

}  // namespace democap::rpc
