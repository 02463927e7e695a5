// The server's health detail through a real server (issue 17 item 4): the
// grpc.health.v1 service "democap.v1.Admission" is SERVING while one more
// physics session fits (live < --max-sessions and used + the physics cost <=
// the tick budget) and NOT_SERVING while the server is at capacity, and flips
// back when sessions end; ListSessions' TickCapacity carries the same rule
// and the tick threads' own figures; `democap server status` prints them.
#include <grpcpp/generic/generic_stub.h>
#include <sys/wait.h>

#include <array>
#include <cstdio>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;

constexpr char kAdmission[] = "democap.v1.Admission";

// grpc.health.v1.Health/Check on the wire (HealthCheckRequest{service = 1},
// HealthCheckResponse{status = 1}: 1 SERVING, 2 NOT_SERVING); -1 if the call
// failed. Written here from the proto, not shared with the CLI, so each checks the other.
int Health(const std::shared_ptr<grpc::Channel>& channel, const std::string& service) {
  std::string req;
  if (!service.empty()) req = std::string("\x0a", 1) + static_cast<char>(service.size()) + service;
  grpc::Slice slice(req);
  grpc::ByteBuffer in(&slice, 1), out;
  grpc::GenericStub generic(channel);
  grpc::CompletionQueue cq;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(20));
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
  if (!st.ok()) return -1;
  std::vector<grpc::Slice> slices;
  std::string bytes;
  if (out.Dump(&slices).ok())
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
  return bytes.size() >= 2 && bytes[0] == '\x08' ? static_cast<unsigned char>(bytes[1]) : 0;
}

struct CliRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

CliRun Democap(const std::string& args) {
  const std::string cmd =
      std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 512> buf;
  while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class HealthFixture : public ServerFixture {
 protected:
  // Waits (bounded: the server sets it every 500 ms) until `service` reports `want`.
  int WaitHealth(const std::string& service, int want) {
    int got = -1;
    for (int i = 0; i < 400 && (got = Health(channel_, service)) != want; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    return got;
  }
  v1::TickCapacity Capacity() {
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->ListSessions(&ctx, {}, &out).ok());
    return out.capacity();
  }
  v1::Session WaitTicks(const std::string& id, int64_t ticks) {
    v1::Session s;
    for (int i = 0; i < 400; ++i) {
      v1::GetSessionRequest req;
      req.set_id(id);
      grpc::ClientContext ctx;
      EXPECT_TRUE(sessions_->GetSession(&ctx, req, &s).ok());
      if (s.tick_stats().ticks() >= ticks) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return s;
  }
  CliRun ServerStatus(const std::string& extra = "") {
    return Democap("server status --server " + server_->address() + extra);
  }
};

class MaxTwo : public HealthFixture {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->tick_threads = 2;
    c->session.max_sessions = 2;
  }
};

TEST_F(MaxTwo, AdmissionIsNotServingWhileFullAndServingAgainWhenASessionEnds) {
  EXPECT_EQ(Health(channel_, ""), 1);
  EXPECT_EQ(Health(channel_, kAdmission), 1) << "set at start: an empty server admits";
  EXPECT_TRUE(Capacity().admits_physics());

  const v1::Session a = NewSession(), b = NewSession();
  const v1::TickCapacity full = Capacity();
  EXPECT_EQ(full.live_sessions(), 2);
  EXPECT_FALSE(full.admits_physics()) << "2 live of --max-sessions 2";
  EXPECT_EQ(WaitHealth(kAdmission, 2), 2);
  EXPECT_EQ(Health(channel_, ""), 1) << "the server itself still serves";

  // The tick threads' own figures: every tick of both sessions counted, with thread CPU.
  const v1::Session sa = WaitTicks(a.id(), 60), sb = WaitTicks(b.id(), 60);
  ASSERT_GE(sa.tick_stats().ticks(), 60);
  const v1::TickLoad load = Capacity().load();
  EXPECT_GE(load.ticks(), sa.tick_stats().ticks() + sb.tick_stats().ticks());
  EXPECT_GT(load.tick_cpu_ms_total(), 0);
  EXPECT_GT(load.window_ticks(), 0) << "more than a second of ticks: a window closed";
  EXPECT_GT(load.window_s(), 0);
  EXPECT_GT(load.window_cpu_per_tick_ms(), 0);
  EXPECT_GT(load.window_busy_fraction(), 0);
  EXPECT_LT(load.window_busy_fraction(), 1) << "two hands-only sessions on two tick threads";
  EXPECT_GT(load.rss_bytes(), 1 << 20);
  EXPECT_GT(load.process_cpu_s(), 0);

  const CliRun full_status = ServerStatus();
  ASSERT_EQ(full_status.exit_code, 0) << full_status.output;
  for (const char* want :
       {"health SERVING; admission (democap.v1.Admission) NOT_SERVING",
        "tick budget 32.00 ms per 20 ms tick (2 tick threads x 20 ms x 0.80)",
        "by 2 live sessions (max 2)", "refused (at capacity)", "ms per tick over the last",
        "ms per tick since start", "late ticks ", "rebased ", "process CPU ", "RSS "})
    EXPECT_NE(full_status.output.find(want), std::string::npos) << want << "\n"
                                                                << full_status.output;
  const CliRun json = ServerStatus(" --json");
  ASSERT_EQ(json.exit_code, 0) << json.output;
  EXPECT_NE(json.output.find("\"admission_health\":\"NOT_SERVING\""), std::string::npos)
      << json.output;
  EXPECT_NE(json.output.find("\"admits_physics\":false"), std::string::npos) << json.output;
  EXPECT_NE(json.output.find("\"live_sessions\":2"), std::string::npos) << json.output;

  EndSession(a.id());
  EXPECT_TRUE(Capacity().admits_physics());
  EXPECT_EQ(WaitHealth(kAdmission, 1), 1) << "one place free again";
  const CliRun again = ServerStatus();
  EXPECT_NE(again.output.find("admission (democap.v1.Admission) SERVING"), std::string::npos)
      << again.output;
  EXPECT_NE(again.output.find("by 1 live sessions (max 2)"), std::string::npos) << again.output;
  EndSession(b.id());
}

// A physics session estimated at 40 ms cannot fit the default 32 ms budget
// (2 threads x 20 ms x 0.8): NOT_SERVING with no session at all, while a
// hands-only one (0.7 ms) is still admitted; the figures say why.
class PhysicsTooDear : public HealthFixture {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->tick_threads = 2;
    c->session.physics_cost_ms = 40;
  }
};

