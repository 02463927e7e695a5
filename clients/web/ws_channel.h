// A WebSocket over plain TCP or TLS behind one interface, so LiveSocket
// (one live page) is the same code for ws:// and wss://. Internal to
// clients/web; web_bridge.cc makes a WsChannelOf<tcp_stream> or
// WsChannelOf<ssl_stream<tcp_stream>> from the upgraded connection.
#pragma once

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <functional>
#include <string>

namespace democap::web::internal {

class WsChannel {
 public:
  using Request = boost::beast::http::request<boost::beast::http::string_body>;
  using Done = std::function<void(boost::beast::error_code, size_t)>;
  virtual ~WsChannel() = default;
  // Completes the handshake of `upgrade`, answering with `subprotocol`
  // unless it is empty.
  virtual void Accept(const Request& upgrade, const std::string& subprotocol,
                      std::function<void(boost::beast::error_code)> done) = 0;
  virtual void Read(boost::beast::flat_buffer& buffer, Done done) = 0;
  virtual void WriteText(boost::asio::const_buffer text, Done done) = 0;
  virtual boost::asio::any_io_executor executor() = 0;
};

template <typename Stream>
class WsChannelOf final : public WsChannel {
 public:
  explicit WsChannelOf(Stream stream) : ws_(std::move(stream)) {}
  void Accept(const Request& upgrade, const std::string& subprotocol,
              std::function<void(boost::beast::error_code)> done) override {
    namespace beast = boost::beast;
    ws_.set_option(beast::websocket::stream_base::timeout::suggested(beast::role_type::server));
    if (!subprotocol.empty())
      ws_.set_option(beast::websocket::stream_base::decorator(
          [subprotocol](beast::websocket::response_type& res) {
            res.set(beast::http::field::sec_websocket_protocol, subprotocol);
          }));
    ws_.async_accept(upgrade, std::move(done));
  }
  void Read(boost::beast::flat_buffer& buffer, Done done) override {
    ws_.async_read(buffer, std::move(done));
  }
  void WriteText(boost::asio::const_buffer text, Done done) override {
    ws_.text(true);
    ws_.async_write(text, std::move(done));
  }
  boost::asio::any_io_executor executor() override { return ws_.get_executor(); }

 private:
  boost::beast::websocket::stream<Stream> ws_;
};

}  // namespace democap::web::internal
