#include "clients/web/web_bridge.h"

#include <grpcpp/grpcpp.h>
#include <pthread.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <fstream>
#include <list>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "clients/common/grpc_client.h"
#include "clients/web/bridge_api.h"
#include "clients/web/frame_json.h"
#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"

namespace democap::web {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using internal::Backend;
using internal::BadParam;
using internal::CheckParams;
using internal::Deadline;
using internal::JsonReply;
using internal::Params;
using internal::ParseInt;
using internal::ParseTarget;
using internal::Reply;
using nlohmann::json;
// Updates queued for one page before the oldest droppable one goes (a page
// that reads slowly loses old states, never slows the bridge: DESIGN.md).
constexpr size_t kMaxQueuedUpdates = 8;
constexpr auto kRetryDelay = std::chrono::milliseconds(500);
constexpr int kPreconditionRetries = 30;  // of 100 ms each

void NameThisThread(const char* name) { pthread_setname_np(pthread_self(), name); }

std::string ContentType(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

}  // namespace

namespace {

// One live page: a WebSocket fed from a Subscribe stream by its own thread.
// Lifetime: shared by the asynchronous socket operations and that thread (the
// Asio idiom); it ends when both are done.
class LiveSocket : public std::enable_shared_from_this<LiveSocket> {
 public:
  LiveSocket(tcp::socket socket, http::request<http::string_body> upgrade, std::string session,
             int decimation, Backend* backend)
      : ws_(std::move(socket)),
        upgrade_(std::move(upgrade)),
        session_(std::move(session)),
        decimation_(decimation),
        backend_(backend) {}

  // io thread: completes the handshake, then `on_open` spawns Run().
  template <typename OnOpen>
  void Accept(OnOpen on_open) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.async_accept(upgrade_, [self = shared_from_this(), on_open](beast::error_code ec) {
      if (ec) return;
      self->open_ = true;
      on_open(self);
      self->ReadLoop();
    });
  }

  // Any thread: ends Run() soon (cancels its gRPC call).
  void Stop() {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
    if (call_) call_->TryCancel();
    cv_.notify_all();
  }

  // The live thread's loop: resolve the session (the newest live one for
  // "latest"), send its assembly and the session, then relay Subscribe;
  // while the capture server is unreachable, say so and retry.
  void Run();

 private:
  void ReadLoop() {
    ws_.async_read(in_, [self = shared_from_this()](beast::error_code ec, size_t n) {
      if (ec) {
        self->open_ = false;
        self->Stop();
        return;
      }
      self->in_.consume(n);
      self->ReadLoop();
    });
  }

  // Any thread: queues a text message. `droppable` ones (updates without
  // events) may be dropped, oldest first, when the page falls behind.
  void Send(const json& msg, bool droppable) {
    net::post(ws_.get_executor(),
              [self = shared_from_this(), text = msg.dump(), droppable]() mutable {
                self->Enqueue(std::move(text), droppable);
              });
  }

  void Enqueue(std::string text, bool droppable) {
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

  void WriteNext() {
    writing_ = true;
    ws_.text(true);
    ws_.async_write(net::buffer(out_.front().text),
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

  bool Stopped() {
    std::lock_guard<std::mutex> lock(mu_);
    return stop_;
  }
  // Sleeps `d` or until Stop().
  bool WaitOrStop(std::chrono::milliseconds d) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, d, [&] { return stop_; });
  }
  void SetServerUp(bool up, const std::string& error) {
    if (server_up_known_ && server_up_ == up) return;
    server_up_known_ = true;
    server_up_ = up;
    Send(json{{"type", "server"},
              {"connected", up},
              {"capture_server", backend_->address()},
              {"error", error}},
         false);
  }
  void SendError(const std::string& param, const grpc::Status& st) {
    Send(json{{"type", "error"},
              {"param", param},
              {"grpc_code", client::GrpcCodeName(st.error_code())},
              {"error", client::DescribeStatus(st)}},
         false);
  }

  struct Outgoing {
    std::string text;
    bool droppable;
  };

  // io thread only.
  websocket::stream<beast::tcp_stream> ws_;
  http::request<http::string_body> upgrade_;
  beast::flat_buffer in_;
  std::deque<Outgoing> out_;
  bool writing_ = false;
  bool open_ = false;

  // Set at construction.
  const std::string session_;  // an id or "latest"
  const int decimation_;
  Backend* const backend_;

  // Live thread only.
  bool server_up_known_ = false, server_up_ = false;
  std::string assembly_sent_ = "\x01";

  std::atomic<int64_t> bridge_dropped_{0};
  std::mutex mu_;  // guards stop_, call_
  std::condition_variable cv_;
  bool stop_ = false;
  grpc::ClientContext* call_ = nullptr;  // the live thread's current Subscribe
};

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

}  // namespace

struct WebBridge::Impl {
  explicit Impl(const WebBridgeConfig& c) : config(c), backend(c.capture_server), acceptor(io) {}

