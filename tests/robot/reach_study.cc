// Reach study for kr5-cell's placement (docs/robot.md "kr5-cell"): records
// synthetic demonstrations through a real server on loopback (the capture's
// timing varies run to run, so its key poses do) and, for a placement of
// the KR5 given on the command line, reports each capture's reach margin
// (tests/robot/reach_margin.h) over every set point a compile solves: the
// approach and departure points and the keys of every fine motion, the
// pick poses and the final poses among them (a threaded step has none: its
// motion is the robot's own); optionally compiles each capture with the
// catalog's part meshes and reports the margin over every sample of its
// threaded steps, and the compile's wall and CPU time. Not a ctest test: a
// tool for choosing the placement.
//
//   robot_reach_study record DIR ASSEMBLY SEED... [--both]
//       DIR/ASSEMBLY-SEED.plan.pb and .frames.pb (length-delimited Frames);
//       --both: captured with both hands (as robot_dual_e2e_test)
//   robot_reach_study run DIR ASSEMBLY SEED... [--both] [--cell NAME]
//       the same, and each program run in kr5-cell (or NAME, a shipped
//       workcell or DIR/workcells/NAME): its report, and its
//       frames in DIR/ASSEMBLY-SEED.run.frames.pb (the server's database
//       kept in DIR/server)
//   robot_reach_study rerun DIR SESSION STEM
//       session SESSION of that database run again (DIR/STEM.run.frames.pb)
//   robot_reach_study margin DIR [--cell NAME] [--robot I] [--base x,y,z] [--yaw deg]
//                           [--home q1,..,q6] [--compile] [--no-threaded] [--ik] [--worst N]
//                           [--quiet]
//       the shipped kr5-cell (or NAME), robot I's (0) base_pose / yaw about
//       y / home_rad replaced when given; one line per capture, then the
//       minimum. With two robots each set point's margin is its hand's
//       robot's (kr5-dual: left hand, robot 0).
#include <google/protobuf/util/delimited_message_util.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "clients/synthetic/demonstrator.h"
#include "democap/v1/archive.grpc.pb.h"
#include "democap/v1/robot_program.grpc.pb.h"
#include "democap/v1/session.grpc.pb.h"
#include "server/analysis/assembly_plan.h"
#include "server/robot/compile.h"
#include "server/robot/fine_motion.h"
#include "server/robot/gripper.h"
#include "server/robot/workcell_loader.h"
#include "server/robot/workcell_spec.h"
#include "server/rpc/capture_server.h"
#include "server/rpc/stored_plan.h"
#include "server/scene/assembly_loader.h"
#include "tests/robot/reach_margin.h"

