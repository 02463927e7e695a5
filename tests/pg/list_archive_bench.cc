// democap-list-archive-bench: `democap session list` over a PostgreSQL archive of N sessions
// (issue 18's Measure: 10,000 sessions with filters, goal <= 50 ms) through a real
// democap-server process and the real `democap` CLI, each run a new CLI process as a user's
// (docs/benchmarks.md "Storage on PostgreSQL"). The archive is the PostgreSQL of pg_server.h (or
// --url): N session rows as `democap sync` leaves them (20 stations, 4 assemblies, 3 operators,
// one a minute from 2026-12-01, 1 in 10 interrupted, 0-4 of 4 mates), no frames (a list reads
// sessions only). Prints, per filter, the rows listed and the wall time of the whole command
// (process start, connect, RPC, print) over --runs runs: median, p90, min; and `democap
// --version` alone, the process start that every run includes.
//
//   build/tests/pg/democap-list-archive-bench [--sessions 10000] [--runs 20] [--read-only]
//                                             [--url postgresql://...]
#include <arpa/inet.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/grpcpp.h>

#include "democap/v1/session.grpc.pb.h"
#include "storage/database.h"
#include "tests/pg/pg_server.h"

namespace {

struct Run {
  int exit_code = -1;
  int lines = 0;
  double ms = 0;
};

Run Time(const std::string& cmd) {
  Run r;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  while (fgets(buf.data(), buf.size(), p))
    if (std::strchr(buf.data(), '\n')) ++r.lines;
  const int status = pclose(p);
  r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// A free loopback port (bound and released: racy, but the server says if it is taken).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  return ntohs(a.sin_port);
}

bool Fill(const std::string& url, int sessions) {
  PGconn* conn = PQconnectdb(url.c_str());
  const std::string sql =
      "INSERT INTO sessions (assembly, name, operator, status, created_us, ended_us, "
      "frame_count, last_tick, settings, assembly_hash, server_version, mates_total, "
      "mates_assembled, station, station_session_id) "
      "SELECT (ARRAY['airplane','cassette','cube','gearbox'])[1 + g % 4], 'demo ' || g, "
      "(ARRAY['ann','bob','cy'])[1 + g % 3], CASE WHEN g % 10 = 0 THEN 'interrupted' ELSE "
      "'ended' END, 1796083200000000 + g * 60000000::bigint, CASE WHEN g % 10 = 0 THEN 0 ELSE "
      "1796083200000000 + g * 60000000::bigint + 50000000 END, 1000 + (g * 7919) % 29000, "
      "999 + (g * 7919) % 29000, ''::bytea, '0123456789abcdef', '0.1.0', 4, g % 5, "
      "'station-' || (g % 20), g FROM generate_series(1, " +
      std::to_string(sessions) + ") g";
  PGresult* r = PQexec(conn, sql.c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  if (!ok) std::fprintf(stderr, "fill: %s", PQresultErrorMessage(r));
  PQclear(r);
  if (ok) PQclear(PQexec(conn, "ANALYZE sessions"));
  PQfinish(conn);
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  int sessions = 10000, runs = 20;
  bool read_only = false;
  std::string url;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--sessions" && i + 1 < argc) {
      sessions = std::atoi(argv[++i]);
    } else if (a == "--runs" && i + 1 < argc) {
      runs = std::atoi(argv[++i]);
    } else if (a == "--url" && i + 1 < argc) {
      url = argv[++i];
    } else if (a == "--read-only") {
      read_only = true;
    } else {
      std::fprintf(stderr,
                   "usage: democap-list-archive-bench [--sessions N] [--runs K] [--read-only] "
                   "[--url postgresql://... (an empty database)]\n");
      return 2;
    }
  }
  if (sessions < 1 || runs < 1) return 2;
  if (url.empty()) {
    std::string why;
    auto* pg = democap::testing::PgServer::Shared(&why);
    if (!pg) {
      std::fprintf(stderr, "%s\n", why.c_str());
      return 1;
    }
    url = pg->NewDatabase();
  }
  {
    auto db = democap::storage::Database::Open(url);  // the schema
    if (!db.ok()) {
      std::fprintf(stderr, "%s\n", db.status().ToString().c_str());
      return 1;
    }
  }
  if (!Fill(url, sessions)) return 1;

