#include "clients/web/live_socket.h"

#include <utility>

#include "clients/common/grpc_client.h"
#include "clients/web/frame_json.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"

namespace democap::web::internal {
namespace {

namespace beast = boost::beast;
namespace net = boost::asio;
using nlohmann::json;

// Updates queued for one page before the oldest droppable one goes (a page
// that reads slowly loses old states, never slows the bridge: DESIGN.md).
constexpr size_t kMaxQueuedUpdates = 8;
constexpr auto kRetryDelay = std::chrono::milliseconds(500);
constexpr int kPreconditionRetries = 30;  // of 100 ms each

}  // namespace

LiveSocket::LiveSocket(std::unique_ptr<WsChannel> ws, Request upgrade, std::string subprotocol,
                       std::string session, int decimation, Backend* backend)
    : ws_(std::move(ws)),
      upgrade_(std::move(upgrade)),
      subprotocol_(std::move(subprotocol)),
      session_(std::move(session)),
      decimation_(decimation),
      backend_(backend) {}

void LiveSocket::Stop() {
  std::lock_guard<std::mutex> lock(mu_);
  stop_ = true;
  if (call_) call_->TryCancel();
  cv_.notify_all();
}

void LiveSocket::ReadLoop() {
  ws_->Read(in_, [self = shared_from_this()](beast::error_code ec, size_t n) {
    if (ec) {
      self->open_ = false;
      self->Stop();
      return;
    }
    self->in_.consume(n);
    self->ReadLoop();
  });
}

void LiveSocket::Send(const json& msg, bool droppable) {
  net::post(ws_->executor(), [self = shared_from_this(), text = msg.dump(), droppable]() mutable {
    self->Enqueue(std::move(text), droppable);
  });
}

void LiveSocket::Enqueue(std::string text, bool droppable) {
  if (!open_) return;
  if (droppable) {
    size_t queued = 0;
    for (const auto& m : out_) queued += m.droppable;
    if (queued >= kMaxQueuedUpdates) {
      // The front is being written when writing_; never touch it.
      for (auto it = out_.begin() + (writing_ ? 1 : 0); it != out_.end(); ++it)
        if (it->droppable) {
          out_.erase(it);
          bridge_dropped_.fetch_add(1);
          break;
        }
    }
  }
  out_.push_back(Outgoing{std::move(text), droppable});
  if (!writing_) WriteNext();
}

void LiveSocket::WriteNext() {
  writing_ = true;
  ws_->WriteText(net::buffer(out_.front().text),
                 [self = shared_from_this()](beast::error_code ec, size_t) {
                   self->out_.pop_front();
                   if (ec) {
                     self->open_ = false;
                     self->out_.clear();
                     self->writing_ = false;
                     self->Stop();
                     return;
                   }
                   if (self->out_.empty())
                     self->writing_ = false;
                   else
                     self->WriteNext();
                 });
}

bool LiveSocket::Stopped() {
  std::lock_guard<std::mutex> lock(mu_);
  return stop_;
}

bool LiveSocket::WaitOrStop(std::chrono::milliseconds d) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, d, [&] { return stop_; });
}

void LiveSocket::SetServerUp(bool up, const std::string& error) {
  if (server_up_known_ && server_up_ == up) return;
  server_up_known_ = true;
  server_up_ = up;
  Send(json{{"type", "server"},
            {"connected", up},
            {"capture_server", backend_->address()},
            {"error", error}},
       false);
}

void LiveSocket::SendError(const std::string& param, const grpc::Status& st) {
  Send(json{{"type", "error"},
            {"param", param},
            {"grpc_code", client::GrpcCodeName(st.error_code())},
            {"error", client::DescribeStatus(st)}},
       false);
}

