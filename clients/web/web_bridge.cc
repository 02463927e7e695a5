#include "clients/web/web_bridge.h"

#include <grpcpp/grpcpp.h>
#include <pthread.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <list>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>
#include <type_traits>

#include "clients/web/bridge_api.h"
#include "clients/web/live_socket.h"
#include "clients/web/page_auth.h"
#include "clients/web/ws_channel.h"

namespace democap::web {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using SslStream = beast::ssl_stream<beast::tcp_stream>;
using internal::Backend;
using internal::BadParam;
using internal::CheckParams;
using internal::JsonReply;
using internal::LiveSocket;
using internal::Params;
using internal::ParseInt;
using internal::ParseTarget;
using internal::Reply;
using internal::TokenFromAuthorization;
using internal::TokenFromSubprotocols;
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
  explicit Impl(const WebBridgeConfig& c)
      : config(c), backend(c.capture_server, c.channel), acceptor(io) {}

  void AcceptLoop();
  void SpawnLive(std::shared_ptr<LiveSocket> socket);
  std::optional<Reply> StaticFile(const std::string& path);

  const WebBridgeConfig config;
  Backend backend;
  std::unique_ptr<internal::PageAuth> auth;  // the page's token (none: open)
  std::optional<net::ssl::context> ssl;      // HTTPS/WSS when set
  net::io_context io;                        // sockets; run by io_thread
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

template <typename Stream>
constexpr bool kIsTls = !std::is_same_v<Stream, beast::tcp_stream>;

// One HTTP connection (keep-alive), over TCP or TLS: static files from the
// web root, /api/ requests answered on an rpc thread (after the page's
// token is checked), /api/live upgraded to a LiveSocket.
template <typename Stream>
class HttpConnection : public std::enable_shared_from_this<HttpConnection<Stream>> {
 public:
  HttpConnection(Stream stream, WebBridge::Impl* bridge)
      : stream_(std::move(stream)), bridge_(bridge) {}
  void Start() {
    if constexpr (kIsTls<Stream>) {
      beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(30));
      stream_.async_handshake(net::ssl::stream_base::server,
                              [self = this->shared_from_this()](beast::error_code ec) {
                                if (ec) return self->Close();  // not TLS, or no common cipher
                                self->Read();
                              });
    } else {
      Read();
    }
  }

 private:
  void Close() {
    beast::error_code ignored;
    beast::get_lowest_layer(stream_).socket().shutdown(tcp::socket::shutdown_both, ignored);
  }

  void Read() {
    req_ = {};
    beast::get_lowest_layer(stream_).expires_after(std::chrono::seconds(60));
    http::async_read(stream_, buffer_, req_,
                     [self = this->shared_from_this()](beast::error_code ec, size_t) {
                       if (ec) return self->Close();
                       self->OnRequest();
                     });
  }

  void OnRequest();
  void Upgrade(std::string session, int decimation, bool offers_v1);

  void Write(Reply r) {
    auto res = std::make_shared<http::response<http::string_body>>(
        static_cast<http::status>(r.status), req_.version());
    res->set(http::field::server, "democap-web");
    res->set(http::field::content_type, r.content_type);
    res->set(http::field::cache_control, "no-cache");
    if (r.status == 401) res->set(http::field::www_authenticate, "Bearer realm=\"democap\"");
    res->keep_alive(req_.keep_alive());
    if (req_.method() != http::verb::head) res->body() = std::move(r.body);
    res->prepare_payload();
    http::async_write(stream_, *res,
                      [self = this->shared_from_this(), res](beast::error_code ec, size_t) {
                        if (ec || !res->keep_alive()) {
                          beast::error_code ignored;
                          beast::get_lowest_layer(self->stream_)
                              .socket()
                              .shutdown(tcp::socket::shutdown_send, ignored);
                          return;
                        }
                        self->Read();
                      });
  }

  Stream stream_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> req_;
  WebBridge::Impl* bridge_;
};

