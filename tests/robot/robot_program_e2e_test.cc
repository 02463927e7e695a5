// Robot programs through a real server on loopback (issue 12, "Done when"):
// a synthetic airplane capture compiled for kr5-cell passes through every
// key within 0.1 mm and 0.1°, within the joint and tool speed limits, with
// a reach margin, and has one GRIPPER_CLOSE per grasp of its plan, in
// order; a cassette capture (its screws left out) compiles too; an unknown workcell and an unknown
// session are NOT_FOUND (naming the known workcells), a live session is
// FAILED_PRECONDITION; `democap workcell list|show` and `democap robot
// compile` write the files of every format, and the KRL and URScript written
// read back with the program's samples as motions.
#include <google/protobuf/text_format.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>

#include "clients/synthetic/demonstrator.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "server/analysis/assembly_plan.h"
#include "server/robot/gripper.h"
#include "server/robot/program_emitters.h"
#include "server/robot/workcell_loader.h"
#include "server/robot/workcell_spec.h"
#include "server/rpc/stored_plan.h"
#include "tests/e2e/e2e_util.h"
#include "tests/robot/program_readers.h"
#include "tests/robot/reach_margin.h"
#include "tests/robot/robot_test_util.h"

namespace democap::e2e {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;

const fs::path kWorkcells = fs::path(DEMOCAP_SOURCE_DIR) / "server/workcells";

struct CliRun {
  int exit_code = -1;
  std::string output;
};

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

class RobotProgramE2e : public ServerFixture {
 protected:
  // A copy of server/workcells/kr5-cell whose file paths are absolute and
  // whose KR5 has the controller table of docs/robot-program.md (the KRL
  // emitter refuses a robot without one), so the test does not depend on
  // whether the shipped spec carries it.
  void ConfigHook(rpc::ServerConfig* c) override {
    c->catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
    const fs::path src = kWorkcells / "kr5-cell";
    auto spec = robot::ReadWorkcellSpec(src.string());
    ASSERT_TRUE(spec.ok()) << spec.status().ToString();
    for (auto& r : *spec->mutable_robots()) {
      r.set_urdf(fs::absolute(src / r.urdf()).lexically_normal().string());
      if (r.controller_sign_size() == 0) {
        for (double s : {-1, 1, 1, -1, 1, -1}) r.add_controller_sign(s);
        r.clear_controller_offset_rad();
        for (double o : {0.0, -M_PI / 2, M_PI / 2, 0.0, 0.0, 0.0}) r.add_controller_offset_rad(o);
      }
    }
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
    big_channel_ =
        grpc::CreateCustomChannel(server_->address(), grpc::InsecureChannelCredentials(), args);
    workcells_ = v1::WorkcellService::NewStub(big_channel_);
  }

  CliRun Democap(const std::string& args) {
    const std::string cmd = std::string(DEMOCAP_BINARY_DIR) + "/clients/cli/democap " + args +
                            " --server " + server_->address() + " 2>&1";
    CliRun r;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return r;
    std::array<char, 512> buf;
    while (fgets(buf.data(), buf.size(), p)) r.output += buf.data();
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
  }

  grpc::Status Compile(const std::string& session, const std::string& workcell,
                       v1::RobotProgram* out) {
    v1::CompileRobotProgramRequest req;
    req.set_session_id(session);
    req.set_workcell(workcell);
    grpc::ClientContext ctx;
    return workcells_->CompileRobotProgram(&ctx, req, out);
  }

  // A new airplane session; `record`: the synthetic demonstrator performs
  // it (leaving out `skip`) and the session is ended.
  std::string Airplane(bool record, const std::vector<std::string>& skip = {}) {
    v1::Session s;
    v1::CreateSessionRequest req;
    req.set_assembly("airplane");
    grpc::ClientContext ctx;
    EXPECT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
    if (!record) return s.id();
    synthetic::DemoOptions o;
    o.session_id = s.id();
    o.speed = 2;
    o.tremor_m = 0.0005;
    o.seed = 7;
    o.step_timeout_s = 10;
    o.skip = skip;
    auto run = synthetic::RunDemonstration(channel_, o);
    EXPECT_TRUE(run.ok()) << run.status().ToString();
    EndSession(s.id());
    return s.id();
  }

  v1::AssemblyPlan Plan(const std::string& session) {
    v1::ExtractPlanRequest req;
    req.set_session_id(session);
    v1::AssemblyPlan plan;
    grpc::ClientContext ctx;
    auto st = archive_->ExtractPlan(&ctx, req, &plan);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return plan;
  }

