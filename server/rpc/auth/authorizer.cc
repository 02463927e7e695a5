#include "server/rpc/auth/authorizer.h"

#include <spdlog/spdlog.h>

#include <map>

#include "server/common/input_text.h"

namespace democap::rpc::auth {
namespace {

// Every method of proto/democap/v1 and the health and reflection services.
// A method missing here needs admin: adding an RPC means adding its line.
const std::map<std::string_view, Need>& Table() {
  static const auto* table = new std::map<std::string_view, Need>{
      {"/democap.v1.SessionService/CreateSession", Need::kOperate},
      {"/democap.v1.SessionService/GetSession", Need::kSession},
      {"/democap.v1.SessionService/ListSessions", Need::kRead},
      {"/democap.v1.SessionService/EndSession", Need::kOperate},
      {"/democap.v1.SessionService/ListAssemblies", Need::kSession},
      {"/democap.v1.SessionService/GetAssembly", Need::kSession},
      {"/democap.v1.SessionService/DeleteSession", Need::kAdmin},
      {"/democap.v1.SessionService/SetHandMapping", Need::kOperate},
      {"/democap.v1.TrackerService/StreamHands", Need::kStream},
      {"/democap.v1.ViewerService/Subscribe", Need::kSession},
      {"/democap.v1.ArchiveService/GetFrames", Need::kRead},
      {"/democap.v1.ArchiveService/GetEvents", Need::kRead},
      {"/democap.v1.ArchiveService/GetFrameArrays", Need::kRead},
      {"/democap.v1.ArchiveService/QueryEvents", Need::kRead},
      {"/democap.v1.ArchiveService/ExportCsv", Need::kOperate},
      {"/democap.v1.ArchiveService/ExportHdf5", Need::kOperate},
      {"/democap.v1.ArchiveService/ExtractPlan", Need::kOperate},
      {"/democap.v1.ArchiveService/Resimulate", Need::kOperate},
      {"/democap.v1.WorkcellService/ListWorkcells", Need::kRead},
      {"/democap.v1.WorkcellService/GetWorkcell", Need::kRead},
      {"/democap.v1.WorkcellService/CompileRobotProgram", Need::kOperate},
      {"/democap.v1.WorkcellService/RunRobotProgram", Need::kOperate},
      {"/democap.v1.AuditService/ListAudit", Need::kAdmin},
      {"/grpc.health.v1.Health/Check", Need::kNone},
      {"/grpc.health.v1.Health/Watch", Need::kNone},
      {"/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo", Need::kRead},
  };
  return *table;
}

constexpr std::string_view kBearer = "Bearer ";

}  // namespace

Need NeedOf(std::string_view method) {
  auto it = Table().find(method);
  return it == Table().end() ? Need::kAdmin : it->second;
}

bool Allows(Role role, Need need) {
  switch (need) {
    case Need::kNone:
      return true;
    case Need::kSession:
      return true;
    case Need::kStream:
      return role != Role::kViewer;
    case Need::kRead:
      return role != Role::kTracker;
    case Need::kOperate:
      return role == Role::kOperator || role == Role::kAdmin;
    case Need::kAdmin:
      return role == Role::kAdmin;
  }
  return false;
}

std::string NeedName(Need need) {
  switch (need) {
    case Need::kNone:
      return "none";
    case Need::kSession:
      return "tracker or viewer";
    case Need::kStream:
      return "tracker or operator";
    case Need::kRead:
      return "viewer";
    case Need::kOperate:
      return "operator";
    case Need::kAdmin:
      return "admin";
  }
  return "?";
}

void TokenAuthorizer::Replace(std::vector<TokenEntry> tokens) {
  auto fresh = std::make_shared<const std::vector<TokenEntry>>(std::move(tokens));
  std::lock_guard lock(mu_);
  tokens_ = std::move(fresh);
  ++generation_;
  verified_.clear();
}

std::optional<TokenEntry> TokenAuthorizer::Verify(std::string_view token) {
  const std::string key = Sha256(token);
  std::shared_ptr<const std::vector<TokenEntry>> tokens;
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
    if (!VerifySecret(e, secret)) return std::nullopt;
    std::lock_guard lock(mu_);
    // Not cached when the tokens were replaced meanwhile (a removed token
    // must not stay valid); this call still used the list it started with.
    if (generation == generation_) {
      if (verified_.size() >= 4096) verified_.clear();  // bounded: a cache, not a store
      verified_.emplace(key, e);
    }
    return e;
  }
  return std::nullopt;
}

