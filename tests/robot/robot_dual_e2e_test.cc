// Two robots from a two-handed capture, through a real server on loopback
// (issue 13, "Done when": the same for kr5-dual with a capture whose left
// and right hands both work; docs/robot-gross-motion.md "Two robots",
// docs/robot-run.md "Two robots"). The synthetic demonstrator with both
// hands captures the airplane (the hand on the part's side of x = 0 does the
// step: wing_top is the left hand's); the plan has steps by both hands; the
// program for kr5-dual gives each robot its hand's steps, with SYNC points of
// equal ids at equal samples on both tracks; its run in the physics scene
// assembles every step with the robot of its hand, no link touches a part or
// the table, every frame carries both robots' joints equal to their
// programs' samples, and at every frame the two robots' links and gripper
// bodies are apart (the test's own FCL check).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "clients/synthetic/demonstrator.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "server/robot/workcell_loader.h"
#include "tests/e2e/e2e_util.h"
#include "tests/robot/corrected_ranges.h"
#include "tests/robot/robot_bodies.h"
#include "tests/robot/workcell_copy.h"

namespace democap::e2e {
namespace {

namespace v1 = democap::v1;

constexpr char kCell[] = "kr5-dual";

// The robot that stands for `hand` in kr5-dual.
std::string RobotOf(v1::HandSide hand) {
  return hand == v1::HAND_SIDE_LEFT ? "kr5-left" : "kr5-right";
}

// The plan steps whose gripper closes on `track` (GRIPPER_CLOSE's step), in order.
std::vector<int> ClosesOf(const v1::RobotTrack& track) {
  std::vector<int> s;
  for (const auto& in : track.instructions())
    if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE) s.push_back(in.step());
  return s;
}

// (sync_id, sample) of every SYNC instruction on `track`, in order.
std::vector<std::pair<int, int64_t>> SyncsOf(const v1::RobotTrack& track) {
  std::vector<std::pair<int, int64_t>> s;
  for (const auto& in : track.instructions())
    if (in.kind() == v1::INSTRUCTION_KIND_SYNC) s.push_back({in.sync_id(), in.sample()});
  return s;
}

class RobotDualE2e : public ServerFixture {
 protected:
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
    CopyShippedWorkcell(kCell, dir_ / "workcells");
    c->workcells_dir = (dir_ / "workcells").string();
  }

  void SetUp() override {
    ServerFixture::SetUp();
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(256 << 20);
    big_ = grpc::CreateCustomChannel(server_->address(), grpc::InsecureChannelCredentials(), args);
    workcells_ = v1::WorkcellService::NewStub(big_);
  }

  // A two-handed capture of `assembly` by the synthetic demonstrator, ended;
  // `demo` gets the demonstrator's report.
  std::string Capture(const std::string& assembly, const std::vector<std::string>& skip,
                      synthetic::DemoReport* demo) {
    v1::Session s;
    v1::CreateSessionRequest req;
    req.set_assembly(assembly);
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
    synthetic::DemoOptions o;
    o.session_id = s.id();
    o.speed = 2;
    o.tremor_m = 0.0005;
    o.seed = 7;
    // Another capture by hand: DEMOCAP_SYNTHETIC_SEED=N (as robot_run_e2e_test).
    if (const char* env = std::getenv("DEMOCAP_SYNTHETIC_SEED")) o.seed = std::atoi(env);
    std::printf("capture seed %d\n", static_cast<int>(o.seed));
    o.step_timeout_s = 10;
    o.hands = synthetic::HandChoice::kBoth;
    o.skip = skip;
    auto run = synthetic::RunDemonstration(channel_, o);
    EXPECT_TRUE(run.ok()) << run.status().ToString();
    if (run.ok()) *demo = *run;
    EndSession(s.id());
    return s.id();
  }