  void AcceptLoop();
  void SpawnLive(std::shared_ptr<LiveSocket> socket);
  std::optional<Reply> StaticFile(const std::string& path);

  const WebBridgeConfig config;
  Backend backend;
  net::io_context io;  // sockets; run by io_thread
  tcp::acceptor acceptor;
  net::io_context rpc_io;  // blocking gRPC calls of HTTP requests; run by rpc_threads
  std::optional<net::executor_work_guard<net::io_context::executor_type>> rpc_work;
  std::thread io_thread;
  std::vector<std::thread> rpc_threads;
  int port = 0;

  struct LiveWorker {
    std::weak_ptr<LiveSocket> socket;
    std::thread thread;
    std::atomic<bool> done{false};
  };
  std::mutex live_mu;  // guards live, stopped
  std::list<LiveWorker> live;
  bool stopped = false;
};

namespace {

// One HTTP connection (keep-alive): static files from the web root, /api/
// requests answered on an rpc thread, /api/live upgraded to a LiveSocket.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(tcp::socket socket, WebBridge::Impl* bridge)
      : stream_(std::move(socket)), bridge_(bridge) {}
  void Start() { Read(); }

 private:
  void Read() {
    req_ = {};
    stream_.expires_after(std::chrono::seconds(60));
    http::async_read(stream_, buffer_, req_,
                     [self = shared_from_this()](beast::error_code ec, size_t) {
                       if (ec) {
                         beast::error_code ignored;
                         self->stream_.socket().shutdown(tcp::socket::shutdown_both, ignored);
                         return;
                       }
                       self->OnRequest();
                     });
  }

  void OnRequest();

  void Write(Reply r) {
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(r.status), req_.version());
    res->set(http::field::server, "democap-web");
    res->set(http::field::content_type, r.content_type);
    res->set(http::field::cache_control, "no-cache");
    res->keep_alive(req_.keep_alive());
    if (req_.method() != http::verb::head) res->body() = std::move(r.body);
    res->prepare_payload();
    http::async_write(stream_, *res,
                      [self = shared_from_this(), res](beast::error_code ec, size_t) {
                        if (ec || !res->keep_alive()) {
                          beast::error_code ignored;
                          self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
                          return;
                        }
                        self->Read();
                      });
  }

  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> req_;
  WebBridge::Impl* bridge_;
};

void HttpConnection::OnRequest() {
  std::string path;
  Params params;
  if (auto bad =
          ParseTarget(std::string_view(req_.target().data(), req_.target().size()), &path, &params))
    return Write(*bad);
  if (websocket::is_upgrade(req_)) {
    if (path != "/api/live")
      return Write(JsonReply(json{{"error", "no WebSocket at " + path + " (use /api/live)"}}, 404));
    if (auto bad = CheckParams(params, {"session", "decimation"}, {})) return Write(*bad);
    std::string session =
        params.count("session") && !params["session"].empty() ? params["session"] : "latest";
    int64_t decimation = 1;
    if (params.count("decimation") && !params["decimation"].empty()) {
      auto v = ParseInt(params["decimation"]);
      if (!v || *v < 1 || *v > 50)
        return Write(BadParam("decimation", "must be an integer in 1..50"));
      decimation = *v;
    }
    auto live = std::make_shared<LiveSocket>(stream_.release_socket(), std::move(req_), session,
                                             static_cast<int>(decimation), &bridge_->backend);
    WebBridge::Impl* bridge = bridge_;
    live->Accept([bridge](std::shared_ptr<LiveSocket> s) { bridge->SpawnLive(std::move(s)); });
    return;
  }
  if (req_.method() != http::verb::get && req_.method() != http::verb::head)
    return Write(JsonReply(json{{"error", "method: only GET and HEAD"}}, 405));
  if (path.rfind("/api/", 0) == 0) {
    net::post(bridge_->rpc_io, [self = shared_from_this(), path, params] {
      Reply r = self->bridge_->backend.Handle(path, params);
      net::post(self->stream_.get_executor(),
                [self, r = std::move(r)]() mutable { self->Write(std::move(r)); });
    });
    return;
  }
  if (auto file = bridge_->StaticFile(path)) return Write(std::move(*file));
  Write(Reply{404, "text/plain", "not found: " + path + "\n"});
}

}  // namespace