  // One GRIPPER_CLOSE per grasp of the plan, on the grasped part, in order.
  static void ExpectOneClosePerGrasp(const v1::AssemblyPlan& plan,
                                     const v1::RobotProgram& program) {
    std::vector<std::string> grasped, closed;
    for (const auto& step : plan.steps())
      if (step.has_grasp()) grasped.push_back(step.grasp().part());
    ASSERT_FALSE(grasped.empty());
    std::vector<std::pair<double, std::string>> closes;
    for (const auto& t : program.robots())
      for (const auto& in : t.instructions())
        if (in.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE)
          closes.emplace_back(in.t_s(), in.part());
    std::stable_sort(closes.begin(), closes.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& c : closes) closed.push_back(c.second);
    EXPECT_EQ(closed, grasped);
  }

  // The Done-when facts on a capture through the server: FK at every key
  // sample on its key location (0.1 mm, 0.1°; a threaded step's keys are
  // not followed, docs/robot.md "Threaded steps"), every sample within the URDF's position and
  // velocity limits, no joint jump beyond velocity × cycle, the TCP within the cell's 0.25 m/s.
  // Returns the smallest reach margin over the key samples (tests/robot/reach_margin.h).
  double ExpectKeysAndLimits(const std::string& session, const v1::AssemblyPlan& plan,
                             const v1::RobotProgram& program) {
    auto cell = robot::LoadWorkcellFolder((kWorkcells / "kr5-cell").string());
    EXPECT_TRUE(cell.ok()) << cell.status().ToString();
    if (!cell.ok()) return -1;
    const robot::RobotKinematics& kr5 = (*cell)->robots[0];
    const robot::testing::ArmReach arm = robot::testing::ArmReachOf(kr5);
    const std::vector<v1::Frame> frames = Frames(session);
    const rpc::StoredPartPoses poses(frames);
    const auto& track = program.robots(0);
    const double dt = program.control_cycle_s();
    auto Q = [&](int64_t k) {
      Eigen::VectorXd q(track.joint_names_size());
      for (int j = 0; j < q.size(); ++j) q[j] = track.samples(static_cast<int>(k)).position(j);
      return q;
    };
    double max_speed = 0;
    for (int k = 0; k < track.samples_size(); ++k) {
      const Eigen::VectorXd q = Q(k);
      EXPECT_TRUE(kr5.WithinLimits(q)) << "sample " << k;
      for (int j = 0; j < q.size(); ++j) {
        EXPECT_LE(std::abs(track.samples(k).velocity(j)), kr5.limits()[j].velocity) << k;
        if (k > 0) {
          EXPECT_LE(std::abs(q[j] - Q(k - 1)[j]), kr5.limits()[j].velocity * dt) << k;
        }
      }
      if (k > 0)
        max_speed = std::max(
            max_speed, (kr5.Fk(q).translation() - kr5.Fk(Q(k - 1)).translation()).norm() / dt);
    }
    EXPECT_LE(max_speed, 0.25 * 1.001);
    double margin = 1e9;
    int keys = 0;
    for (const auto& seg : track.segments()) {
      const auto& step = plan.steps(std::max(seg.step(), 0));
      if (seg.fine_motion() < 0) continue;
      const auto& fm = step.fine(seg.fine_motion());
      auto g = robot::GraspToGripper(step.grasp(), (*cell)->spec.robots(0).gripper(), step.index());
      EXPECT_TRUE(g.ok()) << g.status().ToString();
      if (!g.ok()) continue;
      for (int k = 0; k < seg.key_samples_size(); ++k) {
        if (seg.key_samples(k) < 0) continue;
        const int64_t tick =
            fm.reference_fixed() ? fm.reference_tick() : std::llround(fm.keys(k).t_s() / 0.02);
        auto T_ref = poses(fm.reference_part(), tick);
        EXPECT_TRUE(T_ref.ok()) << T_ref.status().ToString();
        if (!T_ref.ok()) continue;
        const Eigen::Isometry3d want = robot::testing::CorrectedKey(
            (*cell)->T_cell_fixture * *T_ref * analysis::FromTransform4x4(fm.keys(k).t_ref_palm()) *
                g->T_palm_tcp,
            seg, k);
        const Eigen::Isometry3d got = kr5.Fk(Q(seg.key_samples(k)));
        EXPECT_LT((got.translation() - want.translation()).norm(), 1e-4)
            << "step " << seg.step() << " fine " << seg.fine_motion() << " key " << k;
        EXPECT_LT(Eigen::AngleAxisd(got.linear().transpose() * want.linear()).angle(),
                  0.1 * M_PI / 180)
            << "step " << seg.step() << " fine " << seg.fine_motion() << " key " << k;
        margin = std::min(margin, robot::testing::ReachMargin(arm, got));
        ++keys;
      }
    }
    EXPECT_GT(keys, 40);
    return margin;
  }