namespace democap::robot {
namespace {

namespace fs = std::filesystem;
namespace v1 = democap::v1;
using analysis::FromTransform4x4;

constexpr double kTickS = 0.02;

// Frames of a stored session, length-delimited into `path`; their count.
int SaveFrames(v1::ArchiveService::Stub* archive, const std::string& session,
               const fs::path& path) {
  std::ofstream out(path, std::ios::binary);
  int frames = 0;
  v1::GetFramesRequest req;
  req.set_session_id(session);
  grpc::ClientContext ctx;
  auto reader = archive->GetFrames(&ctx, req);
  v1::Frame f;
  while (reader->Read(&f)) {
    google::protobuf::util::SerializeDelimitedToOstream(f, &out);
    ++frames;
  }
  reader->Finish();
  return frames;
}

// The stored session's program run in kr5-cell: its report printed, the
// run's frames kept as STEM.run.frames.pb.
void RunProgram(v1::WorkcellService::Stub* workcells, v1::ArchiveService::Stub* archive,
                const std::string& session, const fs::path& stem, const std::string& cell) {
  v1::RunRobotProgramRequest req;
  req.set_session_id(session);
  req.set_workcell(cell);
  v1::RobotRunReport r;
  grpc::ClientContext ctx;
  const auto st = workcells->RunRobotProgram(&ctx, req, &r);
  if (!st.ok()) {
    std::printf("  run: %s\n", st.error_message().c_str());
    return;
  }
  std::printf("  run: session %s, %lld ticks, compile %.2f s, run %.2f s, all assembled %d\n",
              r.session_id().c_str(), static_cast<long long>(r.ticks()), r.compile_wall_s(),
              r.run_wall_s(), r.all_assembled());
  for (const auto& rs : r.steps())
    std::printf("  step %d %s (%s): %s (tick %lld) %s\n", rs.step(), rs.mate().c_str(),
                rs.robot().c_str(), v1::RunStepOutcome_Name(rs.outcome()).c_str(),
                static_cast<long long>(rs.tick()), rs.detail().c_str());
  for (const auto& c : r.collisions())
    std::printf("  collision tick %lld robot %s link %s part %s%s%s step %d %.2f mm\n",
                static_cast<long long>(c.tick()), c.robot().c_str(), c.link().c_str(),
                c.part().c_str(), c.other_robot().empty() ? "" : " other ",
                (c.other_robot() + " " + c.other_link()).c_str(), c.step(), c.depth_m() * 1e3);
  SaveFrames(archive, r.session_id(), fs::path(stem.string() + ".run.frames.pb"));
  std::fflush(stdout);
}

// `run`: each capture's program also run in the shipped kr5-cell
// (RunRobotProgram), its report printed and its frames kept as
// DIR/STEM.run.frames.pb.
int Record(const fs::path& dir, const std::string& assembly, const std::vector<uint64_t>& seeds,
           bool run_program, bool both, const std::string& run_cell) {
  fs::create_directories(dir);
  const fs::path tmp = dir / "server";
  fs::create_directories(tmp);
  rpc::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.db_path = (tmp / "democap.db").string();
  config.catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  config.workcells_dir = fs::exists(dir / "workcells" / run_cell)
                             ? (dir / "workcells").string()
                             : std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells";
  auto server = rpc::CaptureServer::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  auto channel =
      grpc::CreateCustomChannel((*server)->address(), grpc::InsecureChannelCredentials(), args);
  auto sessions = v1::SessionService::NewStub(channel);
  auto archive = v1::ArchiveService::NewStub(channel);
  auto workcells = v1::WorkcellService::NewStub(channel);
  for (uint64_t seed : seeds) {
    const auto t0 = std::chrono::steady_clock::now();
    v1::Session s;
    {
      v1::CreateSessionRequest req;
      req.set_assembly(assembly);
      grpc::ClientContext ctx;
      if (!sessions->CreateSession(&ctx, req, &s).ok()) return 1;
    }
    // The robot e2e test's options, the seed varied.
    synthetic::DemoOptions o;
    o.session_id = s.id();
    o.speed = 2;
    o.tremor_m = 0.0005;
    o.seed = seed;
    o.step_timeout_s = 10;
    if (both) o.hands = synthetic::HandChoice::kBoth;
    auto run = synthetic::RunDemonstration(channel, o);
    {
      v1::EndSessionRequest req;
      req.set_id(s.id());
      grpc::ClientContext ctx;
      v1::Session ended;
      sessions->EndSession(&ctx, req, &ended);
    }
    if (!run.ok()) {
      std::printf("%s seed %lu: demonstration failed: %s\n", assembly.c_str(),
                  static_cast<unsigned long>(seed), run.status().ToString().c_str());
      continue;
    }
    v1::AssemblyPlan plan;
    {
      v1::ExtractPlanRequest req;
      req.set_session_id(s.id());
      grpc::ClientContext ctx;
      auto st = archive->ExtractPlan(&ctx, req, &plan);
      if (!st.ok()) {
        std::printf("%s seed %lu: plan: %s\n", assembly.c_str(), static_cast<unsigned long>(seed),
                    st.error_message().c_str());
        continue;
      }
    }
    // A seed recorded again (the timing differs run to run) gets a new name.
    std::string stem = assembly + "-" + std::to_string(seed);
    for (int again = 2; fs::exists(dir / (stem + ".plan.pb")); ++again)
      stem = assembly + "-" + std::to_string(seed) + "." + std::to_string(again);
    std::ofstream(dir / (stem + ".plan.pb"), std::ios::binary) << plan.SerializeAsString();
    const int frames = SaveFrames(archive.get(), s.id(), dir / (stem + ".frames.pb"));
    std::printf("%s: %d steps, %d frames, %.1f s\n", stem.c_str(), plan.steps_size(), frames,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::fflush(stdout);
    if (run_program) RunProgram(workcells.get(), archive.get(), s.id(), dir / stem, run_cell);
  }
  server->reset();
  if (!run_program) fs::remove_all(tmp);  // `rerun` runs its sessions again
  return 0;
}

// `rerun DIR SESSION STEM`: a session `run` recorded (its server's database
// kept in DIR/server) run again, e.g. after a change to the compile.
int Rerun(const fs::path& dir, const std::string& session, const std::string& stem,
          const std::string& run_cell) {
  rpc::ServerConfig config;
  config.listen = "127.0.0.1:0";
  config.db_path = (dir / "server" / "democap.db").string();
  config.catalog_dir = std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog";
  config.workcells_dir = fs::exists(dir / "workcells" / run_cell)
                             ? (dir / "workcells").string()
                             : std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells";
  auto server = rpc::CaptureServer::Start(config);
  if (!server.ok()) {
    std::fprintf(stderr, "server: %s\n", server.status().ToString().c_str());
    return 1;
  }
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(256 << 20);
  auto channel =
      grpc::CreateCustomChannel((*server)->address(), grpc::InsecureChannelCredentials(), args);
  auto archive = v1::ArchiveService::NewStub(channel);
  auto workcells = v1::WorkcellService::NewStub(channel);
  RunProgram(workcells.get(), archive.get(), session, dir / stem, run_cell);
  server->reset();
  return 0;
}

struct Capture {
  std::string name;
  v1::AssemblyPlan plan;
  std::vector<v1::Frame> frames;
};

std::vector<Capture> LoadCaptures(const fs::path& dir) {
  std::vector<Capture> out;
  std::vector<fs::path> plans;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().string().ends_with(".plan.pb")) plans.push_back(e.path());
  std::sort(plans.begin(), plans.end());
  for (const fs::path& p : plans) {
    Capture c;
    c.name = p.filename().string();
    c.name.resize(c.name.size() - std::string(".plan.pb").size());
    std::ifstream in(p, std::ios::binary);
    if (!c.plan.ParseFromIstream(&in)) continue;
    std::ifstream fin(dir / (c.name + ".frames.pb"), std::ios::binary);
    google::protobuf::io::IstreamInputStream zin(&fin);
    bool eof = false;
    for (;;) {
      v1::Frame f;  // the parse merges into it: a fresh one each time
      if (!google::protobuf::util::ParseDelimitedFromZeroCopyStream(&f, &zin, &eof)) break;
      c.frames.push_back(std::move(f));
    }
    out.push_back(std::move(c));
  }
  return out;
}

// A set point the compile solves IK for, as compile.cc builds them.
struct Target {
  int step, fine;
  std::string what;
  Eigen::Isometry3d T_cell_tcp;
};

// Every set point of the plan the compile solves from the plan's poses:
// per step the approach point A, fine 0's keys (to the grasp: the pick
// pose), the departure point, approach point B, fine 2's keys (to the
// mate: the final pose), fine 3's, the departure. A threaded step has none:
// its motion is the robot's own, from the part's kit and entry poses and a
// grip of its head (docs/robot.md "Threaded steps"); with --compile its
// samples' margins are reported instead.
Result<std::vector<Target>> Targets(const v1::AssemblyPlan& plan, const WorkcellModel& cell,
                                    const PartPoseAt& poses) {
  std::vector<Target> out;
  for (const auto& step : plan.steps()) {
    if (step.screws_size() > 0) continue;
    auto g = GraspToGripper(step.grasp(), cell.spec.robots(0).gripper(), step.index());
    if (!g.ok()) return g.status();
    auto add = [&](int fine, const std::string& what, const std::string& part, int64_t tick,
                   const Eigen::Isometry3d& T_part_palm) -> Status {
      auto T = poses(part, tick);
      if (!T.ok()) return T.status();
      out.push_back(
          {step.index(), fine, what, cell.T_cell_fixture * *T * T_part_palm * g->T_palm_tcp});
      return Status::Ok();
    };
    auto via = [&](int fine, const std::string& what, const v1::ViaPoint& v) {
      return add(fine, what, v.reference_part(), v.reference_tick(),
                 FromTransform4x4(v.t_part_palm()));
    };
    auto keys = [&](int fi) -> Status {
      const auto& fm = step.fine(fi);
      for (int k = 0; k < fm.keys_size(); ++k) {
        const double t = fm.keys(k).t_s();
        const int64_t tick = fm.reference_fixed() ? fm.reference_tick() : std::llround(t / kTickS);
        DEMOCAP_RETURN_IF_ERROR(
            add(fi, "key " + std::to_string(k) + " of " + std::to_string(fm.keys_size()),
                fm.reference_part(), tick, FromTransform4x4(fm.keys(k).t_ref_palm())));
      }
      return Status::Ok();
    };
    if (step.fine_size() != 4) return InvalidArgument("a step without 4 fine motions");
    DEMOCAP_RETURN_IF_ERROR(via(0, "approach point", step.approach_a()));
    DEMOCAP_RETURN_IF_ERROR(keys(0));
    DEMOCAP_RETURN_IF_ERROR(keys(1));
    DEMOCAP_RETURN_IF_ERROR(via(1, "departure point", step.depart_a()));
    DEMOCAP_RETURN_IF_ERROR(via(2, "approach point", step.approach_b()));
    DEMOCAP_RETURN_IF_ERROR(keys(2));
    DEMOCAP_RETURN_IF_ERROR(keys(3));
    DEMOCAP_RETURN_IF_ERROR(via(3, "departure point", step.depart_assembly()));
  }
  return out;
}

// The assembly's part meshes from the catalog (what the compile's gross
// motion must not hit), colliders cached under DIR/colliders.
Result<PartMeshes> CatalogMeshes(const fs::path& dir, const std::string& assembly) {
  static std::map<std::string, PartMeshes> loaded;
  if (auto it = loaded.find(assembly); it != loaded.end()) return it->second;
  auto cache = std::make_shared<geometry::PointColliderCache>(dir / "colliders");
  auto model = scene::LoadAssemblyFolder(
      std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/" + assembly, cache);
  if (!model.ok()) return model.status();
  PartMeshes m;
  for (const auto& inst : (*model)->instances)
    m[inst.name] = (*model)->classes[inst.part_class].mesh;
  return loaded[assembly] = m;
}

// A key's position moved by its segment's mate correction times the key's
// weight, as the compile moves it (docs/robot.md "The mate's CAD pose").
Eigen::Vector3d Corrected(const Eigen::Isometry3d& T, const v1::ProgramSegment& seg, int k) {
  if (k >= seg.key_correction_weight_size()) return T.translation();
  const auto& c = seg.mate_correction().position_m();
  return T.translation() + seg.key_correction_weight(k) * Eigen::Vector3d(c.x(), c.y(), c.z());
}

double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

std::vector<double> Numbers(const std::string& s) {
  std::vector<double> v;
  std::stringstream in(s);
  for (std::string x; std::getline(in, x, ',');) v.push_back(std::stod(x));
  return v;
}

// Every link mesh vertex at home against the table's box (as
// ShippedWorkcells.Kr5ClearsTheTableAtHome measures it).
double TableClearanceAtHome(const WorkcellModel& cell, int robot) {
  const RobotKinematics& k = cell.robots[static_cast<size_t>(robot)];
  const auto poses = k.LinkPoses(k.home());
  const auto& h = cell.spec.table_half_extents_m();
  const Eigen::Vector3d lo(-h.x(), -2 * h.y(), -h.z()), hi(h.x(), 0, h.z());
  double clearance = 1e9;
  for (const LinkMesh& m : k.link_meshes()) {
    const auto at = std::find(k.link_names().begin(), k.link_names().end(), m.link);
    const Eigen::Isometry3d T = cell.T_cell_fixture.inverse() * poses[at - k.link_names().begin()];
    for (const Eigen::Vector3d& v : m.mesh.vertices_m) {
      const Eigen::Vector3d p = T * v;
      clearance = std::min(clearance, (p - p.cwiseMax(lo).cwiseMin(hi)).norm());
    }
  }
  return clearance;
}

// The IK solutions of one TCP pose from 30 spread seeds, with their
// wrist_pitch and the smallest singular value (angular rows × 0.1 m, as
// the fine motion scales them): which branches the pose has.
int Branches(const WorkcellModel& cell, const Eigen::Isometry3d& T) {
  const RobotKinematics& k = cell.robots[0];
  std::printf("pose %s, margin %.1f mm\n", DescribePose(T).c_str(),
              1e3 * testing::ReachMargin(testing::ArmReachOf(k), T));
  std::mt19937 rng(1);
  for (int s = 0; s < 30; ++s) {
    Eigen::VectorXd seed(k.dof());
    for (int j = 0; j < k.dof(); ++j)
      seed[j] =
          std::uniform_real_distribution<double>(k.limits()[j].lower, k.limits()[j].upper)(rng);
    IkOptions o;
    o.seed = static_cast<uint32_t>(s + 1);
    o.time_budget_s = 0.05;
    auto q = k.Ik(T, seed, o);
    if (!q.ok()) {
      std::printf("  %s\n", q.status().message().c_str());
      continue;
    }
    Eigen::Matrix<double, 6, Eigen::Dynamic> J = k.Jacobian(*q);
    J.bottomRows<3>() *= 0.1;
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(J);
    std::printf("  q [");
    for (int j = 0; j < k.dof(); ++j) std::printf(" %7.1f", (*q)[j] * 180 / M_PI);
    std::printf(" ] deg, sigma_min %.4f m\n", svd.singularValues()[k.dof() - 1]);
  }
  return 0;
}

int Margin(const fs::path& dir, int argc, char** argv) {
  std::string cell_name = "kr5-cell";
  int robot = 0;
  for (int i = 0; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--cell") cell_name = argv[i + 1];
    if (std::string(argv[i]) == "--robot") robot = std::stoi(argv[i + 1]);
  }
  const std::string folder =
      fs::exists(dir / "workcells" / cell_name)
          ? (dir / "workcells" / cell_name).string()
          : std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/" + cell_name;
  auto spec = ReadWorkcellSpec(folder);
  if (!spec.ok()) {
    std::fprintf(stderr, "%s\n", spec.status().ToString().c_str());
    return 1;
  }
  if (robot < 0 || robot >= spec->robots_size()) {
    std::fprintf(stderr, "--robot %d: %s has %d robots\n", robot, cell_name.c_str(),
                 spec->robots_size());
    return 2;
  }
  v1::RobotSpec& r = *spec->mutable_robots(robot);
  bool compile = false, ik = false, quiet = false, no_threaded = false;
  std::vector<double> pose;  // x, y, z m, rpy deg: print its IK branches instead
  int worst = 3;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    const std::string next = i + 1 < argc ? argv[i + 1] : "";
    if (a == "--base") {
      const auto v = Numbers(next);
      r.mutable_base_pose()->mutable_position_m()->set_x(v.at(0));
      r.mutable_base_pose()->mutable_position_m()->set_y(v.at(1));
      r.mutable_base_pose()->mutable_position_m()->set_z(v.at(2));
      ++i;
    } else if (a == "--yaw") {
      const Eigen::Quaterniond q(
          Eigen::AngleAxisd(std::stod(next) * M_PI / 180, Eigen::Vector3d::UnitY()));
      auto* o = r.mutable_base_pose()->mutable_orientation();
      o->set_w(q.w());
      o->set_x(q.x());
      o->set_y(q.y());
      o->set_z(q.z());
      ++i;
    } else if (a == "--home") {
      r.clear_home_rad();
      for (double q : Numbers(next)) r.add_home_rad(q);
      ++i;
    } else if (a == "--compile") {
      compile = true;
    } else if (a == "--no-threaded") {
      no_threaded = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--ik") {
      ik = true;
    } else if (a == "--pose") {
      pose = Numbers(next);
      ++i;
    } else if (a == "--worst") {
      worst = std::stoi(next);
      ++i;
    }
  }
  auto cell = BuildWorkcellModel(*spec, folder, cell_name + "/workcell.textproto");
  if (!cell.ok()) {
    std::fprintf(stderr, "%s\n", cell.status().ToString().c_str());
    return 1;
  }
  if (pose.size() == 6) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(pose[0], pose[1], pose[2]);
    const double d = M_PI / 180;
    T.linear() = (Eigen::AngleAxisd(pose[5] * d, Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(pose[4] * d, Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(pose[3] * d, Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
    return Branches(**cell, T);
  }
  const testing::ArmReach arm = testing::ArmReachOf((*cell)->robots[static_cast<size_t>(robot)]);
  // Each robot's arm; a step's set points are its hand's robot's (the one
  // robot of a one-robot cell).
  std::vector<testing::ArmReach> arms;
  for (const RobotKinematics& k : (*cell)->robots) arms.push_back(testing::ArmReachOf(k));
  const auto robot_of = [&](const v1::AssemblyPlan& plan, int step) {
    if (arms.size() < 2) return 0;
    const v1::HandRole want =
        plan.steps(step).hand() == v1::HAND_SIDE_LEFT ? v1::HAND_ROLE_LEFT : v1::HAND_ROLE_RIGHT;
    for (int i = 0; i < spec->robots_size(); ++i)
      if (spec->robots(i).hand() == want) return i;
    return 0;
  };
  std::printf(
      "arm: upper %.4f + forearm %.4f = %.4f m; shoulder %.4f out, %.4f up; W at (%.4f, %.4f, "
      "%.4f) of the TCP\n",
      arm.upper_arm_m, arm.forearm_m, arm.max_m(), arm.shoulder_radial_m, arm.shoulder_height_m,
      arm.wrist_in_tcp.x(), arm.wrist_in_tcp.y(), arm.wrist_in_tcp.z());
  std::printf("robot %d (%s) home: %.1f mm from the table\n", robot, r.name().c_str(),
              1e3 * TableClearanceAtHome(**cell, robot));
  double min_all = 1e9;
  int compiled = 0, tried = 0;
  for (Capture& c : LoadCaptures(dir)) {
    const rpc::StoredPartPoses stored(c.frames);
    const PartPoseAt poses = [&stored](const std::string& p, int64_t t) { return stored(p, t); };
    if (no_threaded) {  // the plan without its threaded steps (to time them)
      auto* steps = c.plan.mutable_steps();
      steps->erase(
          std::remove_if(steps->begin(), steps->end(),
                         [](const v1::PlanStepRecord& st) { return st.screws_size() > 0; }),
          steps->end());
    }
    auto targets = Targets(c.plan, **cell, poses);
    if (!targets.ok()) {
      std::printf("%s: %s\n", c.name.c_str(), targets.status().ToString().c_str());
      continue;
    }
    std::vector<std::pair<double, const Target*>> m;
    for (const Target& t : *targets)
      m.push_back(
          {testing::ReachMargin(arms[static_cast<size_t>(robot_of(c.plan, t.step))], t.T_cell_tcp),
           &t});
    std::sort(m.begin(), m.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    if (m.empty()) m.push_back({1e9, nullptr});  // only threaded steps
    min_all = std::min(min_all, m.front().first);
    char line[512];
    std::snprintf(line, sizeof line, "%s: %zu set points, margin min %.1f mm", c.name.c_str(),
                  m.size(), 1e3 * m.front().first);
    std::string out = line;
    bool failed = false;
    std::string grips;  // the threaded steps' grips
    if (compile) {
      auto meshes = CatalogMeshes(dir, c.plan.assembly());
      if (!meshes.ok()) {
        std::fprintf(stderr, "%s\n", meshes.status().ToString().c_str());
        return 1;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = CpuSeconds();
      auto p = CompileRobotProgram(c.plan, **cell, poses, *meshes, {});
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double cpu = CpuSeconds() - c0;
      ++tried;
      if (p.ok()) {
        ++compiled;
        // The study's set points are the compile's: FK at each key sample.
        double worst_gap = 0;
        double threaded = 1e9;
        int samples = 0;
        for (int ti = 0; ti < p->robots_size(); ++ti) {
          const auto& track = p->robots(ti);
          int ri = 0;
          while (ri + 1 < spec->robots_size() && spec->robots(ri).name() != track.robot()) ++ri;
          const RobotKinematics& k = (*cell)->robots[static_cast<size_t>(ri)];
          samples = std::max(samples, track.samples_size());
          for (const auto& seg : track.segments()) {
            if (seg.fine_motion() < 0) continue;
            const std::string prefix = "key ";
            for (int key = 0; key < seg.key_samples_size(); ++key) {
              if (seg.key_samples(key) < 0) continue;
              const auto& smp = track.samples(static_cast<int>(seg.key_samples(key)));
              Eigen::VectorXd q(smp.position_size());
              for (int j = 0; j < q.size(); ++j) q[j] = smp.position(j);
              const std::string what =
                  prefix + std::to_string(key) + " of " + std::to_string(seg.key_samples_size());
              for (const Target& t : *targets)
                if (t.step == seg.step() && t.fine == seg.fine_motion() && t.what == what)
                  worst_gap =
                      std::max(worst_gap,
                               (k.Fk(q).translation() - Corrected(t.T_cell_tcp, seg, key)).norm());
            }
          }
          // A threaded step's samples (its motion is the robot's own).
          for (const auto& seg : track.segments()) {
            if (seg.step() < 0 || seg.kind() == v1::SEGMENT_KIND_WAIT ||
                c.plan.steps(seg.step()).screws_size() == 0)
              continue;
            for (int64_t i = seg.first_sample(); i <= seg.last_sample(); ++i) {
              const auto& smp = track.samples(static_cast<int>(i));
              Eigen::VectorXd q(smp.position_size());
              for (int j = 0; j < q.size(); ++j) q[j] = smp.position(j);
              threaded =
                  std::min(threaded, testing::ReachMargin(arms[static_cast<size_t>(ri)], k.Fk(q)));
            }
          }
          for (const auto& seg : track.segments())
            if (seg.kind() == v1::SEGMENT_KIND_APPROACH && seg.step() >= 0 &&
                c.plan.steps(seg.step()).screws_size() > 0)
              grips += "  step " + std::to_string(seg.step()) + " (" +
                       c.plan.steps(seg.step()).mate() + ", " + track.robot() + "): " + seg.note() +
                       "\n";
        }
        std::snprintf(line, sizeof line, "; set points vs FK at key samples within %.3f mm",
                      1e3 * worst_gap);
        out += line;
        if (threaded < 1e9) {
          std::snprintf(line, sizeof line, "; threaded steps' samples margin min %.1f mm",
                        1e3 * threaded);
          out += line;
          min_all = std::min(min_all, threaded);
        }
        std::snprintf(line, sizeof line,
                      "; compiled in %.2f s wall, %.2f s CPU, %d samples, tracking max %.4f mm "
                      "%.4f deg",
                      s, cpu, samples, 1e3 * p->tracking().max_position_error_m(),
                      p->tracking().max_orientation_error_deg());
        out += line;
      } else {
        failed = true;
        out += "; compile: " + p.status().ToString();
      }
    }
    if (quiet && !failed) continue;
    std::printf("%s\n%s", out.c_str(), grips.c_str());
    if (quiet) continue;
    for (int i = 0; i < worst && i < static_cast<int>(m.size()) && m[i].second; ++i) {
      const Target& t = *m[i].second;
      const int tr = robot_of(c.plan, t.step);
      const Eigen::Vector3d w = testing::WristCentre(arms[static_cast<size_t>(tr)], t.T_cell_tcp);
      std::printf("  %6.1f mm  step %d (%s) fine %d %s: TCP %s, W (%.3f, %.3f, %.3f)",
                  1e3 * m[i].first, t.step, c.plan.steps(t.step).mate().c_str(), t.fine,
                  t.what.c_str(), DescribePose(t.T_cell_tcp).c_str(), w.x(), w.y(), w.z());
      if (ik) {
        // Does IK with 50 times the compile's budget find it?
        const RobotKinematics& k = (*cell)->robots[static_cast<size_t>(tr)];
        IkOptions io;
        io.time_budget_s = 1.0;
        io.max_restarts = 100000;
        auto q = k.Ik(t.T_cell_tcp, k.home(), io);
        if (q.ok())
          std::printf("; IK (1 s) solves it, wrist_pitch %.1f deg", (*q)[4] * 180 / M_PI);
        else
          std::printf("; IK (1 s): %s", q.status().message().c_str());
      }
      std::printf("\n");
    }
  }
  std::printf("minimum margin %.1f mm", 1e3 * min_all);
  if (compile) std::printf("; compiled %d of %d", compiled, tried);
  std::printf("\n");
  return 0;
}

// lo:hi:step
std::vector<double> Range(const std::string& s) {
  const auto v = Numbers([&] {
    std::string t = s;
    std::replace(t.begin(), t.end(), ':', ',');
    return t;
  }());
  std::vector<double> out;
  if (v.size() == 1) return v;
  for (double x = v.at(0); x <= v.at(1) + 1e-9; x += v.at(2)) out.push_back(x);
  return out;
}

// The margin of every placement of a grid: base_link at (x, y, z) in the
// cell (the URDF's root 0.5 m above it), upright. The margin does not
// depend on the stand's yaw (the yaw joint turns the arm towards W; its
// ±170° leave only a 20° sector behind the base, which a placement facing
// the table never needs), so the grid has none. Besides the margin each
// line gives the set points' nearest horizontal distance from the base's
// axis (the base and shoulder are about 0.17 m in radius).
int Grid(const fs::path& dir, int argc, char** argv) {
  std::vector<double> xs{0}, ys{-0.33}, zs{0.48};
  int top = 20;
  double min_nearest = 0;  // placements nearer a set point are left out
  for (int i = 0; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--x") xs = Range(argv[++i]);
    if (a == "--y") ys = Range(argv[++i]);
    if (a == "--z") zs = Range(argv[++i]);
    if (a == "--top") top = std::stoi(argv[++i]);
    if (a == "--nearest") min_nearest = std::stod(argv[++i]);
  }
  auto spec = ReadWorkcellSpec(std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell");
  if (!spec.ok()) return 1;
  auto* bp = spec->mutable_robots(0)->mutable_base_pose();
  bp->mutable_position_m()->set_x(0);
  bp->mutable_position_m()->set_y(0.5);
  bp->mutable_position_m()->set_z(0);
  bp->mutable_orientation()->set_w(1);
  bp->mutable_orientation()->set_x(0);
  bp->mutable_orientation()->set_y(0);
  bp->mutable_orientation()->set_z(0);
  auto cell =
      BuildWorkcellModel(*spec, std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell",
                         "kr5-cell/workcell.textproto");
  if (!cell.ok()) {
    std::fprintf(stderr, "%s\n", cell.status().ToString().c_str());
    return 1;
  }
  // base_link at the cell's origin: a placement p shifts everything by p.
  const testing::ArmReach arm0 = testing::ArmReachOf((*cell)->robots[0]);
  struct Points {
    std::string assembly;
    std::vector<Eigen::Vector3d> wrist, tcp;
  };
  std::vector<Points> caps;
  for (const Capture& c : LoadCaptures(dir)) {
    const rpc::StoredPartPoses stored(c.frames);
    const PartPoseAt poses = [&stored](const std::string& p, int64_t t) { return stored(p, t); };
    auto targets = Targets(c.plan, **cell, poses);
    if (!targets.ok()) continue;
    Points p;
    p.assembly = c.plan.assembly();
    for (const Target& t : *targets) {
      p.wrist.push_back(testing::WristCentre(arm0, t.T_cell_tcp));
      p.tcp.push_back(t.T_cell_tcp.translation());
    }
    caps.push_back(std::move(p));
  }
  struct Row {
    Eigen::Vector3d at;
    std::map<std::string, double> margin;
    double worst = 1e9, nearest = 1e9;
  };
  std::vector<Row> rows;
  for (double x : xs)
    for (double y : ys)
      for (double z : zs) {
        Row r;
        r.at = {x, y, z};
        testing::ArmReach arm = arm0;
        arm.T_cell_base.pretranslate(r.at);
        for (const Points& p : caps) {
          double& m = r.margin.try_emplace(p.assembly, 1e9).first->second;
          for (size_t i = 0; i < p.wrist.size(); ++i) {
            Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
            T.translation() = p.wrist[i] - arm.wrist_in_tcp;  // a TCP frame whose W is there
            m = std::min(m, testing::ReachMargin(arm, T));
            r.nearest = std::min(r.nearest, std::hypot(p.tcp[i].x() - x, p.tcp[i].z() - z));
          }
          r.worst = std::min(r.worst, m);
        }
        if (r.nearest >= min_nearest) rows.push_back(r);
      }
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) { return a.worst > b.worst; });
  std::printf(
      "%zu captures, %zu placements; base_link (x, y, z) m: margin mm per assembly; nearest set "
      "point\n",
      caps.size(), rows.size());
  for (int i = 0; i < top && i < static_cast<int>(rows.size()); ++i) {
    const Row& r = rows[i];
    std::printf("(%.3f, %.3f, %.3f):", r.at.x(), r.at.y(), r.at.z());
    for (const auto& [a, m] : r.margin) std::printf(" %s %.1f", a.c_str(), 1e3 * m);
    std::printf("; nearest %.3f m\n", r.nearest);
  }
  return 0;
}

}  // namespace
}  // namespace democap::robot

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  const std::string usage =
      "usage: robot_reach_study record|run DIR ASSEMBLY SEED... [--both] [--cell NAME] | rerun DIR "
      "SESSION STEM [--cell NAME] | margin DIR [--cell NAME] [--robot I] [--base x,y,z] "
      "[--yaw deg] [--home q1,..] [--compile] [--no-threaded] [--ik] [--worst N] [--quiet] [--pose "
      "x,y,z,r,p,y] | "
      "grid DIR [--x "
      "lo:hi:step] [--y ..] [--z ..] [--nearest m] [--top N]\n";
  if (argc < 3) {
    std::fputs(usage.c_str(), stderr);
    return 2;
  }
  const std::string cmd = argv[1];
  bool both = false;
  std::string cell = "kr5-cell";
  std::vector<std::string> rest;  // the arguments after DIR but --both and --cell NAME
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--both")
      both = true;
    else if (a == "--cell" && i + 1 < argc && cmd != "margin")
      cell = argv[++i];
    else
      rest.push_back(a);
  }
  if ((cmd == "record" || cmd == "run") && rest.size() >= 2) {
    std::vector<uint64_t> seeds;
    for (size_t i = 1; i < rest.size(); ++i) seeds.push_back(std::stoull(rest[i]));
    return democap::robot::Record(fs::path(argv[2]), rest[0], seeds, cmd == "run", both, cell);
  }
  if (cmd == "rerun" && rest.size() == 2)
    return democap::robot::Rerun(fs::path(argv[2]), rest[0], rest[1], cell);
  if (cmd == "grid") return democap::robot::Grid(fs::path(argv[2]), argc - 3, argv + 3);
  if (cmd == "margin") return democap::robot::Margin(fs::path(argv[2]), argc - 3, argv + 3);
  std::fputs(usage.c_str(), stderr);
  return 2;
}
