#include "clients/web/bridge_api.h"

#include <charconv>
#include <ctime>
#include <sstream>

#include "clients/common/grpc_client.h"
#include "clients/web/frame_json.h"

namespace democap::web::internal {

using nlohmann::json;

// Invalid UTF-8 (a parameter the page percent-encoded as %FF, quoted in an
// error) becomes U+FFFD: json's default is to throw, which ended the bridge.
Reply JsonReply(const json& j, int status) {
  return Reply{status, "application/json", j.dump(-1, ' ', false, json::error_handler_t::replace)};
}

// A bad request: the message names the parameter.
Reply BadParam(const std::string& param, const std::string& message) {
  return JsonReply(json{{"error", param + ": " + message}, {"param", param}}, 400);
}

Reply RpcError(const std::string& param, const grpc::Status& st) {
  int status = 502;
  switch (st.error_code()) {
    case grpc::StatusCode::NOT_FOUND:
      status = 404;
      break;
    case grpc::StatusCode::INVALID_ARGUMENT:
    case grpc::StatusCode::OUT_OF_RANGE:
      status = 400;
      break;
    case grpc::StatusCode::FAILED_PRECONDITION:
      status = 409;
      break;
    case grpc::StatusCode::UNAVAILABLE:
    case grpc::StatusCode::DEADLINE_EXCEEDED:
      status = 503;
      break;
    default:
      break;
  }
  json body{{"error", (param.empty() ? "" : param + ": ") + client::DescribeStatus(st)},
            {"grpc_code", client::GrpcCodeName(st.error_code())}};
  if (!param.empty()) body["param"] = param;
  return JsonReply(body, status);
}

namespace {

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decoding ('+' is a space in a query). False for a broken escape.
bool UrlDecode(std::string_view in, bool query, std::string* out) {
  out->clear();
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] == '%') {
      if (i + 2 >= in.size()) return false;
      const int hi = HexValue(in[i + 1]), lo = HexValue(in[i + 2]);
      if (hi < 0 || lo < 0) return false;
      out->push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (query && in[i] == '+') {
      out->push_back(' ');
    } else {
      out->push_back(in[i]);
    }
  }
  return true;
}

}  // namespace

// Splits a request target into its decoded path and query parameters. An
// error Reply for a malformed target or a parameter given twice.
std::optional<Reply> ParseTarget(std::string_view target, std::string* path, Params* params) {
  const size_t q = target.find('?');
  if (!UrlDecode(target.substr(0, q), false, path))
    return JsonReply(json{{"error", "path: bad percent-escape"}}, 400);
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view rest = target.substr(q + 1);
  while (!rest.empty()) {
    const size_t amp = rest.find('&');
    std::string_view item = rest.substr(0, amp);
    rest = amp == std::string_view::npos ? std::string_view{} : rest.substr(amp + 1);
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    std::string key, value;
    if (!UrlDecode(item.substr(0, eq), true, &key) ||
        (eq != std::string_view::npos && !UrlDecode(item.substr(eq + 1), true, &value)))
      return BadParam(std::string(item.substr(0, eq)), "bad percent-escape");
    if (params->count(key)) return BadParam(key, "given more than once");
    (*params)[key] = value;
  }
  return std::nullopt;
}

std::optional<Reply> CheckParams(const Params& params, const std::set<std::string>& allowed,
                                 const std::set<std::string>& required) {
  for (const auto& [k, v] : params)
    if (!allowed.count(k)) {
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      return BadParam(
          k, "unknown parameter (this path takes: " + (list.empty() ? "none" : list) + ")");
    }
  for (const auto& r : required)
    if (!params.count(r) || params.at(r).empty()) return BadParam(r, "required");
  return std::nullopt;
}