grpc::Status TokenAuthorizer::Check(std::string_view method, std::string_view token,
                                    grpc::AuthContext* context) {
  const Need need = NeedOf(method);
  if (need == Need::kNone) return grpc::Status::OK;
  const std::string m(method);
  if (token.empty())
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        m + ": no token (send metadata 'authorization: Bearer NAME.SECRET'; "
                            "democap --token or $DEMOCAP_TOKEN)");
  const std::optional<TokenEntry> e = Verify(token);
  if (!e) {
    const std::string_view name = token.substr(0, std::min(token.find('.'), token.size()));
    return grpc::Status(grpc::StatusCode::UNAUTHENTICATED,
                        m + ": token " + QuoteInput(name) + " is unknown or its secret is wrong");
  }
  if (!Allows(e->role, need))
    return grpc::Status(
        grpc::StatusCode::PERMISSION_DENIED,
        m + " needs role " + NeedName(need) + "; token '" + e->name + "' is " + RoleName(e->role));
  context->AddProperty(kTokenProperty, e->name);
  context->AddProperty(kRoleProperty, RoleName(e->role));
  std::string sessions;
  if (e->all_sessions) {
    sessions = "*";
  } else {
    // ",3,4,": a scope check looks for ",ID,".
    for (int64_t id : e->sessions) sessions += "," + std::to_string(id);
    sessions += ",";
  }
  context->AddProperty(kSessionsProperty, sessions);
  return grpc::Status::OK;
}

grpc::Status TokenAuthorizer::Process(const InputMetadata& md, grpc::AuthContext* context,
                                      OutputMetadata* consumed, OutputMetadata*) {
  auto path = md.find(":path");
  const std::string method =
      path == md.end() ? "" : std::string(path->second.data(), path->second.size());
  std::string_view token;
  if (auto it = md.find("authorization"); it != md.end()) {
    const std::string_view value(it->second.data(), it->second.size());
    token = value.rfind(kBearer, 0) == 0 ? value.substr(kBearer.size()) : value;
    consumed->emplace("authorization", std::string(value));
  }
  grpc::Status s = Check(method, token, context);
  if (!s.ok()) SPDLOG_INFO("refused {}: {}", method, s.error_message());
  return s;
}

namespace {

std::string Property(const grpc::ServerContext& ctx, const char* name) {
  auto auth = ctx.auth_context();
  if (!auth) return "";
  auto values = auth->FindPropertyValues(name);
  return values.empty() ? "" : std::string(values[0].data(), values[0].size());
}

}  // namespace

std::string CallerName(const grpc::ServerContext& ctx) {
  if (std::string name = Property(ctx, kTokenProperty); !name.empty()) return name;
  if (std::string cn = Property(ctx, "x509_common_name"); !cn.empty()) return "cert:" + cn;
  return "";
}

grpc::Status CheckSessionScope(const grpc::ServerContext& ctx, std::string_view session_id) {
  if (Property(ctx, kRoleProperty) != "tracker") return grpc::Status::OK;
  const std::string sessions = Property(ctx, kSessionsProperty);
  if (sessions == "*" || sessions.find("," + std::string(session_id) + ",") != std::string::npos)
    return grpc::Status::OK;
  return grpc::Status(
      grpc::StatusCode::PERMISSION_DENIED,
      "session " + QuoteInput(session_id) + ": tracker token '" + Property(ctx, kTokenProperty) +
          "' is not for this session (it has " +
          (sessions.size() < 2 ? std::string("none") : sessions.substr(1, sessions.size() - 2)) +
          ")");
}

}  // namespace democap::rpc::auth
