// ArchiveService.QueryEvents: events across sessions by kind, assembly and
// wall-time range, paged (storage's QueryEvents walks events_kind_time; no
// frame is read).
#include "server/common/input_text.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/services.h"

namespace democap::rpc {
namespace {

constexpr int kDefaultPage = 100, kMaxPage = 1000;

// google/protobuf/timestamp.proto's range (years 1 to 9999), as Unix microseconds.
Result<int64_t> ToUs(const google::protobuf::Timestamp& t, const char* field) {
  constexpr int64_t kMinSeconds = -62135596800, kMaxSeconds = 253402300799;
  if (t.seconds() < kMinSeconds || t.seconds() > kMaxSeconds)
    return InvalidArgument(std::string(field) + ".seconds: " + std::to_string(t.seconds()) +
                           " outside years 1 to 9999");
  if (t.nanos() < 0 || t.nanos() > 999'999'999)
    return InvalidArgument(std::string(field) + ".nanos: " + std::to_string(t.nanos()) +
                           " outside [0, 999999999]");
  return t.seconds() * 1'000'000 + t.nanos() / 1000;
}

}  // namespace

grpc::Status ArchiveServiceImpl::QueryEvents(grpc::ServerContext*,
                                             const democap::v1::QueryEventsRequest* req,
                                             democap::v1::QueryEventsResponse* out) {
  storage::EventQuery q;
  for (int i = 0; i < req->kinds_size(); ++i) {
    if (!democap::v1::EventKind_IsValid(req->kinds(i)) || req->kinds(i) == 0)
      return ToGrpc(InvalidArgument("kinds[" + std::to_string(i) + "]: unknown event kind " +
                                    std::to_string(req->kinds(i))));
    q.kinds.push_back(req->kinds(i));
  }
  if (Status t = CheckText(req->assembly(), "assembly"); !t.ok()) return ToGrpc(t);
  q.assembly = req->assembly();
  if (req->has_after()) {
    auto us = ToUs(req->after(), "after");
    if (!us.ok()) return ToGrpc(us.status());
    q.after_us = *us;
  }
  if (req->has_before()) {
    auto us = ToUs(req->before(), "before");
    if (!us.ok()) return ToGrpc(us.status());
    q.before_us = *us;
    if (req->has_after() && q.before_us <= q.after_us)
      return ToGrpc(InvalidArgument("before: not later than after (an empty range)"));
  }
  if (req->page_size() < 0 || req->page_size() > kMaxPage)
    return ToGrpc(InvalidArgument("page_size: " + std::to_string(req->page_size()) +
                                  " outside [0, " + std::to_string(kMaxPage) + "]"));
  q.limit = req->page_size() == 0 ? kDefaultPage : req->page_size();
  if (!req->page_token().empty()) {
    auto after = core::SessionManager::ParseId(req->page_token(), "page_token");
    if (!after.ok()) return ToGrpc(after.status());
    q.after_id = *after;
  }
  int64_t last_id = 0;
  Status parse;
  Status s = m_->db().QueryEvents(q, [&](const storage::QueriedEvent& e) {
    auto* hit = out->add_events();
    if (!hit->mutable_event()->ParseFromString(e.event.data)) {
      parse = Internal("stored event " + std::to_string(e.id) + " of session " +
                       std::to_string(e.event.session_id) + " does not parse");
      return false;
    }
    hit->set_session_id(std::to_string(e.event.session_id));
    hit->mutable_time()->set_seconds(e.event.time_us / 1'000'000);
    hit->mutable_time()->set_nanos(static_cast<int32_t>(e.event.time_us % 1'000'000) * 1000);
    last_id = e.id;
    return true;
  });
  if (!s.ok()) return ToGrpc(s);
  if (!parse.ok()) return ToGrpc(parse);
  if (out->events_size() == q.limit) out->set_next_page_token(std::to_string(last_id));
  return grpc::Status::OK;
}

}  // namespace democap::rpc
