// The synthetic demonstrator through a real server on loopback: it
// assembles the whole airplane closed-loop on the live state — the three
// pinch mates, then the bolt, picked up lying, turned upright, inserted and
// driven home with the ratchet screwdriver in wrist strokes — and grasps and
// lifts the cube. Every frame it sends passes validation.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <set>

#include "clients/synthetic/demonstrator.h"
#include "tests/e2e/e2e_util.h"

namespace democap::e2e {
namespace {

class SyntheticThroughServer : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
  democap::v1::Session Create(const std::string& assembly) {
    democap::v1::CreateSessionRequest req;
    req.set_assembly(assembly);
    democap::v1::Session s;
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
    return s;
  }
};

TEST_F(SyntheticThroughServer, AssemblesTheAirplaneAndDrivesItsBoltWithTheScrewdriver) {
  const auto s = Create("airplane");
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.tremor_m = 0.0005;
  o.step_timeout_s = 10;
  o.log = [](const std::string& l) { std::fprintf(stderr, "  %s\n", l.c_str()); };
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rejected, 0) << r->first_rejection;
  EXPECT_EQ(r->order, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
  EXPECT_EQ(r->assembled, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
  EXPECT_TRUE(r->skipped.empty()) << r->skipped[0];
  EndSession(s.id());
  std::vector<std::string> assembled;
  int64_t inserted_tick = -1, done_tick = -1;
  double done_advance = 0, last_progress = 0;
  bool progress_monotonic = true, tool_held_while_screwing = true;
  int screwdriver = -1, bolt = -1;
  for (const auto& f : Frames(s.id())) {
    for (int i = 0; i < f.parts_size(); ++i) {
      if (f.parts(i).instance() == "screwdriver") screwdriver = i;
      if (f.parts(i).instance() == "bolt") bolt = i;
      // Never below the table nor further than 1 m from it.
      const auto& p = f.parts(i).pose().position_m();
      EXPECT_GT(p.y(), -0.001) << f.parts(i).instance() << " at tick " << f.tick();
      EXPECT_LT(std::hypot(p.x(), p.z()), 1.0) << f.parts(i).instance();
    }
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_PROGRESS && e.mate() == "bolt") {
        if (inserted_tick < 0) inserted_tick = f.tick();
        progress_monotonic &= e.value() >= last_progress;
        last_progress = e.value();
        // Every advance is the screwdriver's: it is held, the bolt is not.
        if (e.value() > 0 && screwdriver >= 0 && bolt >= 0)
          tool_held_while_screwing &=
              f.parts(screwdriver).grasped_by() != democap::v1::GRASP_HOLDER_NONE &&
              f.parts(bolt).grasped_by() == democap::v1::GRASP_HOLDER_NONE;
      }
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_DONE && e.mate() == "bolt") {
        done_tick = f.tick();
        done_advance = e.value();
      }
    }
  }
  EXPECT_EQ(assembled, (std::vector<std::string>{"bu_bl", "wt_bu", "c_wt", "bolt"}));
  ASSERT_GT(inserted_tick, 0);
  ASSERT_GT(done_tick, inserted_tick);
  EXPECT_NEAR(done_advance, 0.008, 1e-9) << "screwed to the thread length";
  EXPECT_TRUE(progress_monotonic) << "the ratchet never unscrews";
  EXPECT_TRUE(tool_held_while_screwing);

  // Re-simulating the synthetic capture gives it back bit for bit: the
  // server says so, and the new session's stored frames are the same bytes.
  democap::v1::ResimulateRequest rr;
  rr.set_session_id(s.id());
  democap::v1::ResimulateResponse resim;
  grpc::ClientContext rctx;
  auto rst = archive_->Resimulate(&rctx, rr, &resim);
  ASSERT_TRUE(rst.ok()) << rst.error_message();
  EXPECT_TRUE(resim.identical());
  const auto original = Frames(s.id()), again = Frames(resim.new_session_id());
  ASSERT_EQ(again.size(), original.size());
  ASSERT_GT(original.size(), 500u);
  size_t differing = 0;
  for (size_t i = 0; i < original.size(); ++i)
    differing += original[i].SerializeAsString() != again[i].SerializeAsString();
  EXPECT_EQ(differing, 0u) << "of " << original.size() << " frames";
}