  static std::string Describe(const v1::RobotRunReport& r) {
    std::string s;
    for (const auto& st : r.steps())
      s += "step " + std::to_string(st.step()) + " " + st.mate() + " (" + st.robot() +
           "): " + st.detail() + "\n";
    for (const auto& c : r.collisions())
      s += "collision tick " + std::to_string(c.tick()) + " robot " + c.robot() + " link " +
           c.link() +
           (c.other_robot().empty() ? " part '" + c.part() + "'"
                                    : " robot " + c.other_robot() + " link " + c.other_link()) +
           " step " + std::to_string(c.step()) + " " + v1::SegmentKind_Name(c.segment()) +
           " depth " + std::to_string(c.depth_m() * 1000) + " mm\n";
    return s;
  }

  // The checks of a two-handed capture `session` of `steps` steps on
  // kr5-dual: `left_parts` are carried by the left hand; `label` names it
  // in the printed figures.
  void ExpectTwoRobotsAssembleIt(const std::string& session, int steps,
                                 const std::set<std::string>& left_parts, const std::string& label,
                                 const std::string& cell_name = kCell) {
    // The plan: steps by the left hand and by the right.
    v1::AssemblyPlan plan;
    {
      v1::ExtractPlanRequest req;
      req.set_session_id(session);
      grpc::ClientContext ctx;
      ASSERT_TRUE(archive_->ExtractPlan(&ctx, req, &plan).ok());
    }
    ASSERT_EQ(plan.steps_size(), steps);
    std::map<int, v1::HandSide> hand_of;
    std::vector<int> left_steps, right_steps;
    for (const auto& st : plan.steps()) {
      hand_of[st.index()] = st.hand();
      if (st.hand() == v1::HAND_SIDE_LEFT) left_steps.push_back(st.index());
      if (st.hand() == v1::HAND_SIDE_RIGHT) right_steps.push_back(st.index());
      std::printf("plan step %d %s: %s by the %s hand\n", st.index(), st.mate().c_str(),
                  st.moving_part().c_str(), v1::HandSide_Name(st.hand()).c_str());
    }
    ASSERT_FALSE(left_steps.empty()) << "no step by the left hand";
    ASSERT_FALSE(right_steps.empty()) << "no step by the right hand";
    EXPECT_EQ(static_cast<int>(left_steps.size() + right_steps.size()), steps);
    for (const auto& st : plan.steps()) {
      if (left_parts.count(st.moving_part())) {
        EXPECT_EQ(st.hand(), v1::HAND_SIDE_LEFT) << st.moving_part();
      }
    }

    // The program: each robot its hand's steps, SYNCs equal on both tracks.
    v1::RobotProgram program;
    {
      v1::CompileRobotProgramRequest req;
      req.set_session_id(session);
      req.set_workcell(cell_name);
      grpc::ClientContext ctx;
      auto st = workcells_->CompileRobotProgram(&ctx, req, &program);
      ASSERT_TRUE(st.ok()) << st.error_message();
    }
    ASSERT_EQ(program.robots_size(), 2);
    const v1::RobotTrack& left = program.robots(0);
    const v1::RobotTrack& right = program.robots(1);
    ASSERT_EQ(left.robot(), "kr5-left");
    ASSERT_EQ(right.robot(), "kr5-right");
    ASSERT_EQ(left.samples_size(), right.samples_size());
    EXPECT_EQ(ClosesOf(left), left_steps);
    EXPECT_EQ(ClosesOf(right), right_steps);
    const auto syncs = SyncsOf(left);
    EXPECT_FALSE(syncs.empty());
    EXPECT_EQ(syncs, SyncsOf(right));
    std::set<int> ids;
    for (const auto& s : syncs) ids.insert(s.first);
    EXPECT_EQ(ids.size(), syncs.size()) << "a sync id used twice on one track";
    for (const v1::RobotTrack* t : {&left, &right}) {
      for (const auto& seg : t->segments()) {
        if (seg.kind() == v1::SEGMENT_KIND_GROSS) {
          EXPECT_TRUE(seg.collision_checked()) << t->robot() << ": " << seg.note();
        }
      }
    }

    // The run: every step ASSEMBLED by the robot of its hand, no collision.
    v1::RobotRunReport report;
    {
      v1::RunRobotProgramRequest req;
      req.set_session_id(session);
      req.set_workcell(cell_name);
      grpc::ClientContext ctx;
      auto st = workcells_->RunRobotProgram(&ctx, req, &report);
      ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
    }
    std::printf("%s", Describe(report).c_str());
    ASSERT_EQ(report.steps_size(), steps) << Describe(report);
    for (const auto& s : report.steps()) {
      EXPECT_EQ(s.outcome(), v1::RUN_STEP_OUTCOME_ASSEMBLED) << Describe(report);
      EXPECT_EQ(s.robot(), RobotOf(hand_of[s.step()])) << "step " << s.step();
    }
    EXPECT_EQ(report.collisions_size(), 0) << Describe(report);
    EXPECT_TRUE(report.all_assembled()) << Describe(report);
    EXPECT_EQ(report.workcell(), cell_name);
    EXPECT_EQ(report.program_samples(), left.samples_size());
    std::printf(
        "%s %s: %zu left / %zu right steps, %zu syncs, compile %.3f s, run %.3f s, "
        "%lld samples, %lld ticks, tick p99 %.3f ms max %.3f ms\n",
        cell_name.c_str(), label.c_str(), left_steps.size(), right_steps.size(), syncs.size(),
        report.compile_wall_s(), report.run_wall_s(),
        static_cast<long long>(report.program_samples()), static_cast<long long>(report.ticks()),
        report.tick_p99_ms(), report.tick_max_ms());

    // The run's frames: both robots' joints are their programs' samples, the
    // samples never go back, the last frame is at the tracks' end, and each
    // robot moves (takes more than one configuration) during the run.
    const auto frames = Frames(report.session_id());
    ASSERT_EQ(static_cast<int64_t>(frames.size()), report.ticks());
    std::vector<int64_t> previous(2, 0);
    const std::vector<std::vector<std::pair<int64_t, int64_t>>> ranges = {
        CorrectedRanges(program.robots(0)), CorrectedRanges(program.robots(1))};
    std::vector<std::set<std::vector<double>>> configurations(2);
    for (const auto& f : frames) {
      ASSERT_EQ(f.robots_size(), 2) << "tick " << f.tick();
      for (int r = 0; r < 2; ++r) {
        const auto& j = f.robots(r);
        const auto& track = program.robots(r);
        ASSERT_EQ(j.robot(), track.robot()) << "tick " << f.tick();
        ASSERT_GE(j.program_sample(), previous[r]) << "tick " << f.tick() << " " << j.robot();
        ASSERT_LT(j.program_sample(), track.samples_size());
        previous[r] = j.program_sample();
        const auto& sample = track.samples(static_cast<int>(j.program_sample()));
        ASSERT_EQ(j.position_size(), sample.position_size());
        // Exactly the program's, except inside the insertions the run's
        // controller corrects (closed loop: within 0.05 rad there; near the
        // reach boundary a few mm take more than elsewhere: kr5-dual's
        // screw_3, 10 mm of reach margin, took 0.0217 rad for 2.96 mm).
        const bool inside = std::any_of(ranges[r].begin(), ranges[r].end(), [&](const auto& x) {
          return j.program_sample() >= x.first && j.program_sample() <= x.second;
        });
        for (int k = 0; k < j.position_size(); ++k) {
          if (inside)
            ASSERT_NEAR(j.position(k), sample.position(k), 0.05)
                << "tick " << f.tick() << " " << j.robot() << " joint " << k;
          else
            ASSERT_EQ(j.position(k), sample.position(k))
                << "tick " << f.tick() << " " << j.robot() << " joint " << k;
        }
        configurations[r].insert({j.position().begin(), j.position().end()});
      }
      // The tracks are time-aligned: both robots at the same sample.
      ASSERT_EQ(f.robots(0).program_sample(), f.robots(1).program_sample()) << "tick " << f.tick();
    }
    for (int r = 0; r < 2; ++r) {
      EXPECT_EQ(previous[r], program.robots(r).samples_size() - 1) << program.robots(r).robot();
      EXPECT_GT(configurations[r].size(), 100u) << program.robots(r).robot() << " hardly moved";
    }

    // The robots never touch each other in the run: the engine reported no
    // robot–robot collision (above), and at every frame's joints the test's
    // own FCL bodies of kr5-left and of kr5-right are apart.
    auto cell = robot::LoadWorkcellFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/" +
                                          cell_name);
    ASSERT_TRUE(cell.ok()) << cell.status().ToString();
    TestRobotBodies a = MakeTestRobotBodies(**cell, 0);
    TestRobotBodies b = MakeTestRobotBodies(**cell, 1);
    auto q = [](const v1::RobotJointState& j) {
      Eigen::VectorXd v(j.position_size());
      for (int k = 0; k < v.size(); ++k) v[k] = j.position(k);
      return v;
    };
    ASSERT_GT(a.bodies.size(), 2u) << "no link meshes";
    // The check finds a touch: kr5-right's bodies where kr5-left's are.
    {
      const auto poses = (*cell)->robots[0].LinkPoses(q(frames[0].robots(0)));
      a.Place(poses);
      b.Place(poses);
      EXPECT_FALSE(TouchingBodies(a, b).empty());
    }
    for (const auto& f : frames) {
      a.Place((*cell)->robots[0].LinkPoses(q(f.robots(0))));
      b.Place((*cell)->robots[1].LinkPoses(q(f.robots(1))));
      const auto touching = TouchingBodies(a, b);
      ASSERT_TRUE(touching.empty())
          << "tick " << f.tick() << ": kr5-left " << touching.begin()->first
          << " touches kr5-right " << touching.begin()->second;
    }
    // The run's engine checked them against each other at every control
    // cycle (and found nothing, as the collisions above say).
    EXPECT_EQ(report.robot_contact_cycles(), report.ticks() * 5);
  }

  std::shared_ptr<grpc::Channel> big_;
  std::unique_ptr<v1::WorkcellService::Stub> workcells_;
};

