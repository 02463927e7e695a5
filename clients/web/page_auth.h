// The web bridge's check of the page (issue 15 items 1-2): with a tokens
// file (`democap view --web --web-tokens FILE`, the server's format,
// server/rpc/auth/tokens.h) every /api/ request and the /api/live upgrade
// must present a token whose role may read the archive: viewer, operator or
// admin (the bridge only reads, so it asks what a viewer may do).
//
// How the page presents it (docs/web-viewer.md "Tokens"): `Authorization:
// Bearer NAME.SECRET` on fetch; on the WebSocket, whose headers a browser
// cannot set, as the subprotocol `democap.bearer.NAME.SECRET` offered beside
// `democap.v1` (the one the bridge answers with). Internal to clients/web.
#pragma once

#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "clients/web/bridge_api.h"
#include "server/rpc/auth/tokens.h"

namespace democap::web::internal {

inline constexpr char kSubprotocol[] = "democap.v1";
inline constexpr char kBearerSubprotocolPrefix[] = "democap.bearer.";

// "X" from "Bearer X" (case-insensitive scheme); "" otherwise.
std::string TokenFromAuthorization(std::string_view header);
// From a Sec-WebSocket-Protocol list ("democap.v1, democap.bearer.X"): the
// token X ("" if none) and whether `democap.v1` was offered.
std::string TokenFromSubprotocols(std::string_view header, bool* offers_v1);

class PageAuth {
 public:
  // No tokens: every request is allowed (a bridge on loopback, as before).
  PageAuth() = default;
  explicit PageAuth(std::vector<rpc::auth::TokenEntry> tokens)
      : enabled_(true), tokens_(std::move(tokens)) {}
  bool enabled() const { return enabled_; }

  // nullopt when `token` may use the viewer; else 401 (none, unknown name,
  // wrong secret) or 403 (a tracker token), JSON naming the cause with
  // "param": "token". Blocking: a token not seen before costs one PBKDF2
  // (~0.1 s); call it on an rpc thread, not the io thread.
  std::optional<Reply> Check(std::string_view token);

 private:
  const rpc::auth::TokenEntry* Verify(std::string_view token);

  bool enabled_ = false;
  const std::vector<rpc::auth::TokenEntry> tokens_{};
  std::mutex mu_;
  std::unordered_map<std::string, const rpc::auth::TokenEntry*> verified_;  // SHA-256 key
};

}  // namespace democap::web::internal
