// Issue "synthetic demonstrator": every valid order of the airplane
// completes through a real server on loopback. The airplane's four mates
// (bolt after bu_bl) have 12 valid orders; a seeded sample of 5 distinct ones
// (PlanOrder random with seeds 1, 2, ...: the first 5 distinct orders) runs
// here, each as its own test, at speed 3 with 1 mm of tremor: all mates
// ASSEMBLED in the order asked, the bolt screwed to its thread length,
// precedence respected, no part below the table or further than 1 m away.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "clients/synthetic/demonstrator.h"
#include "clients/synthetic/planner.h"
#include "tests/e2e/e2e_util.h"

namespace democap::e2e {
namespace {

class AirplaneOrder : public ServerFixture, public ::testing::WithParamInterface<int> {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_P(AirplaneOrder, Completes) {
  democap::v1::Assembly airplane;
  {
    grpc::ClientContext ctx;
    democap::v1::GetAssemblyRequest req;
    req.set_name("airplane");
    ASSERT_TRUE(sessions_->GetAssembly(&ctx, req, &airplane).ok());
  }
  auto model = synthetic::FromAssemblyProto(airplane);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  std::vector<std::vector<std::string>> orders;
  for (uint64_t seed = 1; orders.size() < 5 && seed < 1000; ++seed) {
    auto o = synthetic::PlanOrder(*model, {{}, true, seed});
    ASSERT_TRUE(o.ok());
    if (std::find(orders.begin(), orders.end(), *o) == orders.end()) orders.push_back(*o);
  }
  ASSERT_EQ(orders.size(), 5u);
  const std::vector<std::string> order = orders[static_cast<size_t>(GetParam())];
  std::string joined;
  for (const auto& m : order) joined += (joined.empty() ? "" : ",") + m;
  SCOPED_TRACE("order " + joined);

  democap::v1::CreateSessionRequest creq;
  creq.set_assembly("airplane");
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, creq, &s).ok());
  }
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.order = order;
  o.speed = 3;
  o.tremor_m = 0.001;
  o.seed = static_cast<uint64_t>(GetParam()) + 1;
  o.step_timeout_s = 10;
  o.log = [](const std::string& l) { std::fprintf(stderr, "  %s\n", l.c_str()); };
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rejected, 0) << r->first_rejection;
  EXPECT_EQ(r->assembled, order);
  EndSession(s.id());

  std::vector<std::string> assembled;
  double screwed_m = 0;
  for (const auto& f : Frames(s.id())) {
    for (const auto& p : f.parts()) {
      const auto& x = p.pose().position_m();
      ASSERT_GT(x.y(), -0.001) << p.instance() << " below the table at tick " << f.tick();
      ASSERT_LT(std::hypot(x.x(), x.z()), 1.0) << p.instance() << " at tick " << f.tick();
    }
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_DONE) screwed_m = e.value();
      EXPECT_NE(e.kind(), democap::v1::EVENT_KIND_REFUSED) << e.detail();
    }
  }
  EXPECT_EQ(assembled, order) << "ASSEMBLED events in the order performed";
  EXPECT_TRUE(synthetic::CheckOrder(*model, assembled).ok()) << "precedence respected";
  EXPECT_NEAR(screwed_m, 0.008, 1e-9) << "the bolt screwed to its thread length";
}

INSTANTIATE_TEST_SUITE_P(SeededSample, AirplaneOrder, ::testing::Range(0, 5));

}  // namespace
}  // namespace democap::e2e