// The airplane's three pinch mates captured with both hands (the bolt left
// out: its insertion slips in some single-robot runs too, docs/robot-run.md
// "The whole airplane"; it is a right-hand step either way).
TEST_F(RobotDualE2e, TwoHandedAirplaneRunsOnBothRobotsEveryStepAssembled) {
  synthetic::DemoReport demo;
  const std::string session = Capture("airplane", {"bolt"}, &demo);
  ASSERT_FALSE(HasFailure());
  EXPECT_EQ(demo.assembled, std::vector<std::string>({"bu_bl", "wt_bu", "c_wt"}));

  ExpectTwoRobotsAssembleIt(session, 3, {"wing_top"}, "airplane");
}

// The cassette with both hands: its screws lie at x < 0 (the left hand's),
// the locks, the release and the top shell at x >= 0 (the right's). (With
// kr5-left at x = -0.38, kr5-dual's first placement, it reached no grip of
// screw_1's head.) Every step ASSEMBLED by its hand's robot, no collision: 3 captures
// in a row (seeds 7, 11, 23) once a lying screw no longer crept on the table
// (scene_world.cc ContactIslands: before, it stayed awake in one island with
// whatever part moved, crept 2.3 mm and was gripped off its grip).
TEST_F(RobotDualE2e, TwoHandedCassetteRunsOnBothRobots) {
  synthetic::DemoReport demo;
  const std::string session = Capture("cassette", {}, &demo);
  ASSERT_FALSE(HasFailure());
  ExpectTwoRobotsAssembleIt(session, static_cast<int>(demo.assembled.size()),
                            {"screw_1", "screw_2", "screw_3"}, "cassette");
}

// The whole airplane with both hands (the bolt by the right hand, driven by
// the spindle). Enabled after five captures in a row passed (seeds 7, 11,
// 23, 42, 99; docs/robot-run.md "Two robots").
TEST_F(RobotDualE2e, TwoHandedWholeAirplaneRunsOnBothRobots) {
  synthetic::DemoReport demo;
  const std::string session = Capture("airplane", {}, &demo);
  ASSERT_FALSE(HasFailure());
  ExpectTwoRobotsAssembleIt(session, 4, {"wing_top"}, "whole airplane");
}

}  // namespace
}  // namespace democap::e2e
