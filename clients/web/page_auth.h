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

#include <cstdint>
#include <memory>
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
      : enabled_(true),
        tokens_(std::make_shared<const std::vector<rpc::auth::TokenEntry>>(std::move(tokens))) {}
  bool enabled() const { return enabled_; }

  // Replaces the tokens (`democap view --web` on SIGHUP, as the server's
  // TokenAuthorizer::Replace): every check after it sees only these, the
  // cache of verified tokens is emptied, so a removed token is refused even
  // if it was verified before. A PageAuth without tokens stays open.
  void Replace(std::vector<rpc::auth::TokenEntry> tokens);

  // nullopt when `token` may use the viewer; else 401 (none, unknown name,
  // wrong secret) or 403 (a tracker token), JSON naming the cause with
  // "param": "token". Blocking: a token not seen before costs one PBKDF2
  // (~0.1 s); call it on an rpc thread, not the io thread.
  std::optional<Reply> Check(std::string_view token);

 private:
  std::optional<rpc::auth::TokenEntry> Verify(std::string_view token);

  const bool enabled_ = false;
  std::mutex mu_;
  // Guarded by mu_; a check holds its own reference while it runs PBKDF2 outside the lock.
  std::shared_ptr<const std::vector<rpc::auth::TokenEntry>> tokens_ =
      std::make_shared<const std::vector<rpc::auth::TokenEntry>>();
  uint64_t generation_ = 0;  // guarded by mu_; ++ on Replace
  std::unordered_map<std::string, rpc::auth::TokenEntry> verified_;  // guarded by mu_; SHA-256 key
};

}  // namespace democap::web::internal
