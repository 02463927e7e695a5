// The web viewer's bridge: a small HTTP + WebSocket server inside the
// `democap` client (`democap view --web`). It serves the page's static files
// and answers the page's JSON requests by calling the capture server's gRPC
// services, so democap-server itself stays gRPC-only. Routes and message
// format: docs/web-viewer.md.
//
// Threads: `democap-web-io` runs every socket (Boost.Beast, asynchronous);
// two `democap-web-rpc` threads run the blocking gRPC calls of HTTP requests;
// each open live page has one `democap-web-live` thread that holds its
// Subscribe stream and reconnects to the capture server when it comes back.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "clients/common/grpc_client.h"
#include "server/common/status.h"

namespace democap::web {

inline constexpr int kDefaultPort = 8087;

struct WebBridgeConfig {
  std::string host = "127.0.0.1";  // numeric IPv4/IPv6 address or "localhost"
  int port = kDefaultPort;         // 0: any free port (see WebBridge::port())
  std::string web_root;            // folder holding index.html and vendor/three/
  std::string capture_server;      // democap-server address, host:port
  // Towards the capture server: TLS and token (`democap --tls-ca ... --token`).
  client::ChannelOptions channel;
  // Serve HTTPS and WSS with this PEM certificate chain and key (both or
  // neither; `--web-cert`, `--web-key`). Empty: HTTP and WS.
  std::string tls_cert_pem, tls_key_pem;
  // A tokens file (server/rpc/auth/tokens.h): when set, every /api/ request
  // and /api/live needs a token of role viewer, operator or admin
  // (`--web-tokens`; page_auth.h says how the page presents it).
  std::string tokens_file;
};

class WebBridge {
 public:
  // Binds and starts serving. INVALID_ARGUMENT for a bad host, a web_root
  // without index.html, a certificate or key OpenSSL refuses, or a tokens
  // file that does not load; UNAVAILABLE when the address cannot be bound. The
  // capture server need not be up: the page is told and the bridge retries.
  static Result<std::unique_ptr<WebBridge>> Start(const WebBridgeConfig& config);
  ~WebBridge();  // Stop()
  WebBridge(const WebBridge&) = delete;
  WebBridge& operator=(const WebBridge&) = delete;

  int port() const;  // the bound port
  std::string url() const;

  // Reads `tokens_file` again (`democap view --web` on SIGHUP): checks after
  // it see only the file's tokens, a removed one is refused even if it was
  // verified before. The number of tokens now in force; FAILED_PRECONDITION
  // without a tokens file, INVALID_ARGUMENT (naming file:line) for a file
  // that does not load or has no tokens: then the tokens in force stay.
  Result<size_t> ReloadTokens();

  // Closes the listener and every socket, cancels the gRPC calls and joins
  // the threads. Idempotent; call from any thread but the bridge's own.
  void Stop();

  struct Impl;

 private:
  explicit WebBridge(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The folders where the assets are looked for, in order, for a `democap`
// binary at `exe_path`: the build tree's `<exe dir>/../web/www`
// (build/clients/cli/democap) and the installed `<exe dir>/../share/democap/web`.
std::vector<std::string> WebRootCandidates(const std::string& exe_path);

}  // namespace democap::web
