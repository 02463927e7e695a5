#include "clients/web/web_bridge.h"

#include <grpcpp/grpcpp.h>
#include <pthread.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <list>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "clients/web/bridge_api.h"
#include "clients/web/live_socket.h"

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
using internal::JsonReply;
using internal::LiveSocket;
using internal::Params;
using internal::ParseInt;
using internal::ParseTarget;
using internal::Reply;
using nlohmann::json;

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
