// The bridge's JSON routes (/api/...) over the capture server's gRPC, and
// the request parsing they share with the sockets (web_bridge.cc). Internal
// to clients/web: not part of its interface (web_bridge.h).
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <string_view>

#include "clients/common/grpc_client.h"
#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"

namespace democap::web::internal {

using Params = std::map<std::string, std::string>;

inline constexpr int64_t kMaxFramesPerRequest = 1000;

// What an HTTP request is answered with.
struct Reply {
  int status = 200;  // HTTP status code
  std::string content_type = "application/json";
  std::string body;
};

Reply JsonReply(const nlohmann::json& j, int status = 200);
// 400 {"error": "PARAM: message", "param": PARAM}.
Reply BadParam(const std::string& param, const std::string& message);

// Splits a request target into its percent-decoded path and query
// parameters; a 400 Reply for a malformed target or a parameter given twice.
std::optional<Reply> ParseTarget(std::string_view target, std::string* path, Params* params);
// The gRPC status as an HTTP error naming `param` (NOT_FOUND 404,
// INVALID_ARGUMENT 400, FAILED_PRECONDITION 409, UNAVAILABLE 503, else 502).
Reply RpcError(const std::string& param, const grpc::Status& st);
// A 400 Reply naming the first parameter not in `allowed`, or the first of
// `required` that is missing or empty.
std::optional<Reply> CheckParams(const Params& params, const std::set<std::string>& allowed,
                                 const std::set<std::string>& required);
std::optional<int64_t> ParseInt(const std::string& s);  // the whole string, base 10
std::chrono::system_clock::time_point Deadline(std::chrono::milliseconds ms);

// The gRPC side: stubs over one channel (thread-safe; every call blocks).
class Backend {
 public:
  // `options`: TLS and token towards the capture server (the CLI's flags;
  // none: plaintext, as the fuzz target uses it).
  explicit Backend(const std::string& address, client::ChannelOptions options = {});
  const std::string& address() const { return address_; }
  democap::v1::SessionService::Stub& sessions() { return *sessions_; }
  democap::v1::ArchiveService::Stub& archive() { return *archive_; }
  democap::v1::ViewerService::Stub& viewer() { return *viewer_; }
  democap::v1::WorkcellService::Stub& workcells() { return *workcells_; }

  // Answers one /api/ request (blocking; called on an rpc thread).
  Reply Handle(const std::string& path, const Params& params);

 private:
  Reply Sessions(const Params& params);
  Reply Session(const Params& params);
  Reply Assembly(const Params& params);
  Reply Events(const Params& params);
  Reply Frames(const Params& params);
  // The robot preview (robot_api.cc).
  Reply Workcell(const Params& params);
  Reply RobotProgram(const Params& params);

  std::string address_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<democap::v1::SessionService::Stub> sessions_;
  std::unique_ptr<democap::v1::ArchiveService::Stub> archive_;
  std::unique_ptr<democap::v1::ViewerService::Stub> viewer_;
  std::unique_ptr<democap::v1::WorkcellService::Stub> workcells_;
};

}  // namespace democap::web::internal
