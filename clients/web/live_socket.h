// One live page of the web viewer: a WebSocket (/api/live) fed from the
// capture server's Subscribe stream by its own `democap-web-live` thread,
// which resolves the session, sends its assembly and the session, relays the
// updates and reconnects while the capture server is away. Message format:
// docs/web-viewer.md. Internal to clients/web (web_bridge.cc makes them).
#pragma once

#include <grpcpp/grpcpp.h>

#include <atomic>
#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

#include "clients/web/bridge_api.h"
#include "clients/web/ws_channel.h"

namespace democap::web::internal {

// Lifetime: shared by the asynchronous socket operations and the live
// thread (the Asio idiom); it ends when both are done.
class LiveSocket : public std::enable_shared_from_this<LiveSocket> {
 public:
  using Tcp = boost::asio::ip::tcp;
  using Request = boost::beast::http::request<boost::beast::http::string_body>;

  // `session`: an id or "latest" (the newest live session, followed from
  // one to the next); every `decimation`-th tick is relayed.
  // `ws`: the upgraded connection (plain or TLS); `subprotocol`: the one
  // to answer with ("" none).
  LiveSocket(std::unique_ptr<WsChannel> ws, Request upgrade, std::string subprotocol,
             std::string session, int decimation, Backend* backend);

  // io thread: completes the handshake, then `on_open(self)` spawns Run().
  template <typename OnOpen>
  void Accept(OnOpen on_open) {
    ws_->Accept(upgrade_, subprotocol_,
                [self = shared_from_this(), on_open](boost::beast::error_code ec) {
                  if (ec) return;
                  self->open_ = true;
                  on_open(self);
                  self->ReadLoop();
                });
  }

  // Any thread: ends Run() soon (cancels its gRPC call).
  void Stop();

  // The live thread's loop: resolve the session (the newest live one for
  // "latest"), send its assembly and the session, then relay Subscribe;
  // while the capture server is unreachable, say so and retry.
  void Run();

 private:
  struct Outgoing {
    std::string text;
    bool droppable;
  };

  void ReadLoop();
  // Any thread: queues a text message. `droppable` ones (updates without
  // events) may be dropped, oldest first, when the page falls behind.
  void Send(const nlohmann::json& msg, bool droppable);
  void Enqueue(std::string text, bool droppable);  // io thread
  void WriteNext();                                // io thread
  bool Stopped();
  // Sleeps `d` or until Stop(); true when stopped.
  bool WaitOrStop(std::chrono::milliseconds d);
  void SetServerUp(bool up, const std::string& error);
  void SendError(const std::string& param, const grpc::Status& st);

  // io thread only.
  std::unique_ptr<WsChannel> ws_;
  Request upgrade_;
  const std::string subprotocol_;
  boost::beast::flat_buffer in_;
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

}  // namespace democap::web::internal
