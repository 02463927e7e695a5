// democap session new|list|show|end (delete: audit_cmd.cc)
#include <cstdio>
#include <ctime>

#include "clients/cli/cli_common.h"
#include "democap/v1/session.grpc.pb.h"

namespace democap::cli {
namespace {

using democap::v1::SessionService;

int64_t ToUs(const google::protobuf::Timestamp& t) {
  return t.seconds() * 1'000'000 + t.nanos() / 1000;
}

std::string StatusName(democap::v1::SessionStatus s) {
  std::string n = democap::v1::SessionStatus_Name(s);
  n = n.substr(std::string("SESSION_STATUS_").size());
  for (auto& c : n) c = static_cast<char>(std::tolower(c));
  return n;
}

void PrintSession(const democap::v1::Session& s) {
  std::printf("id:         %s\n", s.id().c_str());
  std::printf("status:     %s\n", StatusName(s.status()).c_str());
  std::printf("assembly:   %s\n", s.assembly().c_str());
  std::printf("hash:       %s\n", s.assembly_hash().empty() ? "- (stored before schema v3)"
                                                            : s.assembly_hash().c_str());
  std::printf("mates:      %d of %d assembled%s\n", s.mates_assembled(), s.mates_total(),
              s.mates_total() > 0 && s.mates_assembled() == s.mates_total() ? " (complete)" : "");
  std::printf("server:     %s\n", s.server_version().empty() ? "-" : s.server_version().c_str());
  if (!s.station().empty())
    std::printf("station:    %s (its session %s)\n", s.station().c_str(),
                s.station_session_id().c_str());
  std::printf("name:       %s\n", s.name().c_str());
  std::printf("operator:   %s\n", s.operator_().c_str());
  std::printf("created:    %s\n", FormatTime(ToUs(s.created())).c_str());
  std::printf("ended:      %s\n", s.has_ended() ? FormatTime(ToUs(s.ended())).c_str() : "-");
  if (s.has_deleted())
    std::printf("deleted:    %s (frames, inputs and events removed)\n",
                FormatTime(ToUs(s.deleted())).c_str());
  std::printf("frames:     %lld (%.2f s at 50 Hz)\n", static_cast<long long>(s.frame_count()),
              s.frame_count() * 0.02);
  if (s.has_tick_stats()) {
    const auto& t = s.tick_stats();
    std::printf(
        "ticks:      %lld, late %lld, rebased %lld, lateness mean %.3f p99 %.3f max %.3f ms, "
        "tick p50 %.3f p99 %.3f max %.3f ms, CPU p50 %.3f p99 %.3f mean %.3f ms\n",
        static_cast<long long>(t.ticks()), static_cast<long long>(t.late_ticks()),
        static_cast<long long>(t.rebased()), t.lateness_mean_ms(), t.lateness_p99_ms(),
        t.lateness_max_ms(), t.tick_duration_p50_ms(), t.tick_duration_p99_ms(),
        t.tick_duration_max_ms(), t.tick_cpu_p50_ms(), t.tick_cpu_p99_ms(), t.tick_cpu_mean_ms());
  }
  if (s.tick_cost_ms() > 0)
    std::printf("tick cost:  %.3f ms of CPU per 20 ms tick (what admission counts)\n",
                s.tick_cost_ms());
  if (!s.robot_run_of().empty())
    std::printf("robot run:  of session %s in workcell %s\n", s.robot_run_of().c_str(),
                s.workcell().c_str());
  if (s.status() == democap::v1::SESSION_STATUS_LIVE)
    std::printf("connected:  %d tracker(s), %d viewer(s)\n", s.trackers(), s.viewers());
}

int New(int argc, char** argv) {
  Flags f("democap session new [--assembly NAME] [--name TEXT] [--operator WHO]",
          "Creates a live session; it ticks at 50 Hz until ended. Prints the new session id.");
  AddServerFlag(&f);
  f.Add("assembly", "NAME", "hands-only", "assembly from the server's catalog");
  f.Add("name", "TEXT", "", "a name for the session");
  f.Add("operator", "WHO", "", "who demonstrates");
  f.Add("tracker-offset", "X,Y,Z", "0,0,0", "a fixed tracker's position in the world, metres");
  if (int rc = ParseOrExit("session new", &f, argc, argv, 3); rc >= 0) return rc;
  democap::v1::CreateSessionRequest req;
  {
    double x, y, z;
    char tail;
    if (std::sscanf(f.Get("tracker-offset").c_str(), "%lf,%lf,%lf%c", &x, &y, &z, &tail) != 3)
      return Fail("session new", "--tracker-offset: expected X,Y,Z in metres, got '" +
                                     f.Get("tracker-offset") + "'"),
             kExitUsage;
    auto* pose = req.mutable_tracker_to_world();
    pose->mutable_position_m()->set_x(x);
    pose->mutable_position_m()->set_y(y);
    pose->mutable_position_m()->set_z(z);
    pose->mutable_orientation()->set_w(1);
  }
  req.set_assembly(f.Get("assembly"));
  req.set_name(f.Get("name"));
  req.set_operator_(f.Get("operator"));
  democap::v1::Session s;
  grpc::ClientContext ctx;
  auto st = SessionService::NewStub(Connect(f))->CreateSession(&ctx, req, &s);
  if (!st.ok()) return FailRpc("session new", st, f);
  std::printf("%s\n", f.GetBool("json") ? ToJson(s).c_str() : s.id().c_str());
  return kExitOk;
}

int List(int argc, char** argv) {
  Flags f(
      "democap session list [--status S] [--assembly NAME] [--operator WHO] [--since DATE] "
      "[--complete] [--min-mates N] [--min-duration S] [--max-duration S] [--hash H] "
      "[--station NAME] [--deleted]",
      "Lists stored and live sessions, newest first. Every filter is ANDed. Deleted sessions "
      "(democap session delete) are left out unless --deleted.");
  AddServerFlag(&f);
  f.Add("status", "S", "", "live, ended, interrupted or failed");
  f.Add("assembly", "NAME", "", "only this assembly");
  f.Add("operator", "WHO", "", "only this operator");
  f.Add("since", "DATE", "", "only created after DATE (YYYY-MM-DD[THH:MM:SS], UTC)");
  f.Add("until", "DATE", "", "only created before DATE");
  f.Add("limit", "N", "50", "at most N sessions (1..1000)");
  f.Add("complete", "", "", "only sessions whose every mate was assembled");
  f.Add("min-mates", "N", "0", "only sessions with at least N mates assembled");
  f.Add("min-duration", "S", "0", "only sessions of at least S seconds (frames x 20 ms)");
  f.Add("max-duration", "S", "0", "only sessions of at most S seconds (0: no bound)");
  f.Add("hash", "H", "", "only sessions captured with this assembly content hash");
  f.Add("station", "NAME", "", "an archive: only sessions synced from this station");
  f.Add("deleted", "", "", "also deleted sessions (marked [deleted DATE])");
  if (int rc = ParseOrExit("session list", &f, argc, argv, 3); rc >= 0) return rc;
  democap::v1::ListSessionsRequest req;
  if (!f.Get("status").empty()) {
    democap::v1::SessionStatus st;
    std::string name = "SESSION_STATUS_" + f.Get("status");
    for (auto& c : name) c = static_cast<char>(std::toupper(c));
    if (!democap::v1::SessionStatus_Parse(name, &st) || st == 0)
      return Fail("session list", "--status: '" + f.Get("status") +
                                      "' is not one of live, ended, interrupted, failed"),
             kExitUsage;
    req.set_status(st);
  }
  req.set_assembly(f.Get("assembly"));
  req.set_operator_(f.Get("operator"));
  for (const char* name : {"since", "until"}) {
    if (f.Get(name).empty()) continue;
    auto us = ParseDate(f.Get(name));
    if (!us.ok())
      return Fail("session list", std::string("--") + name + ": " + us.status().message()),
             kExitUsage;
    auto* ts =
        std::string(name) == "since" ? req.mutable_created_after() : req.mutable_created_before();
    ts->set_seconds(*us / 1'000'000);
  }
  req.set_complete(f.GetBool("complete"));
  req.set_assembly_hash(f.Get("hash"));
  req.set_station(f.Get("station"));
  req.set_include_deleted(f.GetBool("deleted"));
  auto mates = f.GetInt("min-mates");
  if (!mates.ok() || *mates < 0 || *mates > 1'000'000)
    return Fail("session list",
                "--min-mates: must be an integer >= 0, got '" + f.Get("min-mates") + "'"),
           kExitUsage;
  req.set_min_mates_assembled(static_cast<int32_t>(*mates));
  for (const char* name : {"min-duration", "max-duration"}) {
    auto s = f.GetDouble(name);
    if (!s.ok() || !(*s >= 0 && *s <= 1e9))
      return Fail("session list", std::string("--") + name +
                                      ": must be a number of seconds >= 0, got '" + f.Get(name) +
                                      "'"),
             kExitUsage;
    std::string(name) == "min-duration" ? req.set_min_duration_s(*s) : req.set_max_duration_s(*s);
  }
  if (req.max_duration_s() > 0 && req.max_duration_s() < req.min_duration_s())
    return Fail("session list", "--max-duration: less than --min-duration"), kExitUsage;
  auto limit = f.GetInt("limit");
  if (!limit.ok() || *limit < 1 || *limit > 1000)
    return Fail("session list", "--limit: must be an integer in 1..1000"), kExitUsage;
  req.set_page_size(static_cast<int32_t>(*limit));
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  auto st = SessionService::NewStub(Connect(f))->ListSessions(&ctx, req, &resp);
  if (!st.ok()) return FailRpc("session list", st, f);
  if (f.GetBool("json")) {
    std::printf("%s\n", ToJson(resp).c_str());
    return kExitOk;
  }
  // STATION: an archive's sessions only (station:its id there); '-' for one captured here.
  std::printf("%-6s %-12s %-14s %-20s %-16s %-16s %8s %5s  %s\n", "ID", "STATUS", "ASSEMBLY",
              "CREATED", "OPERATOR", "STATION", "FRAMES", "MATES", "NAME");
  for (const auto& s : resp.sessions())
    std::printf(
        "%-6s %-12s %-14s %-20s %-16s %-16s %8lld %5s  %s\n", s.id().c_str(),
        StatusName(s.status()).c_str(), s.assembly().c_str(), FormatTime(ToUs(s.created())).c_str(),
        s.operator_().c_str(),
        s.station().empty() ? "-" : (s.station() + ":" + s.station_session_id()).c_str(),
        static_cast<long long>(s.frame_count()),
        (std::to_string(s.mates_assembled()) + "/" + std::to_string(s.mates_total())).c_str(),
        (s.name() +
         (s.robot_run_of().empty()
              ? ""
              : " [robot run of " + s.robot_run_of() + " in " + s.workcell() + "]") +
         (s.has_deleted() ? " [deleted " + FormatTime(ToUs(s.deleted())) + "]" : ""))
            .c_str());
  return kExitOk;
}

int ShowOrEnd(int argc, char** argv, bool end) {
  const std::string cmd = end ? "session end" : "session show";
  Flags f(std::string("democap ") + cmd + " ID",
          end ? "Ends a live session: runs its final tick, stores every frame, prints it."
              : "Shows one session, live or stored.");
  AddServerFlag(&f);
  if (int rc = ParseOrExit(cmd, &f, argc, argv, 3); rc >= 0) return rc;
  if (f.positionals().size() != 1)
    return Fail(cmd, "expects one session ID (see --help)"), kExitUsage;
  democap::v1::Session s;
  grpc::ClientContext ctx;
  auto stub = SessionService::NewStub(Connect(f));
  grpc::Status st;
  if (end) {
    democap::v1::EndSessionRequest req;
    req.set_id(f.positionals()[0]);
    st = stub->EndSession(&ctx, req, &s);
  } else {
    democap::v1::GetSessionRequest req;
    req.set_id(f.positionals()[0]);
    st = stub->GetSession(&ctx, req, &s);
  }
  if (!st.ok()) return FailRpc(cmd, st, f);
  if (f.GetBool("json"))
    std::printf("%s\n", ToJson(s).c_str());
  else
    PrintSession(s);
  return kExitOk;
}

}  // namespace

int RunSession(int argc, char** argv) {
  const std::string sub = argc > 2 ? argv[2] : "";
  if (sub == "new") return New(argc, argv);
  if (sub == "list") return List(argc, argv);
  if (sub == "show") return ShowOrEnd(argc, argv, false);
  if (sub == "end") return ShowOrEnd(argc, argv, true);
  if (sub == "delete") return RunSessionDelete(argc, argv);
  if (sub == "--help" || sub == "-h") {
    std::puts("usage: democap session new|list|show|end|delete [options]  (each takes --help)");
    return kExitOk;
  }
  std::fprintf(stderr, "democap session: expected new, list, show, end or delete, got '%s'\n",
               sub.c_str());
  return kExitUsage;
}

}  // namespace democap::cli
