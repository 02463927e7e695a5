// The one place every RPC's caller is checked (issue 15 item 2): a gRPC
// AuthMetadataProcessor on the server's TLS credentials. For each call it
// finds the token in the `authorization: Bearer NAME.SECRET` metadata,
// verifies it against the tokens file (UNAUTHENTICATED when missing or
// wrong) and compares its role with the one the method needs
// (PERMISSION_DENIED naming that role); the token's name, role and sessions
// go into the call's AuthContext for the handlers (tracker scope, audit).
//
// gRPC runs processors only on secure credentials, so tokens need TLS: the
// server refuses --tokens without --tls-cert (a token sent in plaintext can
// be read off the wire).
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/security/auth_metadata_processor.h>

#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "server/common/status.h"
#include "server/rpc/auth/tokens.h"

namespace democap::rpc::auth {

// What a method needs, from least to most.
enum class Need {
  kNone,     // health checks
  kSession,  // tracker (its sessions), viewer, operator, admin: GetSession, Subscribe, assemblies
  kStream,   // tracker (its sessions), operator, admin: StreamHands
  kRead,     // viewer, operator, admin: the archive, session lists, workcells, reflection
  kOperate,  // operator, admin: create, end, export, plan, resimulate, compile, run
  kAdmin,    // admin: delete, audit, and any method this table does not know
};

// The need of a full method name ("/democap.v1.SessionService/EndSession").
Need NeedOf(std::string_view method);
bool Allows(Role role, Need need);
// "operator" for kOperate, "tracker or operator" for kStream, ...
std::string NeedName(Need need);

class TokenAuthorizer final : public grpc::AuthMetadataProcessor {
 public:
  explicit TokenAuthorizer(std::vector<TokenEntry> tokens)
      : tokens_(std::make_shared<const std::vector<TokenEntry>>(std::move(tokens))) {}
  // Replaces the tokens (the server's SIGHUP): every call checked after it
  // sees only these; the cache of verified tokens is emptied.
  void Replace(std::vector<TokenEntry> tokens);
  // Runs on gRPC's auth thread pool: PBKDF2 of a new token takes ~0.1 s, a
  // token seen before is found by its SHA-256 in a cache.
  bool IsBlocking() const override { return true; }
  grpc::Status Process(const InputMetadata& auth_metadata, grpc::AuthContext* context,
                       OutputMetadata* consumed_auth_metadata,
                       OutputMetadata* response_metadata) override;

  // For tests: the answer to a call of `method` presenting `token` ("" none).
  grpc::Status Check(std::string_view method, std::string_view token, grpc::AuthContext* context);

 private:
  std::optional<TokenEntry> Verify(std::string_view token);

  std::mutex mu_;
  std::shared_ptr<const std::vector<TokenEntry>> tokens_;  // guarded by mu_
  uint64_t generation_ = 0;                                // guarded by mu_; ++ on Replace
  std::unordered_map<std::string, TokenEntry> verified_;   // guarded by mu_; SHA-256 key
};

// AuthContext properties the authorizer sets.
inline constexpr char kTokenProperty[] = "democap-token";
inline constexpr char kRoleProperty[] = "democap-role";
inline constexpr char kSessionsProperty[] = "democap-sessions";

// Who called: the token's name, else a client certificate's common name,
// else "" (loopback without tokens).
std::string CallerName(const grpc::ServerContext& ctx);
// PERMISSION_DENIED when the caller is a tracker token not scoped to
// `session_id` (canonical decimal); OK for every other caller. A
// grpc::Status: democap::Status has no PERMISSION_DENIED, only this layer does.
grpc::Status CheckSessionScope(const grpc::ServerContext& ctx, std::string_view session_id);

}  // namespace democap::rpc::auth