std::optional<int64_t> ParseInt(const std::string& s) {
  int64_t v = 0;
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

namespace {

// YYYY-MM-DD or YYYY-MM-DDTHH:MM:SS (UTC), as `democap session list`.
std::optional<int64_t> ParseDateSeconds(const std::string& v) {
  std::tm tm{};
  const char* end = strptime(v.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (!end || *end) {
    tm = {};
    end = strptime(v.c_str(), "%Y-%m-%d", &tm);
  }
  if (!end || *end) return std::nullopt;
  return static_cast<int64_t>(timegm(&tm));
}

}  // namespace

std::chrono::system_clock::time_point Deadline(std::chrono::milliseconds ms) {
  return std::chrono::system_clock::now() + ms;
}

Reply Backend::Handle(const std::string& path, const Params& params) {
  if (path == "/api/config") {
    if (auto bad = CheckParams(params, {}, {})) return *bad;
    return JsonReply(json{{"capture_server", address_},
                          {"frame_format", 1},
                          {"max_frames_per_request", kMaxFramesPerRequest}});
  }
  if (path == "/api/sessions") return Sessions(params);
  if (path == "/api/session") return Session(params);
  if (path == "/api/assembly") return Assembly(params);
  if (path == "/api/events") return Events(params);
  if (path == "/api/frames") return Frames(params);
  if (path == "/api/workcell") return Workcell(params);
  if (path == "/api/robot_program") return RobotProgram(params);
  return JsonReply(json{{"error", "no such API path: " + path}}, 404);
}

Reply Backend::Sessions(const Params& params) {
  if (auto bad =
          CheckParams(params, {"status", "assembly", "operator", "since", "until", "limit"}, {}))
    return *bad;
  democap::v1::ListSessionsRequest req;
  if (auto it = params.find("status"); it != params.end() && !it->second.empty()) {
    std::string name = "SESSION_STATUS_" + it->second;
    for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    democap::v1::SessionStatus st;
    if (!democap::v1::SessionStatus_Parse(name, &st) ||
        st == democap::v1::SESSION_STATUS_UNSPECIFIED)
      return BadParam("status",
                      "'" + it->second + "' is not one of live, ended, interrupted, failed");
    req.set_status(st);
  }
  if (auto it = params.find("assembly"); it != params.end()) req.set_assembly(it->second);
  if (auto it = params.find("operator"); it != params.end()) req.set_operator_(it->second);
  for (const char* name : {"since", "until"}) {
    auto it = params.find(name);
    if (it == params.end() || it->second.empty()) continue;
    auto s = ParseDateSeconds(it->second);
    if (!s)
      return BadParam(name, "'" + it->second + "' is not a date (YYYY-MM-DD[THH:MM:SS], UTC)");
    (std::string(name) == "since" ? req.mutable_created_after() : req.mutable_created_before())
        ->set_seconds(*s);
  }
  int64_t limit = 50;
  if (auto it = params.find("limit"); it != params.end() && !it->second.empty()) {
    auto v = ParseInt(it->second);
    if (!v || *v < 1 || *v > 1000) return BadParam("limit", "must be an integer in 1..1000");
    limit = *v;
  }
  req.set_page_size(static_cast<int32_t>(limit));
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(5)));
  if (auto st = sessions_->ListSessions(&ctx, req, &resp); !st.ok()) return RpcError("", st);
  return JsonReply(ProtoToJson(resp));
}

Reply Backend::Session(const Params& params) {
  if (auto bad = CheckParams(params, {"id"}, {"id"})) return *bad;
  democap::v1::GetSessionRequest req;
  req.set_id(params.at("id"));
  democap::v1::Session resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(5)));
  if (auto st = sessions_->GetSession(&ctx, req, &resp); !st.ok()) return RpcError("id", st);
  return JsonReply(ProtoToJson(resp));
}

Reply Backend::Assembly(const Params& params) {
  if (auto bad = CheckParams(params, {"name"}, {"name"})) return *bad;
  democap::v1::GetAssemblyRequest req;
  req.set_name(params.at("name"));
  democap::v1::Assembly resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(10)));
  if (auto st = sessions_->GetAssembly(&ctx, req, &resp); !st.ok()) return RpcError("name", st);
  return JsonReply(ProtoToJson(resp));
}