  std::shared_ptr<grpc::Channel> big_channel_;
  std::unique_ptr<v1::WorkcellService::Stub> workcells_;
};

// Statuses and the workcell CLI, without a compile.
TEST_F(RobotProgramE2e, UnknownWorkcellOrSessionIsNotFoundALiveSessionFailedPrecondition) {
  const std::string live = Airplane(false);
  v1::RobotProgram p;
  auto st = Compile(live, "kr5-cell", &p);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::FAILED_PRECONDITION) << st.error_message();
  EXPECT_EQ(st.error_message(),
            "session " + live + " is live; end it before compiling a robot program");
  st = Compile(live, "kr6-cell", &p);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(st.error_message(), "workcell 'kr6-cell' not found (workcells: kr5-cell)");
  st = Compile("987654", "kr5-cell", &p);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::NOT_FOUND) << st.error_message();
  st = Compile(live, "", &p);
  EXPECT_EQ(st.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << st.error_message();

  // The CLI: list, show, and a live session refused.
  auto list = Democap("workcell list");
  EXPECT_EQ(list.exit_code, 0) << list.output;
  EXPECT_NE(list.output.find("kr5-cell"), std::string::npos) << list.output;
  auto show = Democap("workcell show kr5-cell");
  EXPECT_EQ(show.exit_code, 0) << show.output;
  EXPECT_NE(show.output.find("shoulder_yaw"), std::string::npos) << show.output;
  auto unknown = Democap("workcell show nope");
  EXPECT_EQ(unknown.exit_code, 1) << unknown.output;
  EXPECT_NE(unknown.output.find("NOT_FOUND"), std::string::npos) << unknown.output;

  auto live_cli =
      Democap("robot compile " + live + " --workcell kr5-cell -o " + (dir_ / "live").string());
  EXPECT_EQ(live_cli.exit_code, 1) << live_cli.output;
  EXPECT_NE(live_cli.output.find("FAILED_PRECONDITION"), std::string::npos) << live_cli.output;
  EXPECT_FALSE(fs::exists(dir_ / "live"));
}

// The three pinch mates (the bolt left out: see the next test), compiled
// and written in every format by the CLI.
TEST_F(RobotProgramE2e, AirplaneWithoutTheBoltCompilesAndTheCliWritesEveryFormat) {
  const std::string session = Airplane(true, {"bolt"});
  const auto plan = Plan(session);
  ASSERT_EQ(plan.steps_size(), 3);
  v1::RobotProgram program;
  {
    auto st = Compile(session, "kr5-cell", &program);
    ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  }
  EXPECT_EQ(program.session_id(), session);
  EXPECT_EQ(program.assembly(), "airplane");
  EXPECT_EQ(program.workcell(), "kr5-cell");
  ASSERT_GE(program.robots_size(), 1);
  ExpectOneClosePerGrasp(plan, program);
  const auto& track = program.robots(0);
  v1::WorkcellInfo info;
  {
    v1::GetWorkcellRequest req;
    req.set_name("kr5-cell");
    grpc::ClientContext ctx;
    ASSERT_TRUE(workcells_->GetWorkcell(&ctx, req, &info).ok());
  }
  ASSERT_EQ(info.spec().robots(0).name(), track.robot());
  const v1::RobotSpec& kr5 = info.spec().robots(0);
  // Each motion read back, through the controller table, is its sample.
  auto expect_samples = [&](const robot::testing::ReadProgram& read, double tolerance_rad) {
    ASSERT_EQ(read.motions.size(), static_cast<size_t>(track.samples_size()));
    for (int k = 0; k < track.samples_size(); ++k)
      for (int j = 0; j < track.joint_names_size(); ++j) {
        const double a = read.motions[static_cast<size_t>(k)].axes_rad[static_cast<size_t>(j)];
        const double q = (a - kr5.controller_offset_rad(j)) * kr5.controller_sign(j);
        ASSERT_NEAR(q, track.samples(k).position(j), tolerance_rad)
            << "sample " << k << " joint " << j;
      }
  };
  for (const std::string format : {"json", "csv", "krl", "urscript"}) {
    const fs::path out = dir_ / ("out-" + format);
    auto r = Democap("robot compile " + session + " --workcell kr5-cell -o " + out.string() +
                     " --format " + format);
    ASSERT_EQ(r.exit_code, 0) << format << ": " << r.output;
    if (format == "json") {
      EXPECT_GT(fs::file_size(out / "program.json"), 1000u);
    } else if (format == "csv") {
      std::ifstream in(out / (track.robot() + ".csv"));
      int lines = 0;
      for (std::string line; std::getline(in, line);) ++lines;
      EXPECT_EQ(lines, track.samples_size() + 1);
    } else if (format == "krl") {
      const std::string module = "democap_" + track.robot();
      auto read = robot::testing::ReadKrl(ReadAll(out / (module + ".src")),
                                          ReadAll(out / (module + ".dat")));
      EXPECT_TRUE(read.error.empty()) << read.error;
      expect_samples(read, 0.6e-4 * M_PI / 180);
      size_t calls = 0;
      for (const auto& m : read.motions) calls += m.calls.size();
      EXPECT_EQ(calls, static_cast<size_t>(track.instructions_size()));
    } else {
      auto read = robot::testing::ReadUrScript(ReadAll(out / (track.robot() + ".script")));
      EXPECT_TRUE(read.error.empty()) << read.error;
      expect_samples(read, 0.6e-8);
    }
  }
  auto bad = Democap("robot compile " + session + " --workcell kr5-cell -o " +
                     (dir_ / "x").string() + " --format rapid");
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  auto nowhere =
      Democap("robot compile " + session + " --workcell kr6-cell -o " + (dir_ / "y").string());
  EXPECT_EQ(nowhere.exit_code, 1) << nowhere.output;
  EXPECT_FALSE(fs::exists(dir_ / "y"));
}

