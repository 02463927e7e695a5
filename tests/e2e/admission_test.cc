// Admission control through a real server (issue 15 item 4): a session is
// created only while the server can tick it. Past --max-sessions or the tick
// budget CreateSession is RESOURCE_EXHAUSTED naming the limit, nothing is
// stored for it, and the sessions already running keep ticking without a
// rebased tick.
#include <chrono>
#include <thread>

#include "e2e_util.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;

class Admission : public ServerFixture {
 protected:
  grpc::Status Create(v1::Session* out) {
    v1::CreateSessionRequest req;
    req.set_operator_("admission");
    grpc::ClientContext ctx;
    return sessions_->CreateSession(&ctx, req, out);
  }
  v1::Session Get(const std::string& id) {
    v1::GetSessionRequest req;
    req.set_id(id);
    v1::Session out;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->GetSession(&ctx, req, &out).ok());
    return out;
  }
  // Waits (bounded) until session `id` has run `ticks` ticks.
  v1::Session WaitTicks(const std::string& id, int64_t ticks) {
    v1::Session s;
    for (int i = 0; i < 400; ++i) {
      s = Get(id);
      if (s.tick_stats().ticks() >= ticks) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
    return s;
  }
  int StoredSessions() {
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->ListSessions(&ctx, {}, &out).ok());
    return out.sessions_size();
  }
};

class MaxSessions : public Admission {
  void ConfigHook(rpc::ServerConfig* c) override { c->session.max_sessions = 2; }
};

TEST_F(MaxSessions, TheThirdIsResourceExhaustedAndTheTwoKeepTicking) {
  v1::Session a, b, c;
  ASSERT_TRUE(Create(&a).ok());
  ASSERT_TRUE(Create(&b).ok());
  const grpc::Status refused = Create(&c);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error_message().find("--max-sessions 2"), std::string::npos)
      << refused.error_message();
  EXPECT_EQ(StoredSessions(), 2);  // nothing stored for the refused one
  for (const auto* s : {&a, &b}) {
    const v1::Session now = WaitTicks(s->id(), 60);
    EXPECT_GE(now.tick_stats().ticks(), 60);
    EXPECT_EQ(now.tick_stats().rebased(), 0);
  }
  EndSession(a.id());
  v1::Session d;
  EXPECT_TRUE(Create(&d).ok()) << "a place freed by an ended session is given again";
  EndSession(b.id());
  EndSession(d.id());
}

// A budget of 1 ms per tick, a hands-only session estimated at 0.6 ms until
// it has run 50 ticks: the first fits, a second created at once does not.
class TickBudget : public Admission {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->session.max_sessions = 0;
    c->session.hands_only_cost_ms = 0.6;
    c->session.tick_budget_fraction = 1.0 / (20.0 * c->tick_threads);
  }
};

TEST_F(TickBudget, ASessionThatWouldPassTheBudgetIsRefusedNamingIt) {
  v1::Session a, b;
  ASSERT_TRUE(Create(&a).ok());
  const grpc::Status refused = Create(&b);
  EXPECT_EQ(refused.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
  EXPECT_NE(refused.error_message().find("tick budget"), std::string::npos)
      << refused.error_message();
  EXPECT_NE(refused.error_message().find("'hands-only' session needs ~0.60 ms"), std::string::npos)
      << refused.error_message();
  EXPECT_EQ(StoredSessions(), 1);
  EndSession(a.id());
}

}  // namespace
}  // namespace democap::e2e

namespace democap::e2e {
namespace {

// The figures admission uses are what GetSession and ListSessions show
// (issue 17 item 4): a hands-only session costs the estimate until it has run
// 50 ticks, then its own tick CPU p99; the capacity sums the live ones.
class Capacity : public Admission {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->tick_threads = 2;
    c->session.cores = 2;  // whatever this machine has
    c->session.max_sessions = 5;
  }

