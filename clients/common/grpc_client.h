// The client side of democap's gRPC: one way to open a channel to
// democap-server and one way to name a failed call's status, shared by the
// `democap` subcommands, the web viewer's bridge and the synthetic hands.
//
// All functions may be called from any thread.
#pragma once

#include <grpcpp/grpcpp.h>

#include <memory>
#include <string>

namespace democap::client {

// The largest message a client accepts: a page of frames or an assembly with
// its meshes (gRPC's default of 4 MiB is too small for them).
inline constexpr int kMaxReceiveMessageBytes = 64 << 20;

struct ChannelOptions {
  // Reconnect within about a second of the server coming back (200 ms to
  // 1 s backoff; gRPC's default grows to 120 s). For a client that outlives
  // server restarts, e.g. the web viewer's bridge.
  bool quick_reconnect = false;
  // TLS (docs/security.md): on when `tls_ca_pem` is set, trusting only that
  // CA; `tls_cert_pem` and `tls_key_pem` present a client certificate (a
  // server with --tls-client-ca). PEM text, not paths (LoadSecurity).
  std::string tls_ca_pem{}, tls_cert_pem{}, tls_key_pem{};
  // Sent with every call as `authorization: Bearer TOKEN` (needs TLS).
  std::string token{};
};

// Fills `options`' TLS and token fields from file paths (each may be
// empty). Returns "" on success, else the error naming the flag and file:
// an unreadable file, a key without a certificate, a token without a CA.
std::string LoadSecurity(const std::string& ca_path, const std::string& cert_path,
                         const std::string& key_path, const std::string& token,
                         ChannelOptions* options);

// Reads a PEM file for `flag` into `out`: "" on success, else the error
// naming the flag and file (unreadable, or no PEM block in it).
std::string ReadPemFile(const std::string& path, const char* flag, std::string* out);

// A channel to `address` (host:port): plaintext, or TLS with the token as
// call credentials. Connects lazily: a server that is down (or a TLS
// handshake that fails) shows as UNAVAILABLE on the first call, not here.
std::shared_ptr<grpc::Channel> OpenChannel(const std::string& address,
                                           const ChannelOptions& options = {});

// "INVALID_ARGUMENT" for grpc::StatusCode::INVALID_ARGUMENT; the number for
// a code outside gRPC's 0..16.
std::string GrpcCodeName(grpc::StatusCode code);

// "CODE: message", e.g. "NOT_FOUND: session 'x' not found".
std::string DescribeStatus(const grpc::Status& status);

}  // namespace democap::client
