// Proof by execution through a real server on loopback (issue 13 item 4,
// docs/robot-run.md): a synthetic capture's program for kr5-cell run in the
// physics scene assembles every step with no link touching a part or the
// table; the run's stored frames carry each robot's joints equal to the
// program's samples; the run's session names its source and workcell; with
// a strict 2 mm / 5° mate the program assembles every pinch step (it ends
// each at the CAD pose, the run's controller corrects each motion into a
// mate by the parts' measured offsets) and the test hook that moves one
// step's fine segment by 5 mm makes that step MISSED by about 5 mm; the
// whole airplane, bolt included, and the cassette, screws included,
// assemble with the shipped and the strict mate; `democap robot run` prints the
// report.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <thread>

#include <Eigen/Core>

#include "clients/synthetic/demonstrator.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "server/robot/workcell_spec.h"
#include "tests/e2e/e2e_util.h"
#include "tests/robot/corrected_ranges.h"

namespace democap::e2e {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;

class RobotRunE2e : public ServerFixture {
 protected:
  // kr5-cell with absolute paths, as robot_program_e2e_test does.
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
    const fs::path src = fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells/kr5-cell";
    auto spec = robot::ReadWorkcellSpec(src.string());
    ASSERT_TRUE(spec.ok()) << spec.status().ToString();
    for (auto& r : *spec->mutable_robots())
      r.set_urdf(fs::absolute(src / r.urdf()).lexically_normal().string());
    for (auto& o : *spec->mutable_obstacles())
      if (o.has_mesh()) o.set_mesh(fs::absolute(src / o.mesh()).lexically_normal().string());
    std::string text;
    ASSERT_TRUE(google::protobuf::TextFormat::PrintToString(*spec, &text));
    fs::create_directories(dir_ / "workcells" / "kr5-cell");
    std::ofstream(dir_ / "workcells" / "kr5-cell" / robot::kWorkcellFile) << text;
    c->workcells_dir = (dir_ / "workcells").string();
  }

  void SetUp() override {
    ServerFixture::SetUp();
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(256 << 20);
    big_ = grpc::CreateCustomChannel(server_->address(), grpc::InsecureChannelCredentials(), args);
    workcells_ = v1::WorkcellService::NewStub(big_);
  }

  // A capture of `assembly` by the synthetic demonstrator, ended.
  std::string Capture(const std::string& assembly, const std::vector<std::string>& skip = {}) {
    v1::Session s;
    v1::CreateSessionRequest req;
    req.set_assembly(assembly);
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
    synthetic::DemoOptions o;
    o.session_id = s.id();
    o.speed = 2;
    o.tremor_m = 0.0005;
    // Another capture by hand: DEMOCAP_SYNTHETIC_SEED=N (docs/robot-run.md
    // "Figures" sweeps it); CI runs seed 7.
    o.seed = 7;
    if (const char* env = std::getenv("DEMOCAP_SYNTHETIC_SEED")) o.seed = std::atoi(env);
    o.step_timeout_s = 10;
    o.skip = skip;
    auto run = synthetic::RunDemonstration(channel_, o);
    EXPECT_TRUE(run.ok()) << run.status().ToString();
    EndSession(s.id());
    return s.id();
  }

  grpc::Status Run(const std::string& session, v1::RobotRunReport* out,
                   const v1::FineSegmentOffset* offset = nullptr, double mate_radius_m = 0,
                   double mate_angle_deg = 0) {
    v1::RunRobotProgramRequest req;
    req.set_session_id(session);
    req.set_workcell("kr5-cell");
    req.set_mate_radius_m(mate_radius_m);
    req.set_mate_angle_deg(mate_angle_deg);
    if (offset) *req.mutable_test_offset() = *offset;
    grpc::ClientContext ctx;
    return workcells_->RunRobotProgram(&ctx, req, out);
  }

  static std::string Describe(const v1::RobotRunReport& r) {
    std::string s;
    for (const auto& st : r.steps())
      s += "step " + std::to_string(st.step()) + " " + st.mate() + ": " + st.detail() + "\n";
    for (const auto& c : r.collisions())
      s += "collision tick " + std::to_string(c.tick()) + " link " + c.link() + " part '" +
           c.part() + "' step " + std::to_string(c.step()) + " " +
           v1::SegmentKind_Name(c.segment()) + " depth " + std::to_string(c.depth_m() * 1000) +
           " mm\n";
    return s;
  }