Reply Backend::Events(const Params& params) {
  if (auto bad = CheckParams(params, {"session", "kinds"}, {"session"})) return *bad;
  democap::v1::GetEventsRequest req;
  req.set_session_id(params.at("session"));
  if (auto it = params.find("kinds"); it != params.end() && !it->second.empty()) {
    std::stringstream ss(it->second);
    std::string k;
    while (std::getline(ss, k, ',')) {
      std::string name = "EVENT_KIND_" + k;
      for (auto& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      democap::v1::EventKind kind;
      if (!democap::v1::EventKind_Parse(name, &kind) || kind == democap::v1::EVENT_KIND_UNSPECIFIED)
        return BadParam("kinds",
                        "'" + k + "' is not an event kind (e.g. grasp, release, assembled)");
      req.add_kinds(kind);
    }
  }
  democap::v1::GetEventsResponse resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(10)));
  if (auto st = archive_->GetEvents(&ctx, req, &resp); !st.ok()) return RpcError("session", st);
  return JsonReply(ProtoToJson(resp));
}

Reply Backend::Frames(const Params& params) {
  if (auto bad = CheckParams(params, {"session", "from", "to"}, {"session"})) return *bad;
  int64_t from = 0;
  if (auto it = params.find("from"); it != params.end() && !it->second.empty()) {
    auto v = ParseInt(it->second);
    if (!v || *v < 0) return BadParam("from", "must be a tick (integer >= 0)");
    from = *v;
  }
  int64_t to = from + kMaxFramesPerRequest - 1;
  if (auto it = params.find("to"); it != params.end() && !it->second.empty()) {
    auto v = ParseInt(it->second);
    if (!v || *v < from) return BadParam("to", "must be a tick (integer >= from)");
    if (*v - from + 1 > kMaxFramesPerRequest)
      return BadParam("to",
                      "at most " + std::to_string(kMaxFramesPerRequest) + " ticks per request");
    to = *v;
  }
  // GetSession first, so an unknown session is a 404 naming `session` even
  // where GetFrames would return an empty stream.
  democap::v1::Session session;
  {
    democap::v1::GetSessionRequest req;
    req.set_id(params.at("session"));
    grpc::ClientContext ctx;
    ctx.set_deadline(Deadline(std::chrono::seconds(5)));
    if (auto st = sessions_->GetSession(&ctx, req, &session); !st.ok())
      return RpcError("session", st);
  }
  democap::v1::GetFramesRequest req;
  req.set_session_id(params.at("session"));
  req.set_from_tick(from);
  req.set_to_tick(to);  // to == 0 means "to the end" to the server: cut below
  grpc::ClientContext ctx;
  ctx.set_deadline(Deadline(std::chrono::seconds(30)));
  auto reader = archive_->GetFrames(&ctx, req);
  json frames = json::array();
  democap::v1::Frame f;
  bool cut = false;
  while (reader->Read(&f)) {
    if (f.tick() > to) {
      cut = true;
      ctx.TryCancel();
      break;
    }
    frames.push_back(FrameToJson(f));
  }
  auto st = reader->Finish();
  if (!cut && !st.ok()) return RpcError("session", st);
  return JsonReply(json{{"session", params.at("session")},
                        {"from", from},
                        {"to", to},
                        {"frame_count", session.frame_count()},
                        {"frames", std::move(frames)}});
}

Backend::Backend(const std::string& address, client::ChannelOptions options) : address_(address) {
  // The page should see the capture server return within about a second.
  options.quick_reconnect = true;
  channel_ = client::OpenChannel(address, options);
  sessions_ = democap::v1::SessionService::NewStub(channel_);
  archive_ = democap::v1::ArchiveService::NewStub(channel_);
  viewer_ = democap::v1::ViewerService::NewStub(channel_);
  workcells_ = democap::v1::WorkcellService::NewStub(channel_);
}

}  // namespace democap::web::internal