// A wrong order: the bolt before the two body halves are joined (the
// airplane's precedence puts it after bu_bl). The planner will not perform
// it; forced through the test hook, the server REFUSES the insertion, the
// demonstrator stops and says so, and nothing is joined.
TEST_F(SyntheticThroughServer, AWrongOrderForcedThroughTheHookIsRefusedAndReported) {
  const auto s = Create("airplane");
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.step_timeout_s = 10;
  o.order = {"bolt", "bu_bl", "wt_bu", "c_wt"};
  auto checked = synthetic::RunDemonstration(channel_, o);
  ASSERT_FALSE(checked.ok());
  EXPECT_EQ(checked.status().code(), Code::kInvalidArgument);
  EXPECT_NE(checked.status().message().find("order[0] 'bolt': must come after mate 'bu_bl'"),
            std::string::npos)
      << checked.status().message();

  o.unchecked_order = true;
  o.log = [](const std::string& l) { std::fprintf(stderr, "  %s\n", l.c_str()); };
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Code::kFailedPrecondition);
  const std::string& msg = r.status().message();
  EXPECT_NE(msg.find("mate bolt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the server REFUSED the join"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not allowed yet by the assembly order"), std::string::npos) << msg;
  EndSession(s.id());

  int refused = 0, joined = 0;
  const auto frames = Frames(s.id());
  ASSERT_FALSE(frames.empty());
  for (const auto& f : frames)
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_REFUSED) {
        ++refused;
        EXPECT_EQ(e.mate(), "bolt");
        EXPECT_EQ(e.part(), "bolt");
        EXPECT_EQ(e.other_part(), "body_lower");
      }
      joined += e.kind() == democap::v1::EVENT_KIND_ASSEMBLED ||
                e.kind() == democap::v1::EVENT_KIND_SCREW_PROGRESS;
    }
  EXPECT_GE(refused, 1);
  EXPECT_EQ(joined, 0) << "the refused bolt was neither inserted nor assembled";
  // Every part ends as its own body.
  std::set<std::string> bodies;
  for (const auto& p : frames.back().parts()) bodies.insert(p.body());
  EXPECT_EQ(bodies.size(), static_cast<size_t>(frames.back().parts_size()));
}

// The cassette: shells, two locks, the release (after both locks) and three
// screws of one class (each after the shells are joined), each screw picked
// up lying, inserted and driven home with the screwdriver, which is pulled
// out along the screw's axis and put back after each.
TEST_F(SyntheticThroughServer, AssemblesTheCassetteInAnOrderItsPrecedenceAllows) {
  const auto s = Create("cassette");
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 3;
  o.tremor_m = 0.0005;
  o.step_timeout_s = 10;
  o.log = [](const std::string& l) { std::fprintf(stderr, "  %s\n", l.c_str()); };
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rejected, 0) << r->first_rejection;
  EXPECT_TRUE(r->skipped.empty());
  EndSession(s.id());
  std::vector<std::string> assembled;
  std::map<std::string, double> screwed;
  for (const auto& f : Frames(s.id()))
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_DONE) screwed[e.mate()] = e.value();
      EXPECT_NE(e.kind(), democap::v1::EVENT_KIND_REFUSED) << e.detail();
    }
  EXPECT_EQ(assembled.size(), 7u);
  EXPECT_EQ(assembled, r->assembled);
  // Precedence, checked here rather than with the planner's own CheckOrder.
  auto pos = [&](const std::string& m) {
    return std::find(assembled.begin(), assembled.end(), m) - assembled.begin();
  };
  EXPECT_LT(pos("lock_l"), pos("release"));
  EXPECT_LT(pos("lock_r"), pos("release"));
  for (const char* screw : {"screw_1", "screw_2", "screw_3"}) {
    EXPECT_LT(pos("top_bottom"), pos(screw)) << screw;
    EXPECT_NEAR(screwed[screw], 0.003, 1e-9) << screw << " to its 3 mm thread length";
  }
}

// The cube, an assembly without mates: picked up, lifted, held, set down
// and let go (the hand opens wider and rises until the server RELEASEs it).
TEST_F(SyntheticThroughServer, GraspsLiftsAndPutsBackTheCube) {
  const auto s = Create("cube");
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.step_timeout_s = 10;
  auto r = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->lifted, (std::vector<std::string>{"cube"}));
  EndSession(s.id());
  double max_y_held = 0;
  int64_t grasp_tick = -1, release_tick = -1;
  const auto frames = Frames(s.id());
  ASSERT_FALSE(frames.empty());
  for (const auto& f : frames) {
    for (const auto& p : f.parts())
      if (p.grasped_by() == democap::v1::GRASP_HOLDER_RIGHT)
        max_y_held = std::max(max_y_held, p.pose().position_m().y());
    for (const auto& e : f.events()) {
      if (e.kind() == democap::v1::EVENT_KIND_GRASP && grasp_tick < 0) grasp_tick = f.tick();
      if (e.kind() == democap::v1::EVENT_KIND_RELEASE) release_tick = f.tick();
    }
  }
  ASSERT_GE(grasp_tick, 0) << "no GRASP";
  EXPECT_GT(release_tick, grasp_tick) << "released after the grasp";
  EXPECT_GT(max_y_held, 0.02 + 0.05);  // lifted by most of the 7 cm clearance
  // Put back: resting on the table (its centre at half its 4 cm height),
  // near where it was picked up, and no longer held.
  const auto& first = frames.front().parts(0).pose().position_m();
  const auto& last = frames.back().parts(0);
  EXPECT_EQ(last.grasped_by(), democap::v1::GRASP_HOLDER_NONE);
  EXPECT_NEAR(last.pose().position_m().y(), 0.02, 0.002);
  EXPECT_LT(std::hypot(last.pose().position_m().x() - first.x(),
                       last.pose().position_m().z() - first.z()),
            0.02);
}

}  // namespace
}  // namespace democap::e2e