// The whole airplane, the bolt's screwing included, with its reach margin:
// the wrist centre at every key sample lies at least 40 mm inside the arm's
// reach (tests/robot/reach_margin.h; the reach study measured >= 79.8 mm
// over 11 captures, docs/robot.md "kr5-cell"). Before the study's
// placement and compile.cc's twist removal about each set point this
// failed 1 run in 8 with a key of the screwdriver's carry back out of reach.
TEST_F(RobotProgramE2e, WholeAirplaneCompilesWithOneClosePerGraspAndTheScrew) {
  const std::string session = Airplane(true);
  const auto plan = Plan(session);
  ASSERT_EQ(plan.steps_size(), 4);
  v1::RobotProgram program;
  auto st = Compile(session, "kr5-cell", &program);
  ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  ExpectOneClosePerGrasp(plan, program);
  int screws = 0;
  for (const auto& t : program.robots())
    for (const auto& g : t.segments()) screws += g.kind() == v1::SEGMENT_KIND_SCREW;
  EXPECT_GE(screws, 1);
  const double margin = ExpectKeysAndLimits(session, plan, program);
  EXPECT_GE(margin, 0.04);
  std::printf("whole airplane: reach margin min %.1f mm over the key samples\n", margin * 1e3);
}

// The cassette captured through the server compiles too: its shells, both
// locks and the release, with the key checks (a threaded step's keys are
// not followed). The whole cassette, its three screws included, is
// compiled and run by RobotRunE2e.CassetteRunAssemblesEveryStep.
TEST_F(RobotProgramE2e, CassetteWithoutItsScrewsCompiles) {
  v1::Session s;
  {
    v1::CreateSessionRequest req;
    req.set_assembly("cassette");
    grpc::ClientContext ctx;
    ASSERT_TRUE(sessions_->CreateSession(&ctx, req, &s).ok());
  }
  synthetic::DemoOptions o;
  o.session_id = s.id();
  o.speed = 2;
  o.tremor_m = 0.0005;
  o.seed = 7;
  o.step_timeout_s = 10;
  o.skip = {"screw_1", "screw_2", "screw_3"};
  auto run = synthetic::RunDemonstration(channel_, o);
  ASSERT_TRUE(run.ok()) << run.status().ToString();
  EndSession(s.id());
  const auto plan = Plan(s.id());
  ASSERT_EQ(plan.steps_size(), 4);
  v1::RobotProgram program;
  auto st = Compile(s.id(), "kr5-cell", &program);
  ASSERT_TRUE(st.ok()) << grpc::StatusCode(st.error_code()) << ": " << st.error_message();
  ExpectOneClosePerGrasp(plan, program);
  const double margin = ExpectKeysAndLimits(s.id(), plan, program);
  EXPECT_GE(margin, 0.04);
  std::printf("cassette without its screws: reach margin min %.1f mm over the key samples\n",
              margin * 1e3);
}

}  // namespace
}  // namespace democap::e2e
