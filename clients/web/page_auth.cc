#include "clients/web/page_auth.h"

#include <cctype>

#include "server/common/input_text.h"

namespace democap::web::internal {
namespace {

using nlohmann::json;
namespace auth = rpc::auth;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

Reply Refuse(int status, const std::string& message) {
  return JsonReply(json{{"error", "token: " + message}, {"param", "token"}}, status);
}

}  // namespace

std::string TokenFromAuthorization(std::string_view header) {
  header = Trim(header);
  constexpr std::string_view kScheme = "bearer ";
  if (header.size() <= kScheme.size()) return "";
  for (size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(header[i])) != kScheme[i]) return "";
  return std::string(Trim(header.substr(kScheme.size())));
}

std::string TokenFromSubprotocols(std::string_view header, bool* offers_v1) {
  *offers_v1 = false;
  std::string token;
  while (!header.empty()) {
    const size_t comma = header.find(',');
    const std::string_view item = Trim(header.substr(0, comma));
    header = comma == std::string_view::npos ? std::string_view{} : header.substr(comma + 1);
    if (item == kSubprotocol) *offers_v1 = true;
    const std::string_view prefix = kBearerSubprotocolPrefix;
    if (item.size() > prefix.size() && item.substr(0, prefix.size()) == prefix)
      token = std::string(item.substr(prefix.size()));
  }
  return token;
}

void PageAuth::Replace(std::vector<auth::TokenEntry> tokens) {
  auto fresh = std::make_shared<const std::vector<auth::TokenEntry>>(std::move(tokens));
  std::lock_guard lock(mu_);
  tokens_ = std::move(fresh);
  ++generation_;
  verified_.clear();
}

std::optional<auth::TokenEntry> PageAuth::Verify(std::string_view token) {
  const std::string key = auth::Sha256(token);
  std::shared_ptr<const std::vector<auth::TokenEntry>> tokens;
  uint64_t generation = 0;
  {
    std::lock_guard lock(mu_);
    if (auto it = verified_.find(key); it != verified_.end()) return it->second;
    tokens = tokens_;
    generation = generation_;
  }
  const size_t dot = token.find('.');
  if (dot == std::string_view::npos) return std::nullopt;
  const std::string_view name = token.substr(0, dot), secret = token.substr(dot + 1);
  for (const auto& e : *tokens) {
    if (e.name != name) continue;
    if (!auth::VerifySecret(e, secret)) return std::nullopt;
    std::lock_guard lock(mu_);
    // Not cached when the tokens were replaced meanwhile (a removed token must not stay
    // valid); this check still used the list it started with.
    if (generation == generation_) {
      if (verified_.size() >= 4096) verified_.clear();  // bounded: a cache, not a store
      verified_.emplace(key, e);
    }
    return e;
  }
  return std::nullopt;
}

std::optional<Reply> PageAuth::Check(std::string_view token) {
  if (!enabled_) return std::nullopt;
  if (token.empty())
    return Refuse(401,
                  "none presented; this viewer needs a token of role viewer, operator or admin "
                  "(Authorization: Bearer NAME.SECRET)");
  const std::optional<auth::TokenEntry> e = Verify(token);
  if (!e) {
    const std::string_view name = token.substr(0, std::min(token.find('.'), token.size()));
    return Refuse(401, QuoteInput(name) + " is unknown or its secret is wrong");
  }
  if (e->role == auth::Role::kTracker)
    return Refuse(403, "the web viewer needs role viewer (or operator, admin); token '" + e->name +
                           "' is tracker");
  return std::nullopt;
}

}  // namespace democap::web::internal