 protected:
  v1::TickCapacity List() {
    v1::ListSessionsResponse out;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->ListSessions(&ctx, {}, &out).ok());
    return out.capacity();
  }
};

TEST_F(Capacity, SessionsShowTheCostAdmissionCountsAndTheServerItsBudget) {
  v1::TickCapacity c = List();
  EXPECT_EQ(c.live_sessions(), 0);
  EXPECT_EQ(c.used_ms(), 0);
  EXPECT_DOUBLE_EQ(c.budget_ms(), 0.8 * 2 * 20);
  EXPECT_EQ(c.max_sessions(), 5);
  EXPECT_EQ(c.tick_threads(), 2);
  EXPECT_GT(c.physics_estimate_ms(), 0);

  v1::Session a;
  ASSERT_TRUE(Create(&a).ok());
  const v1::Session early = Get(a.id());
  if (early.tick_stats().ticks() < 50) {
    EXPECT_DOUBLE_EQ(early.tick_cost_ms(), 0.7);
  }
  const v1::Session measured = WaitTicks(a.id(), 60);
  ASSERT_GE(measured.tick_stats().ticks(), 60);
  // Admission counts the tick thread's CPU, not the wall time a busy machine
  // stretches: each tick's CPU is at most its wall time, so the percentiles
  // are too (1 µs for the two clocks' rounding).
  const v1::TickStats& ts = measured.tick_stats();
  EXPECT_DOUBLE_EQ(measured.tick_cost_ms(), ts.tick_cpu_p99_ms());
  EXPECT_GT(ts.tick_cpu_p99_ms(), 0);
  EXPECT_LE(ts.tick_cpu_p50_ms(), ts.tick_cpu_p99_ms());
  EXPECT_LE(ts.tick_cpu_p50_ms(), ts.tick_duration_p50_ms() + 0.001);
  EXPECT_LE(ts.tick_cpu_p99_ms(), ts.tick_duration_p99_ms() + 0.001);
  EXPECT_GT(ts.tick_cpu_mean_ms(), 0);
  EXPECT_LE(ts.tick_cpu_mean_ms(), ts.tick_duration_max_ms() + 0.001);
  EXPECT_LE(measured.tick_stats().tick_duration_p50_ms(),
            measured.tick_stats().tick_duration_p99_ms());
  EXPECT_LE(measured.tick_stats().tick_duration_p99_ms(),
            measured.tick_stats().tick_duration_max_ms());
  EXPECT_GT(measured.tick_stats().tick_duration_max_ms(), 0);

  c = List();
  EXPECT_EQ(c.live_sessions(), 1);
  EXPECT_GT(c.used_ms(), 0);
  EXPECT_LT(c.used_ms(), c.budget_ms());

  EndSession(a.id());
  EXPECT_EQ(Get(a.id()).tick_cost_ms(), 0);  // stored, no longer counted
  c = List();
  EXPECT_EQ(c.live_sessions(), 0);
  EXPECT_EQ(c.used_ms(), 0);
}

}  // namespace
}  // namespace democap::e2e

namespace democap::e2e {
namespace {

// More tick threads than cores add no CPU: the budget counts
// min(--tick-threads, cores) x 20 ms x --tick-budget.
class ThreadsPastTheCores : public Admission {
  void ConfigHook(rpc::ServerConfig* c) override {
    c->tick_threads = 8;
    c->session.cores = 2;
    c->session.max_sessions = 0;
  }
};

TEST_F(ThreadsPastTheCores, TheBudgetCountsTheCoresNotTheThreads) {
  v1::ListSessionsResponse out;
  grpc::ClientContext ctx;
  ASSERT_TRUE(sessions_->ListSessions(&ctx, {}, &out).ok());
  EXPECT_EQ(out.capacity().tick_threads(), 8);
  EXPECT_DOUBLE_EQ(out.capacity().budget_ms(), 0.8 * 2 * 20);
}

}  // namespace
}  // namespace democap::e2e
