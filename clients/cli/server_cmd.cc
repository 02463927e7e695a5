// democap server status: the server's tick budget and what uses it, the tick
// threads' own CPU, late and rebased ticks, and its two health statuses
// (issue 17 item 4; docs/ARCHITECTURE.md "Limits on client input").
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include <grpcpp/generic/generic_stub.h>

#include "clients/cli/cli_common.h"
#include "democap/v1/session.grpc.pb.h"

namespace democap::cli {
namespace {

// grpc.health.v1.Health/Check of `service` ("" is the whole server), through a
// generic stub: HealthCheckRequest{service = 1} in, HealthCheckResponse{status = 1}
// out, encoded by hand (the health proto's generated code is not a Debian package).
// "SERVING", "NOT_SERVING", "UNKNOWN", "SERVICE_UNKNOWN", or the failed call's code.
std::string HealthStatus(const std::shared_ptr<grpc::Channel>& channel,
                         const std::string& service) {
  std::string request;
  if (!service.empty()) {
    request.push_back('\x0a');                             // field 1, length-delimited
    request.push_back(static_cast<char>(service.size()));  // names here are < 128 bytes
    request += service;
  }
  grpc::Slice slice(request);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::GenericStub generic(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(10));
  auto call = generic.PrepareUnaryCall(&ctx, "/grpc.health.v1.Health/Check", in, &cq);
  call->StartCall();
  grpc::Status st;
  call->Finish(&out, &st, reinterpret_cast<void*>(1));
  void* tag = nullptr;
  bool ok = false;
  cq.Next(&tag, &ok);
  cq.Shutdown();
  while (cq.Next(&tag, &ok)) {
  }
  if (st.error_code() == grpc::StatusCode::NOT_FOUND) return "SERVICE_UNKNOWN";
  if (st.error_code() == grpc::StatusCode::UNIMPLEMENTED) return "no health service";
  if (!st.ok()) return "failed (" + st.error_message() + ")";
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (out.Dump(&slices).ok())
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  int status = 0;  // absent: UNKNOWN (proto3 default)
  if (bytes.size() >= 2 && bytes[0] == '\x08') status = static_cast<unsigned char>(bytes[1]);
  switch (status) {
    case 1:
      return "SERVING";
    case 2:
      return "NOT_SERVING";
    case 3:
      return "SERVICE_UNKNOWN";
    default:
      return "UNKNOWN";
  }
}

constexpr char kAdmissionService[] = "democap.v1.Admission";

int ServerStatus(int argc, char** argv) {
  Flags f("democap server status",
          "Prints what the server ticks against its budget, as admission counts it: the tick\n"
          "budget (--tick-threads x 20 ms x --tick-budget) and the live sessions' cost, what one\n"
          "more physics session would count and whether it fits, the tick threads' own CPU\n"
          "per tick (last second and since start), late and rebased ticks, the process's CPU\n"
          "and RSS, and the health statuses of the server and of democap.v1.Admission\n"
          "(SERVING while a physics session fits, NOT_SERVING at capacity).");
  AddServerFlag(&f);
  if (int rc = ParseOrExit("server status", &f, argc, argv, 3); rc >= 0) return rc;
  if (!f.positionals().empty())
    return Fail("server status", "takes no arguments (see --help)"), kExitUsage;
  auto channel = Connect(f);
  democap::v1::ListSessionsRequest req;
  req.set_status(democap::v1::SESSION_STATUS_LIVE);
  req.set_page_size(1);
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  auto st = democap::v1::SessionService::NewStub(channel)->ListSessions(&ctx, req, &resp);
  if (!st.ok()) return FailRpc("server status", st, f);
  const std::string health = HealthStatus(channel, "");
  const std::string admission = HealthStatus(channel, kAdmissionService);
  const democap::v1::TickCapacity& c = resp.capacity();
  if (f.GetBool("json")) {
    // admits_physics is printed here too: the capacity's JSON leaves out a false bool.
    std::printf(
        "{\"capacity\":%s,\"admits_physics\":%s,\"health\":\"%s\",\"admission_health\":"
        "\"%s\"}\n",
        ToJson(c).c_str(), c.admits_physics() ? "true" : "false", health.c_str(),
        admission.c_str());
    return kExitOk;
  }
  const democap::v1::TickLoad& l = c.load();
  const double per_thread_ms = 20.0 * c.tick_threads();
  std::printf("health %s; admission (%s) %s\n", health.c_str(), kAdmissionService,
              admission.c_str());
  if (c.budget_ms() > 0)
    std::printf("tick budget %.2f ms per 20 ms tick (%d tick threads x 20 ms x %.2f)\n",
                c.budget_ms(), c.tick_threads(),
                per_thread_ms > 0 ? c.budget_ms() / per_thread_ms : 0.0);
  else
    std::printf("tick budget none (--tick-budget 0), %d tick threads\n", c.tick_threads());
  std::printf("used %.2f ms by %d live sessions (max %s)\n", c.used_ms(), c.live_sessions(),
              c.max_sessions() > 0 ? std::to_string(c.max_sessions()).c_str() : "none");
  std::printf("a physics session counts %.2f ms (estimate before measured %.2f ms): %s\n",
              c.physics_next_ms(), c.physics_estimate_ms(),
              c.admits_physics() ? "admitted" : "refused (at capacity)");
  std::printf(
      "tick CPU %.3f ms per tick over the last %.1f s (%lld ticks, tick threads %.1f %% "
      "busy); %.3f ms per tick since start (%lld ticks)\n",
      l.window_cpu_per_tick_ms(), l.window_s(), static_cast<long long>(l.window_ticks()),
      100.0 * l.window_busy_fraction(),
      l.ticks() > 0 ? l.tick_cpu_ms_total() / static_cast<double>(l.ticks()) : 0.0,
      static_cast<long long>(l.ticks()));
  std::printf(
      "late ticks %lld of %lld since start (%.3f %%), rebased %lld; live sessions: %lld late, "
      "%lld rebased\n",
      static_cast<long long>(l.late_ticks()), static_cast<long long>(l.ticks()),
      l.ticks() > 0 ? 100.0 * static_cast<double>(l.late_ticks()) / static_cast<double>(l.ticks())
                    : 0.0,
      static_cast<long long>(l.rebased()), static_cast<long long>(l.live_late_ticks()),
      static_cast<long long>(l.live_rebased()));
  std::printf("process CPU %.2f s, RSS %.1f MB\n", l.process_cpu_s(),
              static_cast<double>(l.rss_bytes()) / 1e6);
  return kExitOk;
}

}  // namespace

int RunServer(int argc, char** argv) {
  const std::string sub = argc > 2 ? argv[2] : "";
  if (sub == "status") return ServerStatus(argc, argv);
  if (sub == "--help" || sub == "-h") {
    std::puts("usage: democap server status [options]  (takes --help)");
    return kExitOk;
  }
  std::fprintf(stderr, "democap server: expected status, got '%s'\n", sub.c_str());
  return kExitUsage;
}

}  // namespace democap::cli