  const std::string bin = DEMOCAP_BINARY_DIR;
  const std::string addr = "127.0.0.1:" + std::to_string(FreePort());
  const pid_t server = fork();
  if (server == 0) {
    std::vector<const char*> args = {
        "democap-server", "--listen", addr.c_str(),  "--db", url.c_str(), "--catalog", "",
        "--workcells",    "",         "--log-level", "warn"};
    if (read_only) args.push_back("--read-only");
    args.push_back(nullptr);
    const std::string exe = bin + "/server/rpc/democap-server";
    execv(exe.c_str(), const_cast<char* const*>(args.data()));
    _exit(127);
  }
  const std::string cli = bin + "/clients/cli/democap --server " + addr + " ";
  bool ready = false;
  for (int i = 0; i < 200 && !ready; ++i) {
    ready = Time(cli + "session list --limit 1 2>/dev/null").exit_code == 0;
    if (!ready) std::this_thread::sleep_for(std::chrono::milliseconds(100));  // server start
  }
  if (!ready) {
    std::fprintf(stderr, "democap-server did not answer on %s\n", addr.c_str());
    kill(server, SIGKILL);
    return 1;
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"(process start only)", "--version"},
      {"newest 50", "session list"},
      {"status, assembly, operator", "session list --status ended --assembly cube --operator bob"},
      {"one station", "session list --station station-7"},
      {"complete, >= 5 min", "session list --complete --min-duration 300"},
      {"one day", "session list --since 2026-12-03 --until 2026-12-04"},
      {"one day, 1000 rows", "session list --since 2026-12-03 --until 2026-12-04 --limit 1000"},
  };
  std::printf("%d sessions, %d runs each, server %s%s\n", sessions, runs, addr.c_str(),
              read_only ? " --read-only" : "");
  std::printf("| filter | `democap` arguments | rows | median ms | p90 ms | min ms |\n");
  std::printf("|---|---|---|---|---|---|\n");
  int failed = 0;
  for (const auto& [label, args] : cases) {
    std::vector<double> ms;
    int rows = 0;
    for (int i = 0; i < runs; ++i) {
      const Run r = Time(cli + args + " 2>/dev/null");
      if (r.exit_code != 0) ++failed;
      rows = args == "--version" ? 0 : r.lines - 1;  // less the header
      ms.push_back(r.ms);
    }
    std::sort(ms.begin(), ms.end());
    std::printf("| %s | `%s` | %d | %.1f | %.1f | %.1f |\n", label.c_str(), args.c_str(), rows,
                ms[ms.size() / 2], ms[std::min(ms.size() - 1, ms.size() * 9 / 10)], ms[0]);
  }
  // The same lists as one ListSessions call each on one open channel: the server's part
  // (loopback, the query, the reply) without the CLI's process start and connect.
  auto stub = democap::v1::SessionService::NewStub(
      grpc::CreateChannel(addr, grpc::InsecureChannelCredentials()));
  std::printf("\nListSessions RPC alone (one channel, %d calls each):\n\n", runs);
  std::printf("| filter | rows | median ms | p90 ms | min ms |\n|---|---|---|---|---|\n");
  const auto request = [](int i) {
    democap::v1::ListSessionsRequest r;
    if (i == 1) {
      r.set_status(democap::v1::SESSION_STATUS_ENDED);
      r.set_assembly("cube");
      r.set_operator_("bob");
    } else if (i == 2) {
      r.set_station("station-7");
    } else if (i == 3) {
      r.set_complete(true);
      r.set_min_duration_s(300);
    } else if (i >= 4) {
      // 2026-12-03 .. 2026-12-04 UTC, as the CLI's --since/--until above.
      r.mutable_created_after()->set_seconds(1796083200 + 2 * 86400);
      r.mutable_created_before()->set_seconds(1796083200 + 3 * 86400);
      if (i == 5) r.set_page_size(1000);
    }
    return r;
  };
  const char* labels[] = {"newest 50",   "status, assembly, operator",
                          "one station", "complete, >= 5 min",
                          "one day",     "one day, 1000 rows"};
  for (int c = 0; c < 6; ++c) {
    std::vector<double> ms;
    int rows = 0;
    for (int i = 0; i < runs; ++i) {
      grpc::ClientContext ctx;
      democap::v1::ListSessionsResponse resp;
      const auto t0 = std::chrono::steady_clock::now();
      if (!stub->ListSessions(&ctx, request(c), &resp).ok()) ++failed;
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      rows = resp.sessions_size();
    }
    std::sort(ms.begin(), ms.end());
    std::printf("| %s | %d | %.2f | %.2f | %.2f |\n", labels[c], rows, ms[ms.size() / 2],
                ms[std::min(ms.size() - 1, ms.size() * 9 / 10)], ms[0]);
  }
  kill(server, SIGTERM);
  int status = 0;
  waitpid(server, &status, 0);
  if (failed) std::fprintf(stderr, "%d runs failed\n", failed);
  return failed ? 1 : 0;
}