void LiveSocket::Run() {
  const bool latest = session_ == "latest";
  bool waiting_sent = false;
  int precondition_retries = 0;
  while (!Stopped()) {
    std::string id = session_;
    if (latest) {
      democap::v1::ListSessionsRequest req;
      req.set_status(democap::v1::SESSION_STATUS_LIVE);
      req.set_page_size(1);
      democap::v1::ListSessionsResponse resp;
      grpc::ClientContext ctx;
      ctx.set_deadline(Deadline(std::chrono::seconds(2)));
      if (auto st = backend_->sessions().ListSessions(&ctx, req, &resp); !st.ok()) {
        SetServerUp(false, client::DescribeStatus(st));
        WaitOrStop(kRetryDelay);
        continue;
      }
      SetServerUp(true, "");
      if (resp.sessions().empty()) {
        if (!waiting_sent) Send(json{{"type", "waiting"}}, false);
        waiting_sent = true;
        WaitOrStop(kRetryDelay);
        continue;
      }
      id = resp.sessions(0).id();
    }
    waiting_sent = false;
    democap::v1::Session session;
    {
      democap::v1::GetSessionRequest req;
      req.set_id(id);
      grpc::ClientContext ctx;
      ctx.set_deadline(Deadline(std::chrono::seconds(2)));
      if (auto st = backend_->sessions().GetSession(&ctx, req, &session); !st.ok()) {
        if (st.error_code() == grpc::StatusCode::UNAVAILABLE ||
            st.error_code() == grpc::StatusCode::DEADLINE_EXCEEDED) {
          SetServerUp(false, client::DescribeStatus(st));
          WaitOrStop(kRetryDelay);
          continue;
        }
        SendError("session", st);
        if (!latest) break;
        WaitOrStop(kRetryDelay);
        continue;
      }
    }
    SetServerUp(true, "");
    if (session.status() != democap::v1::SESSION_STATUS_LIVE) {
      Send(json{{"type", "not_live"}, {"session", ProtoToJson(session)}}, false);
      if (!latest) break;
      WaitOrStop(kRetryDelay);
      continue;
    }
    if (session.assembly() != assembly_sent_) {
      democap::v1::Assembly assembly;
      if (!session.assembly().empty()) {
        democap::v1::GetAssemblyRequest req;
        req.set_name(session.assembly());
        grpc::ClientContext ctx;
        ctx.set_deadline(Deadline(std::chrono::seconds(10)));
        if (auto st = backend_->sessions().GetAssembly(&ctx, req, &assembly); !st.ok()) {
          SendError("assembly", st);
          WaitOrStop(kRetryDelay);
          continue;
        }
      }
      Send(json{{"type", "assembly"}, {"assembly", ProtoToJson(assembly)}}, false);
      assembly_sent_ = session.assembly();
    }
    Send(json{{"type", "session"}, {"session", ProtoToJson(session)}}, false);

    grpc::ClientContext ctx;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) break;
      call_ = &ctx;
    }
    democap::v1::SubscribeRequest req;
    req.set_session_id(id);
    req.set_decimation(decimation_);
    auto reader = backend_->viewer().Subscribe(&ctx, req);
    democap::v1::SceneUpdate u;
    bool got_update = false;
    while (reader->Read(&u)) {
      got_update = true;
      precondition_retries = 0;
      const bool droppable =
          u.frame().events_size() == 0 && u.session_status() != democap::v1::SESSION_STATUS_ENDED;
      Send(UpdateToJson(u, bridge_dropped_.load()), droppable);
    }
    const grpc::Status st = reader->Finish();
    {
      std::lock_guard<std::mutex> lock(mu_);
      call_ = nullptr;
    }
    if (Stopped()) break;
    if (st.ok()) {
      Send(json{{"type", "ended"}, {"session_id", id}}, false);
      if (!latest) break;
    } else if (st.error_code() == grpc::StatusCode::UNAVAILABLE) {
      SetServerUp(false, client::DescribeStatus(st));
    } else if (st.error_code() == grpc::StatusCode::FAILED_PRECONDITION && !got_update &&
               ++precondition_retries <= kPreconditionRetries) {
      // A session is stored as live a moment before it ticks, and stays so a
      // moment after its last tick: look again shortly, quietly.
      WaitOrStop(std::chrono::milliseconds(100));
      continue;
    } else {
      SendError("session", st);
    }
    WaitOrStop(kRetryDelay);
  }
}

}  // namespace democap::web::internal
