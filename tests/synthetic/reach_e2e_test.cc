// A workspace beyond reach (issue 14): the `reach` assembly's blocks start
// more than 1 m from their base. The synthetic demonstrator, in a session
// with a hand mapping, carries them across in velocity control with its
// tracked hand inside a 0.4 m box, places them in position control; through
// a real server every mate is ASSEMBLED, the plan (RPC and `democap plan`)
// has both steps, its key poses the virtual hand's, and Resimulate gives
// the capture back bit for bit. On failure it prints the hand's trace.
#include <array>
#include <cmath>
#include <cstdio>
#include <map>

#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include "clients/synthetic/demonstrator.h"
#include "server/core/transforms.h"
#include "tests/e2e/e2e_util.h"

namespace democap::e2e {
namespace {

class ReachThroughServer : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  }
};

TEST_F(ReachThroughServer, BlocksCarriedBeyondReachInVelocityControlAreAssembled) {
  democap::v1::CreateSessionRequest req;
  req.set_assembly("reach");
  req.mutable_hand_mapping();  // the defaults
  democap::v1::Session s;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.step_timeout_s = 10;
  o.log = [](const std::string& l) { std::fprintf(stderr, "  %s\n", l.c_str()); };
  auto r = synthetic::RunDemonstration(channel_, o);
  if (!r.ok()) {  // the last 18 s of the hand, every 10th tick
    EndSession(s.id());
    const auto fr = Frames(s.id());
    for (size_t i = fr.size() > 900 ? fr.size() - 900 : 0; i < fr.size(); i += 10) {
      const auto& f = fr[i];
      if (f.hands_size() == 0) continue;
      const auto& hs = f.hands(0);
      std::string held;
      for (const auto& p : f.parts())
        if (p.grasped_by()) held += p.instance() + " ";
      std::fprintf(
          stderr, "tick %lld mode %d dist %.3f virt %.3f %.3f %.3f trk %.3f %.3f %.3f held %s\n",
          (long long)f.tick(), hs.mode(), hs.target_distance_m(), hs.hand().palm_position_m().x(),
          hs.hand().palm_position_m().y(), hs.hand().palm_position_m().z(),
          hs.tracked().palm_position_m().x(), hs.tracked().palm_position_m().y(),
          hs.tracked().palm_position_m().z(), held.c_str());
    }
  }
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->rejected, 0) << r->first_rejection;
  EXPECT_EQ(r->assembled, (std::vector<std::string>{"b1_base", "b2_b1"}));
  EXPECT_GE(r->velocity_moves, 4);  // to each block and back, at least
  EndSession(s.id());

  const auto frames = Frames(s.id());
  Eigen::AlignedBox3d tracked, virtual_box;
  std::vector<std::string> assembled;
  int velocity_ticks = 0;
  for (const auto& f : frames) {
    for (const auto& hs : f.hands()) {
      ASSERT_TRUE(hs.has_tracked()) << "tick " << f.tick();
      tracked.extend(core::ToEigen(hs.tracked().palm_position_m()));
      virtual_box.extend(core::ToEigen(hs.hand().palm_position_m()));
      velocity_ticks += hs.mode() == democap::v1::HAND_CONTROL_MODE_VELOCITY;
    }
    for (const auto& e : f.events())
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled.push_back(e.mate());
  }
  EXPECT_EQ(assembled, (std::vector<std::string>{"b1_base", "b2_b1"}));
  const Eigen::Vector3d t = tracked.sizes(), v = virtual_box.sizes();
  std::fprintf(stderr,
               "  tracked palms within %.3f x %.3f x %.3f m, virtual %.3f x %.3f x %.3f m\n", t.x(),
               t.y(), t.z(), v.x(), v.y(), v.z());
  EXPECT_LT(t.maxCoeff(), 0.4);  // the tracked hand never left a 0.4 m box
  EXPECT_GT(v.x(), 0.9);         // while the virtual hand crossed the table
  EXPECT_GT(velocity_ticks, 100);

  // The plan comes from the virtual hands: both steps, in order.
  democap::v1::ExtractPlanRequest pr;
  pr.set_session_id(s.id());
  democap::v1::AssemblyPlan plan;
  {
    grpc::ClientContext ctx;
    auto st = archive_->ExtractPlan(&ctx, pr, &plan);
    ASSERT_TRUE(st.ok()) << st.error_message();
  }
  ASSERT_EQ(plan.steps_size(), 2);
  EXPECT_EQ(plan.steps(0).mate(), "b1_base");
  EXPECT_EQ(plan.steps(1).mate(), "b2_b1");
  EXPECT_EQ(plan.steps(0).moving_part(), "block_1");
  {  // `democap plan` of it: the same steps.
    const std::string cmd = std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap plan " +
                            s.id() + " -o - --server " + server_->address();
    std::string json;
    FILE* p = popen(cmd.c_str(), "r");
    ASSERT_NE(p, nullptr);
    std::array<char, 4096> buf;
    while (size_t n = fread(buf.data(), 1, buf.size(), p)) json.append(buf.data(), n);
    ASSERT_EQ(pclose(p), 0) << cmd;
    democap::v1::AssemblyPlan cli;
    ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(json, &cli).ok())
        << json.substr(0, 200);
    ASSERT_EQ(cli.steps_size(), plan.steps_size());
    for (int i = 0; i < plan.steps_size(); ++i) {
      EXPECT_EQ(cli.steps(i).mate(), plan.steps(i).mate());
      EXPECT_EQ(cli.steps(i).moving_part(), plan.steps(i).moving_part());
      EXPECT_EQ(cli.steps(i).assembled_tick(), plan.steps(i).assembled_tick());
      EXPECT_EQ(cli.steps(i).grasp().tick(), plan.steps(i).grasp().tick());
    }
  }

  // Its key poses are the virtual hand's (what the scene applied), not the
  // tracked one's: the gross motions' ends are the virtual palm at their
  // ticks, and there the tracked palm is more than 0.5 m away; the grasp's
  // palm in the part's frame puts the palm on the virtual one too.
  std::map<int64_t, const democap::v1::Frame*> at;
  for (const auto& f : frames) at[f.tick()] = &f;
  const auto palm_at = [&](int64_t tick, bool of_tracked) -> Eigen::Vector3d {
    const auto it = at.find(tick);
    if (it == at.end() || it->second->hands_size() == 0) return Eigen::Vector3d::Constant(NAN);
    const auto& hs = it->second->hands(0);
    return core::ToEigen((of_tracked ? hs.tracked() : hs.hand()).palm_position_m());
  };
  const auto position = [](const democap::v1::Transform4x4& T) {
    return Eigen::Vector3d(T.m(3), T.m(7), T.m(11));
  };
  double farthest_from_tracked = 0;
  for (const auto& step : plan.steps()) {
    for (const auto* g : {&step.gross_approach_a(), &step.gross_approach_a_to_b()}) {
      for (const auto& [tick, T] : {std::pair{g->start_tick(), &g->t_world_start()},
                                    std::pair{g->goal_tick(), &g->t_world_goal()}}) {
        SCOPED_TRACE(step.mate() + " tick " + std::to_string(tick));
        EXPECT_LT((position(*T) - palm_at(tick, false)).norm(), 1e-6);
        farthest_from_tracked =
            std::max(farthest_from_tracked, (position(*T) - palm_at(tick, true)).norm());
      }
    }
    const auto it = at.find(step.grasp().tick());
    ASSERT_NE(it, at.end());
    Eigen::Isometry3d T_world_part = Eigen::Isometry3d::Identity();
    for (const auto& p : it->second->parts())
      if (p.instance() == step.grasp().part()) T_world_part = core::ToEigen(p.pose());
    const Eigen::Vector3d grasp_palm = T_world_part * position(step.grasp().t_part_palm());
    EXPECT_LT((grasp_palm - palm_at(step.grasp().tick(), false)).norm(), 1e-6) << step.mate();
    EXPECT_GT((grasp_palm - palm_at(step.grasp().tick(), true)).norm(), 0.3) << step.mate();
  }
  std::fprintf(stderr, "  plan key poses: up to %.3f m from the tracked palm\n",
               farthest_from_tracked);
  EXPECT_GT(farthest_from_tracked, 0.5);

  democap::v1::ResimulateRequest rr;
  rr.set_session_id(s.id());
  democap::v1::ResimulateResponse resim;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->Resimulate(&ctx, rr, &resim).ok());
  }
  EXPECT_TRUE(resim.identical()) << resim.first_difference_tick() << ": "
                                 << resim.first_difference();
  const auto again = Frames(resim.new_session_id());
  ASSERT_EQ(again.size(), frames.size());
  size_t differing = 0;
  for (size_t i = 0; i < frames.size(); ++i)
    differing += frames[i].SerializeAsString() != again[i].SerializeAsString();
  EXPECT_EQ(differing, 0u);
}

}  // namespace
}  // namespace democap::e2e