  static void ExpectEveryStepAssembled(const v1::RobotRunReport& r, size_t steps) {
    ASSERT_EQ(static_cast<size_t>(r.steps_size()), steps) << Describe(r);
    for (const auto& s : r.steps()) {
      EXPECT_EQ(s.outcome(), v1::RUN_STEP_OUTCOME_ASSEMBLED) << Describe(r);
      EXPECT_GE(s.tick(), 0);
    }
    // No collision at all, except (reported, printed) in gross segments the
    // compile has not collision-checked yet: once the C-space planner's
    // checked segments land, none is allowed anywhere.
    int unchecked = 0;
    for (const auto& c : r.collisions()) {
      if (c.segment() == v1::SEGMENT_KIND_GROSS && !c.collision_checked()) {
        ++unchecked;
        std::printf(
            "collision in an unchecked gross segment: tick %lld link %s with '%s' "
            "(step %d), %.2f mm\n",
            static_cast<long long>(c.tick()), c.link().c_str(), c.part().c_str(), c.step(),
            c.depth_m() * 1000);
        continue;
      }
      ADD_FAILURE() << "collision outside an unchecked gross segment\n" << Describe(r);
    }
    EXPECT_EQ(r.all_assembled(), unchecked == 0) << Describe(r);
  }

  // "insertion corrected by X mm / Y deg" in a step's detail: X (mm), or -1.
  static double CorrectionMm(const v1::RunStepReport& s) {
    const auto at = s.detail().find("insertion corrected by ");
    if (at == std::string::npos) return -1;
    return std::atof(s.detail().c_str() + at + 23);
  }

  std::shared_ptr<grpc::Channel> big_;
  std::unique_ptr<v1::WorkcellService::Stub> workcells_;

  // `democap ARGS --server ...`: exit code and output.
  std::pair<int, std::string> Democap(const std::string& args) {
    const std::string cmd = std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap " + args +
                            " --server " + server_->address() + " 2>&1";
    std::string out;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return {-1, "popen failed"};
    std::array<char, 512> buf;
    while (fgets(buf.data(), buf.size(), p)) out += buf.data();
    const int status = pclose(p);
    return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
  }
};