std::optional<Reply> WebBridge::Impl::StaticFile(const std::string& path) {
  std::string rel = path == "/" ? "index.html" : path.substr(1);
  for (char c : rel)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-' ||
          c == '/'))
      return std::nullopt;
  if (rel.find("..") != std::string::npos || rel.empty() || rel[0] == '/') return std::nullopt;
  const std::filesystem::path file = std::filesystem::path(config.web_root) / rel;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) return std::nullopt;
  std::ifstream in(file, std::ios::binary);
  std::ostringstream body;
  body << in.rdbuf();
  return Reply{200, ContentType(file), body.str()};
}

void WebBridge::Impl::AcceptLoop() {
  acceptor.async_accept(net::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) return;  // closed by Stop()
    std::make_shared<HttpConnection>(std::move(socket), this)->Start();
    AcceptLoop();
  });
}

void WebBridge::Impl::SpawnLive(std::shared_ptr<LiveSocket> socket) {
  std::lock_guard<std::mutex> lock(live_mu);
  for (auto it = live.begin(); it != live.end();) {
    if (it->done.load()) {
      it->thread.join();
      it = live.erase(it);
    } else {
      ++it;
    }
  }
  if (stopped) return;
  auto& w = live.emplace_back();
  w.socket = socket;
  w.thread = std::thread([socket = std::move(socket), done = &w.done] {
    NameThisThread("democap-web-live");
    socket->Run();
    done->store(true);
  });
}

WebBridge::WebBridge(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
WebBridge::~WebBridge() { Stop(); }

Result<std::unique_ptr<WebBridge>> WebBridge::Start(const WebBridgeConfig& config) {
  if (!std::filesystem::is_regular_file(std::filesystem::path(config.web_root) / "index.html"))
    return InvalidArgument("web root '" + config.web_root + "' has no index.html");
  const std::string host = config.host == "localhost" ? "127.0.0.1" : config.host;
  beast::error_code ec;
  const auto address = net::ip::make_address(host, ec);
  if (ec)
    return InvalidArgument("address '" + config.host +
                           "' is not a numeric IP address or localhost");
  if (config.port < 0 || config.port > 65535)
    return InvalidArgument("port " + std::to_string(config.port) + " outside 0..65535");
  auto impl = std::make_unique<Impl>(config);
  const tcp::endpoint ep(address, static_cast<unsigned short>(config.port));
  impl->acceptor.open(ep.protocol(), ec);
  if (!ec) impl->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl->acceptor.bind(ep, ec);
  if (!ec) impl->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec)
    return Unavailable("cannot listen on " + host + ":" + std::to_string(config.port) + ": " +
                       ec.message());
  impl->port = impl->acceptor.local_endpoint().port();
  impl->AcceptLoop();
  Impl* p = impl.get();
  impl->io_thread = std::thread([p] {
    NameThisThread("democap-web-io");
    p->io.run();
  });
  impl->rpc_work.emplace(impl->rpc_io.get_executor());
  for (int i = 0; i < 2; ++i)
    impl->rpc_threads.emplace_back([p] {
      NameThisThread("democap-web-rpc");
      p->rpc_io.run();
    });
  return std::unique_ptr<WebBridge>(new WebBridge(std::move(impl)));
}

int WebBridge::port() const { return impl_->port; }

std::string WebBridge::url() const {
  const std::string host = impl_->config.host == "localhost" ? "127.0.0.1" : impl_->config.host;
  const bool v6 = host.find(':') != std::string::npos;
  return "http://" + (v6 ? "[" + host + "]" : host) + ":" + std::to_string(impl_->port) + "/";
}

void WebBridge::Stop() {
  if (!impl_) return;
  {
    std::lock_guard<std::mutex> lock(impl_->live_mu);
    if (impl_->stopped) return;
    impl_->stopped = true;
    for (auto& w : impl_->live)
      if (auto s = w.socket.lock()) s->Stop();
  }
  net::post(impl_->io, [p = impl_.get()] {
    beast::error_code ignored;
    p->acceptor.close(ignored);
  });
  impl_->rpc_work.reset();
  impl_->rpc_io.stop();
  for (auto& t : impl_->rpc_threads) t.join();
  impl_->rpc_threads.clear();
  {
    // No new workers after `stopped`; join the running ones outside the lock
    // (a finishing worker never takes it).
    std::list<Impl::LiveWorker> workers;
    {
      std::lock_guard<std::mutex> lock(impl_->live_mu);
      workers.splice(workers.end(), impl_->live);
    }
    for (auto& w : workers) w.thread.join();
  }
  impl_->io.stop();
  if (impl_->io_thread.joinable()) impl_->io_thread.join();
}

std::vector<std::string> WebRootCandidates(const std::string& exe_path) {
  const auto dir = std::filesystem::path(exe_path).parent_path();
  return {(dir / ".." / "web" / "www").lexically_normal().string(),
          (dir / ".." / "share" / "democap" / "web").lexically_normal().string()};
}

}  // namespace democap::web