TEST_F(PhysicsTooDear, AdmissionIsNotServingWhenAPhysicsSessionWouldPassTheBudget) {
  const v1::TickCapacity c = Capacity();
  EXPECT_EQ(c.live_sessions(), 0);
  EXPECT_DOUBLE_EQ(c.physics_next_ms(), 40) << "no physics assembly measured (none loaded)";
  EXPECT_GT(c.used_ms() + c.physics_next_ms(), c.budget_ms());
  EXPECT_FALSE(c.admits_physics());
  EXPECT_EQ(Health(channel_, kAdmission), 2);
  const v1::Session s = NewSession();  // hands-only: 0.7 ms fits
  EXPECT_FALSE(s.id().empty());
  const CliRun r = ServerStatus();
  EXPECT_NE(r.output.find("a physics session counts 40.00 ms"), std::string::npos) << r.output;
  EndSession(s.id());
}

// --tick-budget 0 (tick_budget_fraction 0): no budget, only --max-sessions.
class NoBudget : public HealthFixture {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->session.tick_budget_fraction = 0;
    c->session.physics_cost_ms = 40;
    c->session.hands_only_cost_ms = 40;
    c->session.max_sessions = 0;
  }
};

TEST_F(NoBudget, EverySessionIsAdmittedAndAdmissionServes) {
  EXPECT_EQ(Health(channel_, kAdmission), 1);
  std::vector<v1::Session> s;
  for (int i = 0; i < 3; ++i) s.push_back(NewSession());  // 120 ms "used", no budget
  for (const auto& x : s) EXPECT_FALSE(x.id().empty());
  const v1::TickCapacity c = Capacity();
  EXPECT_EQ(c.budget_ms(), 0);
  EXPECT_TRUE(c.admits_physics());
  EXPECT_NE(ServerStatus().output.find("tick budget none (--tick-budget 0)"), std::string::npos);
  for (const auto& x : s) EndSession(x.id());
}

TEST(ServerStatusCli, HelpNamesTheFiguresAndABadSubcommandIsAUsageError) {
  const CliRun help = Democap("server status --help");
  EXPECT_EQ(help.exit_code, 0) << help.output;
  EXPECT_NE(help.output.find("democap.v1.Admission"), std::string::npos) << help.output;
  EXPECT_NE(help.output.find("--tick-budget"), std::string::npos) << help.output;
  const CliRun bad = Democap("server stats");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_NE(bad.output.find("expected status"), std::string::npos) << bad.output;
  const CliRun top = Democap("--help");
  EXPECT_NE(top.output.find("server status"), std::string::npos) << top.output;
  const CliRun refused = Democap("server status --server 127.0.0.1:1");
  EXPECT_EQ(refused.exit_code, 1) << refused.output;
  EXPECT_NE(refused.output.find("cannot reach democap-server at 127.0.0.1:1"), std::string::npos)
      << refused.output;
}

}  // namespace
}  // namespace democap::e2e