// The airplane's three pinch mates (the bolt left out; the whole airplane
// is the test below).
TEST_F(RobotRunE2e, AirplaneRunAssemblesEveryStepAndItsFramesAreTheProgram) {
  const std::string session = Capture("airplane", {"bolt"});
  v1::RobotRunReport report;
  {
    auto st = Run(session, &report);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  }
  ExpectEveryStepAssembled(report, 3);
  EXPECT_EQ(report.robot_run_of(), session);
  EXPECT_EQ(report.workcell(), "kr5-cell");
  EXPECT_GT(report.ticks(), report.program_samples() / 5);
  std::printf("airplane: compile %.3f s, run %.3f s, %lld ticks, tick p99 %.3f ms max %.3f ms\n",
              report.compile_wall_s(), report.run_wall_s(), static_cast<long long>(report.ticks()),
              report.tick_p99_ms(), report.tick_max_ms());

  // The run's session: stored, ended, naming its source and workcell.
  {
    v1::GetSessionRequest req;
    req.set_id(report.session_id());
    v1::Session s;
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->GetSession(&ctx, req, &s).ok());
    EXPECT_EQ(s.status(), v1::SESSION_STATUS_ENDED);
    EXPECT_EQ(s.robot_run_of(), session);
    EXPECT_EQ(s.workcell(), "kr5-cell");
    EXPECT_EQ(s.frame_count(), report.ticks());
  }
  // Every step's motion into its mate was measured and corrected by the
  // run's controller, by less than the 5 mm bound.
  for (const auto& s : report.steps()) {
    EXPECT_GE(CorrectionMm(s), 0) << s.detail();
    EXPECT_LT(CorrectionMm(s), 5) << s.detail();
  }
  // Its frames: every robot's joints are its program's sample outside the
  // corrected insertions and within 0.02 rad of it inside them, the samples
  // never go back and the last frame is at the track's end.
  v1::RobotProgram program;
  {
    v1::CompileRobotProgramRequest req;
    req.set_session_id(session);
    req.set_workcell("kr5-cell");
    grpc::ClientContext ctx;
    ASSERT_TRUE(workcells_->CompileRobotProgram(&ctx, req, &program).ok());
  }
  const auto frames = Frames(report.session_id());
  ASSERT_EQ(static_cast<int64_t>(frames.size()), report.ticks());
  const auto ranges = CorrectedRanges(program.robots(0));
  ASSERT_EQ(ranges.size(), 3u);
  int64_t previous = 0, corrected = 0;
  for (const auto& f : frames) {
    ASSERT_EQ(f.robots_size(), program.robots_size()) << "tick " << f.tick();
    const auto& j = f.robots(0);
    const auto& track = program.robots(0);
    ASSERT_EQ(j.robot(), track.robot());
    ASSERT_GE(j.program_sample(), previous) << "tick " << f.tick();
    ASSERT_LT(j.program_sample(), track.samples_size());
    previous = j.program_sample();
    const auto& sample = track.samples(static_cast<int>(j.program_sample()));
    ASSERT_EQ(j.position_size(), sample.position_size());
    const bool inside = std::any_of(ranges.begin(), ranges.end(), [&](const auto& r) {
      return j.program_sample() >= r.first && j.program_sample() <= r.second;
    });
    bool differs = false;
    for (int k = 0; k < j.position_size(); ++k) {
      if (inside)
        ASSERT_NEAR(j.position(k), sample.position(k), 0.02)
            << "tick " << f.tick() << " joint " << k;
      else
        ASSERT_EQ(j.position(k), sample.position(k)) << "tick " << f.tick() << " joint " << k;
      differs = differs || j.position(k) != sample.position(k);
    }
    corrected += differs;
  }
  EXPECT_GT(corrected, 0) << "no frame inside a corrected insertion differs from the program";
  EXPECT_EQ(previous, program.robots(0).samples_size() - 1);

  // A strict mate (2 mm / 5°, a fifth of the catalog's 1 cm / 10°): the
  // program ends each assembling motion at the CAD pose, so it assembles
  // without the snap's help. The test hook moves the last step 5 mm: with
  // the catalog's 1 cm radius the snap would close that, so the miss run is
  // strict too, and reports the step MISSED by about 5 mm.
  const int last = 2;
  v1::RobotRunReport strict, missed;
  {
    auto st = Run(session, &strict, nullptr, 0.002, 5);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  }
  ExpectEveryStepAssembled(strict, 3);
  // (Each step's miss figures are the tick before the mate was made: the
  // part then still approached, a few mm out of the 2 mm sphere.)
  for (const auto& s : strict.steps()) {
    std::printf(
        "strict: step %d %s ASSEMBLED, %.3f mm / %.2f deg (y) / %.2f deg (z) off the tick before\n",
        s.step(), s.mate().c_str(), s.miss_distance_m() * 1000, s.miss_beta_deg(),
        s.miss_gamma_deg());
  }
  v1::FineSegmentOffset offset;
  offset.set_step(report.steps(last).step());
  offset.mutable_offset_m()->set_x(0.005);
  {
    auto st = Run(session, &missed, &offset, 0.002, 5);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  }
  ASSERT_EQ(strict.steps_size(), 3) << Describe(strict);
  ASSERT_EQ(missed.steps_size(), 3) << Describe(missed);
  const auto& plain = strict.steps(last);
  const auto& moved = missed.steps(last);
  EXPECT_EQ(moved.outcome(), v1::RUN_STEP_OUTCOME_MISSED) << Describe(missed);
  EXPECT_NE(moved.detail().find("missed " + moved.mate() + " by"), std::string::npos)
      << moved.detail();
  const Eigen::Vector3d e_plain(plain.miss_offset_m().x(), plain.miss_offset_m().y(),
                                plain.miss_offset_m().z());
  const Eigen::Vector3d e_moved(moved.miss_offset_m().x(), moved.miss_offset_m().y(),
                                moved.miss_offset_m().z());
  EXPECT_NEAR((e_moved - e_plain).norm(), 0.005, 0.001) << Describe(strict) << Describe(missed);
  EXPECT_NEAR(moved.miss_distance_m(), e_moved.norm(), 1e-9);
  EXPECT_NEAR(moved.miss_distance_m(), 0.005, 0.001) << Describe(missed);
  EXPECT_FALSE(missed.all_assembled());
  // The correction is the parts' measured offset, not the program's miss:
  // the offset run's is the plain run's (the same parts), not 5 mm.
  ASSERT_GE(CorrectionMm(moved), 0) << moved.detail();
  EXPECT_NEAR(CorrectionMm(moved), CorrectionMm(plain), 0.5) << moved.detail() << "\n"
                                                             << plain.detail();
  std::printf(
      "offset 5 mm: step %d missed by %.2f mm (as compiled, %.2f mm off); |e' - e| %.2f mm; "
      "e' (%.2f, %.2f, %.2f) mm, e (%.2f, %.2f, %.2f) mm\n",
      moved.step(), moved.miss_distance_m() * 1000, plain.miss_distance_m() * 1000,
      (e_moved - e_plain).norm() * 1000, e_moved.x() * 1000, e_moved.y() * 1000, e_moved.z() * 1000,
      e_plain.x() * 1000, e_plain.y() * 1000, e_plain.z() * 1000);

  // The CLI: the report, exit 0; the run's session shows its source.
  auto [rc, out] = Democap("robot run " + session + " --workcell kr5-cell");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("of session " + session + " in kr5-cell"), std::string::npos) << out;
  EXPECT_NE(out.find("ASSEMBLED"), std::string::npos) << out;
  auto [show_rc, show] = Democap("session show " + report.session_id());
  EXPECT_EQ(show_rc, 0) << show;
  EXPECT_NE(show.find("robot run:  of session " + session + " in workcell kr5-cell"),
            std::string::npos)
      << show;
}