template <typename Stream>
void HttpConnection<Stream>::OnRequest() {
  std::string path;
  Params params;
  if (auto bad =
          ParseTarget(std::string_view(req_.target().data(), req_.target().size()), &path, &params))
    return Write(*bad);
  const auto header = [this](http::field f) {
    auto v = req_[f];
    return std::string_view(v.data(), v.size());
  };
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
    bool offers_v1 = false;
    std::string token =
        TokenFromSubprotocols(header(http::field::sec_websocket_protocol), &offers_v1);
    if (!bridge_->auth->enabled()) return Upgrade(std::move(session), decimation, offers_v1);
    // The check may cost a PBKDF2: on an rpc thread, then back here.
    net::post(bridge_->rpc_io, [self = this->shared_from_this(), token = std::move(token),
                                session = std::move(session), decimation, offers_v1]() mutable {
      auto refusal = self->bridge_->auth->Check(token);
      net::post(self->stream_.get_executor(),
                [self, refusal = std::move(refusal), session = std::move(session), decimation,
                 offers_v1]() mutable {
                  if (refusal) return self->Write(std::move(*refusal));
                  self->Upgrade(std::move(session), static_cast<int>(decimation), offers_v1);
                });
    });
    return;
  }
  if (req_.method() != http::verb::get && req_.method() != http::verb::head)
    return Write(JsonReply(json{{"error", "method: only GET and HEAD"}}, 405));
  if (path.rfind("/api/", 0) == 0) {
    std::string token = TokenFromAuthorization(header(http::field::authorization));
    net::post(
        bridge_->rpc_io, [self = this->shared_from_this(), path, params, token = std::move(token)] {
          auto refusal = self->bridge_->auth->Check(token);
          Reply r = refusal ? std::move(*refusal) : self->bridge_->backend.Handle(path, params);
          net::post(self->stream_.get_executor(),
                    [self, r = std::move(r)]() mutable { self->Write(std::move(r)); });
        });
    return;
  }
  if (auto file = bridge_->StaticFile(path)) return Write(std::move(*file));
  Write(Reply{404, "text/plain", "not found: " + path + "\n"});
}

template <typename Stream>
void HttpConnection<Stream>::Upgrade(std::string session, int decimation, bool offers_v1) {
  // The WebSocket has its own timeouts (ws_channel.h).
  beast::get_lowest_layer(stream_).expires_never();
  auto live = std::make_shared<LiveSocket>(
      std::make_unique<internal::WsChannelOf<Stream>>(std::move(stream_)), std::move(req_),
      offers_v1 ? internal::kSubprotocol : "", std::move(session), decimation, &bridge_->backend);
  WebBridge::Impl* bridge = bridge_;
  live->Accept([bridge](std::shared_ptr<LiveSocket> s) { bridge->SpawnLive(std::move(s)); });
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
    if (ssl)
      std::make_shared<HttpConnection<SslStream>>(SslStream(std::move(socket), *ssl), this)
          ->Start();
    else
      std::make_shared<HttpConnection<beast::tcp_stream>>(beast::tcp_stream(std::move(socket)),
                                                          this)
          ->Start();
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
  if (config.tls_cert_pem.empty() != config.tls_key_pem.empty())
    return InvalidArgument("TLS needs both a certificate and its key");
  auto impl = std::make_unique<Impl>(config);
  if (!config.tokens_file.empty()) {
    auto tokens = rpc::auth::LoadTokens(config.tokens_file);
    if (!tokens.ok()) return InvalidArgument(tokens.status().message());
    impl->auth = std::make_unique<internal::PageAuth>(std::move(tokens).value());
  } else {
    impl->auth = std::make_unique<internal::PageAuth>();
  }
  if (!config.tls_cert_pem.empty()) {
    impl->ssl.emplace(net::ssl::context::tls_server);
    impl->ssl->set_options(net::ssl::context::default_workarounds | net::ssl::context::no_sslv2 |
                           net::ssl::context::no_sslv3 | net::ssl::context::no_tlsv1 |
                           net::ssl::context::no_tlsv1_1);
    impl->ssl->use_certificate_chain(net::buffer(config.tls_cert_pem), ec);
    if (ec) return InvalidArgument("TLS certificate: " + ec.message());
    impl->ssl->use_private_key(net::buffer(config.tls_key_pem), net::ssl::context::pem, ec);
    if (ec) return InvalidArgument("TLS key: " + ec.message());
  }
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

Result<size_t> WebBridge::ReloadTokens() {
  const std::string& file = impl_->config.tokens_file;
  if (file.empty()) return FailedPrecondition("no --web-tokens file: nothing to reload");
  auto tokens = rpc::auth::LoadTokens(file);
  if (!tokens.ok()) return InvalidArgument(tokens.status().message() + "; the old tokens stay");
  if (tokens->empty())
    return InvalidArgument("--web-tokens " + file + ": no tokens; the old ones stay");
  const size_t n = tokens->size();
  impl_->auth->Replace(std::move(tokens).value());
  return n;
}

int WebBridge::port() const { return impl_->port; }

std::string WebBridge::url() const {
  const std::string host = impl_->config.host == "localhost" ? "127.0.0.1" : impl_->config.host;
  const bool v6 = host.find(':') != std::string::npos;
  return std::string(impl_->ssl ? "https://" : "http://") + (v6 ? "[" + host + "]" : host) + ":" +
         std::to_string(impl_->port) + "/";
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
