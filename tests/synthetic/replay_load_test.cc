// democap-loadgen --replay (tests/bench/replay_load.h) through a real server
// on loopback: a synthetic capture's applied samples, streamed again at their
// ticks into two new sessions, assemble on the same ticks as the original; a
// replay of a tampered capture is found to differ; a missing session is named.
#include <gtest/gtest.h>

#include "clients/synthetic/demonstrator.h"
#include "tests/bench/replay_load.h"
#include "tests/e2e/e2e_util.h"

namespace democap::e2e {
namespace {

class ReplayLoad : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_F(ReplayLoad, ReplaysAssembleAsTheOriginalAndATamperedCaptureDiffers) {
  democap::v1::CreateSessionRequest req;
  req.set_assembly("airplane");
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.skip = {"wt_bu", "c_wt", "bolt"};
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->assembled, (std::vector<std::string>{"bu_bl"}));
  EndSession(s.id());
  // Restarted: the capture's file is closed (checkpointed), as a stopped
  // station's would be; the replays go into the same, reopened server.
  server_.reset();
  StartServer();

  const std::string db = (dir_ / "democap.db").string();
  auto sources = bench::LoadReplaySources(db, {std::stoll(s.id())}, (dir_ / "scratch").string());
  ASSERT_TRUE(sources.ok()) << sources.status().ToString();
  ASSERT_EQ(sources->size(), 1u);
  const bench::ReplaySource& src = sources->front();
  ASSERT_EQ(src.assembled.size(), 1u);
  EXPECT_EQ(src.assembled[0].second, "bu_bl");
  EXPECT_GT(src.applied.size(), 100u);
  EXPECT_EQ(src.ticks_with_two_samples, 0);

  bench::ReplayOptions options;
  options.address = server_->address();
  options.sessions = 2;
  EXPECT_EQ(bench::RunReplay(*sources, options), 0);

  // The hand leaves after a third of its samples: nothing is assembled, so
  // the replay differs from its original.
  auto tampered = *sources;
  tampered[0].applied.resize(tampered[0].applied.size() / 3);
  options.sessions = 1;
  EXPECT_EQ(bench::RunReplay(tampered, options), 3);

  auto missing = bench::LoadReplaySources(db, {999}, (dir_ / "scratch2").string());
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), Code::kNotFound);
  EXPECT_NE(missing.status().message().find("session 999"), std::string::npos)
      << missing.status().message();
}

}  // namespace
}  // namespace democap::e2e