// --realtime: the run is a live session, paced at 50 Hz, that a viewer
// subscribes to and sees the robot move in; it ends as the offline run does.
TEST_F(RobotRunE2e, RealtimeRunIsALiveSessionViewersWatch) {
  const std::string session = Capture("airplane", {"bolt", "wt_bu", "c_wt"});
  v1::RobotRunReport report;
  grpc::Status status;
  std::thread runner([&] {
    v1::RunRobotProgramRequest req;
    req.set_session_id(session);
    req.set_workcell("kr5-cell");
    req.set_realtime(true);
    grpc::ClientContext ctx;
    status = workcells_->RunRobotProgram(&ctx, req, &report);
  });
  // The live run's session, found by its source. It appears after the
  // compile, which takes seconds on a loaded machine: up to 60 s.
  std::string live;
  for (int i = 0; i < 6000 && live.empty(); ++i) {
    v1::ListSessionsRequest req;
    req.set_status(v1::SESSION_STATUS_LIVE);
    v1::ListSessionsResponse resp;
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->ListSessions(&ctx, req, &resp).ok());
    for (const auto& s : resp.sessions())
      if (s.robot_run_of() == session && s.workcell() == "kr5-cell") live = s.id();
    if (live.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (live.empty()) {
    runner.join();  // the run ends by itself; a joinable thread must not be left behind
    FAIL() << "no live run session of " << session << "; the run: " << status.error_message();
  }
  // Subscribe; UNAVAILABLE while the run's session is stored but not yet
  // ticking (the row is written first) is retried.
  std::set<int64_t> samples;
  grpc::Status sub;
  for (int attempt = 0; attempt < 200 && samples.size() < 20; ++attempt) {
    v1::SubscribeRequest req;
    req.set_session_id(live);
    grpc::ClientContext ctx;
    auto reader = viewer_->Subscribe(&ctx, req);
    v1::SceneUpdate u;
    while (samples.size() < 20 && reader->Read(&u))
      if (u.frame().robots_size() == 1) samples.insert(u.frame().robots(0).program_sample());
    if (samples.size() >= 20) ctx.TryCancel();
    sub = reader->Finish();
    if (samples.size() < 20 && sub.error_code() != grpc::StatusCode::UNAVAILABLE) break;
    if (samples.size() < 20) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GE(samples.size(), 20u) << "the viewer saw the robot at too few samples; Subscribe: "
                                 << sub.error_message();
  runner.join();
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(report.session_id(), live);
  ExpectEveryStepAssembled(report, 1);
  // Paced: the run took about its ticks' time.
  EXPECT_GE(report.run_wall_s(), 0.9 * report.ticks() * 0.02);
}

// The whole airplane, the bolt driven by the spindle. The threaded step is
// the robot's own motion (docs/robot.md "Threaded steps"): picked by its
// head, carried onto the screw axis, inserted straight, screwed home by the
// spindle while the closed gripper follows it (docs/robot-run.md "The
// gripper"). The compile aims every motion into a mate at the capture's
// airplane; the run's airplane stands where the robot built it, 0.5-3 mm
// away, and the Ø4 shank has 0.25 mm of clearance in its hole. The run's
// controller measures the mating part and the part in the gripper at the
// start of each such motion and corrects the rest of it (docs/robot-run.md
// "The insertion: closed loop"): every step assembles, with the shipped
// mate and with a strict 2 mm / 5 deg one, each correction reported and
// within its 5 mm bound.
TEST_F(RobotRunE2e, WholeAirplaneRunAssemblesEveryStep) {
  const std::string session = Capture("airplane");
  for (const double radius : {0.0, 0.002}) {
    v1::RobotRunReport report;
    auto st = Run(session, &report, nullptr, radius, radius > 0 ? 5 : 0);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
    std::printf("whole airplane%s: compile %.3f s, run %.3f s, %lld ticks, tick p99 %.3f ms\n%s",
                radius > 0 ? " (2 mm / 5 deg)" : "", report.compile_wall_s(), report.run_wall_s(),
                static_cast<long long>(report.ticks()), report.tick_p99_ms(),
                Describe(report).c_str());
    for (const auto& s : report.steps()) {
      EXPECT_GE(CorrectionMm(s), 0) << s.detail();
      EXPECT_LT(CorrectionMm(s), 5) << s.detail();
    }
    // Both mates, the strict one too: the insertion ends at the bolt's
    // entry pose (no lead for the snap), and the run's closed gripper keeps
    // its hold across the snap its bolt made (docs/robot-run.md "The
    // gripper: a snap of the held part").
    ASSERT_EQ(report.steps_size(), 4) << Describe(report);
    ExpectEveryStepAssembled(report, 4);
    EXPECT_EQ(report.steps(3).mate(), "bolt");
    EXPECT_EQ(report.collisions_size(), 0) << Describe(report);
  }
}

// The whole cassette: its shells, locks and release, and its three screws,
// each a threaded step of the robot's own motion (docs/robot.md "Threaded
// steps"): picked by the head where it rests on its side in the kit (the
// kit's rest pose: at its approach tick the demonstrator's hand had pushed
// screw_2 14 mm, and a run found it NOT_GRASPED), turned upright onto its
// hole, inserted straight to its entry (the 1 cm snap comes 7 ticks ahead
// of the decelerating gripper; the closed gripper keeps its hold across it,
// docs/robot-run.md "The gripper: a snap of the held part"), and driven
// home by the spindle.
TEST_F(RobotRunE2e, CassetteRunAssemblesEveryStep) {
  const std::string session = Capture("cassette");
  v1::AssemblyPlan plan;
  {
    v1::ExtractPlanRequest req;
    req.set_session_id(session);
    grpc::ClientContext ctx;
    ASSERT_TRUE(archive_->ExtractPlan(&ctx, req, &plan).ok());
  }
  ASSERT_EQ(plan.steps_size(), 7);
  int threaded = 0;
  for (const auto& step : plan.steps()) threaded += step.screws_size() > 0;
  EXPECT_EQ(threaded, 3);
  // The shipped mate and a strict 2 mm / 5 deg one: each screw's insertion
  // ends at its entry pose, so the strict judge is met too.
  for (const double radius : {0.0, 0.002}) {
    v1::RobotRunReport report;
    auto st = Run(session, &report, nullptr, radius, radius > 0 ? 5 : 0);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
    std::printf("cassette%s: %d steps, compile %.3f s, run %.3f s, tick p99 %.3f ms\n%s",
                radius > 0 ? " (2 mm / 5 deg)" : "", report.steps_size(), report.compile_wall_s(),
                report.run_wall_s(), report.tick_p99_ms(), Describe(report).c_str());
    ExpectEveryStepAssembled(report, static_cast<size_t>(plan.steps_size()));
    EXPECT_EQ(report.collisions_size(), 0) << Describe(report);
  }
}

TEST_F(RobotRunE2e, BadRequestsAreRefused) {
  v1::RobotRunReport report;
  v1::RunRobotProgramRequest req;
  req.set_session_id("1");
  req.set_workcell("kr5-cell");
  req.set_mate_radius_m(-1);
  grpc::ClientContext ctx;
  auto st = workcells_->RunRobotProgram(&ctx, req, &report);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(st.error_message().find("mate_radius_m"), std::string::npos) << st.error_message();
  st = Run("987654", &report);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
}

}  // namespace
}  // namespace democap::e2e
