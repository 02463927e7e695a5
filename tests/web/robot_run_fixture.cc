// robot_run_fixture: the robot-run session the web preview test replays, and
// the forward kinematics it compares the page's scene graph against.
//
//   robot_run_fixture write DB WORKCELL_FOLDER TICKS
//     Writes one ended session of the airplane into the SQLite file DB
//     through the storage layer (storage/database.h) and prints its id. Its
//     frames carry Frame.robots for every robot of the workcell: a seeded
//     sweep of each joint within its URDF limits around the home pose
//     (std::mt19937, seed 13), program_sample = tick · 5 (a 4 ms control
//     cycle in 20 ms ticks), the gripper opening and closing.
//   robot_run_fixture fk WORKCELL_FOLDER ROBOT Q1 .. QN
//     Prints {"links": [{"name", "T": 16 numbers, row-major}]}: T_cell_link of
//     every link, RobotKinematics::LinkPoses (server/robot/kinematics.h) of
//     the workcell's robot ROBOT as the server loads it.
//
// Why not a real run: `democap robot run` (issue 13 item 4) is built on
// another branch, and on this one nothing stores Session.workcell, so the
// page is told the workcell by its workcell= parameter. Once the run is
// merged, the test should replay a run made through the server instead.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "democap/v1/scene.pb.h"
#include "democap/v1/session.pb.h"
#include "server/robot/workcell_loader.h"
#include "storage/database.h"

namespace {

using democap::robot::LoadWorkcellFolder;

int Fail(const std::string& what) {
  std::fprintf(stderr, "robot_run_fixture: %s\n", what.c_str());
  return 1;
}

int Write(const std::string& db_path, const std::string& folder, int ticks) {
  auto cell = LoadWorkcellFolder(folder);
  if (!cell.ok()) return Fail(cell.status().ToString());
  auto db = democap::storage::Database::Open(db_path);
  if (!db.ok()) return Fail(db.status().ToString());
  const int64_t now_us = std::chrono::duration_cast<std::chrono::microseconds>(
                             std::chrono::system_clock::now().time_since_epoch())
                             .count();
  democap::v1::CreateSessionRequest settings;
  settings.set_assembly("airplane");
  auto id = (*db)->CreateSession({.assembly = "airplane",
                                  .name = "robot preview fixture",
                                  .operator_name = "tests/web",
                                  .created_us = now_us,
                                  .settings = settings.SerializeAsString()});
  if (!id.ok()) return Fail(id.status().ToString());

  struct Sweep {
    double centre, amplitude, freq_hz, phase;
  };
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> phase(0, 2 * M_PI), freq(0.2, 0.5);
  std::vector<std::vector<Sweep>> sweeps;
  for (const auto& kin : (*cell)->robots) {
    std::vector<Sweep> s;
    for (int j = 0; j < kin.dof(); ++j) {
      const auto& lim = kin.limits()[static_cast<size_t>(j)];
      const double a = std::min(0.6, 0.45 * (lim.upper - lim.lower));
      const double c = std::clamp(kin.home()[j], lim.lower + a, lim.upper - a);
      s.push_back({c, a, freq(rng), phase(rng)});
    }
    sweeps.push_back(std::move(s));
  }
  for (int tick = 0; tick < ticks; ++tick) {
    const double t = tick * 0.02;
    democap::v1::Frame f;
    f.set_tick(tick);
    f.set_time_us(tick * 20'000);
    f.set_wall_time_us(now_us + f.time_us());
    for (size_t r = 0; r < (*cell)->robots.size(); ++r) {
      const auto& kin = (*cell)->robots[r];
      auto* js = f.add_robots();
      js->set_robot(kin.name());
      Eigen::VectorXd q(kin.dof());
      for (int j = 0; j < kin.dof(); ++j) {
        const Sweep& s = sweeps[r][static_cast<size_t>(j)];
        q[j] = s.centre + s.amplitude * std::sin(2 * M_PI * s.freq_hz * t + s.phase);
        js->add_position(q[j]);
      }
      if (!kin.WithinLimits(q)) return Fail("sweep left the joint limits (a bug in the fixture)");
      js->set_program_sample(tick * 5);
      js->set_gripper_width_m(0.02 + 0.03 * (0.5 + 0.5 * std::sin(2 * M_PI * 0.4 * t)));
    }
    if (!(*db)->EnqueueFrame({.session_id = *id,
                              .tick = tick,
                              .time_us = f.time_us(),
                              .data = f.SerializeAsString()}))
      return Fail("frame queue full");
  }
  if (auto st = (*db)->Flush(); !st.ok()) return Fail(st.ToString());
  democap::v1::TickStats stats;
  stats.set_ticks(ticks);
  if (auto st = (*db)->FinishSession(*id, democap::storage::SessionStatus::kEnded,
                                     now_us + int64_t{ticks} * 20'000, stats.SerializeAsString());
      !st.ok())
    return Fail(st.ToString());
  std::printf("%lld\n", static_cast<long long>(*id));
  return 0;
}

int Fk(const std::string& folder, const std::string& robot, const std::vector<double>& values) {
  auto cell = LoadWorkcellFolder(folder);
  if (!cell.ok()) return Fail(cell.status().ToString());
  for (const auto& kin : (*cell)->robots) {
    if (kin.name() != robot) continue;
    if (static_cast<int>(values.size()) != kin.dof())
      return Fail(robot + ": " + std::to_string(kin.dof()) + " joint values expected");
    Eigen::VectorXd q(kin.dof());
    for (int j = 0; j < kin.dof(); ++j) q[j] = values[static_cast<size_t>(j)];
    const auto poses = kin.LinkPoses(q);
    std::printf("{\"links\": [");
    for (size_t i = 0; i < poses.size(); ++i) {
      std::printf("%s{\"name\": \"%s\", \"T\": [", i ? ", " : "", kin.link_names()[i].c_str());
      const Eigen::Matrix4d M = poses[i].matrix();
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) std::printf("%s%.17g", r || c ? ", " : "", M(r, c));
      std::printf("]}");
    }
    std::printf("]}\n");
    return 0;
  }
  return Fail("no robot " + robot + " in " + folder);
}

}  // namespace

int main(int argc, char** argv) {
  spdlog::set_level(spdlog::level::warn);  // stdout is the answer
  const std::string what = argc > 1 ? argv[1] : "";
  if (what == "write" && argc == 5) return Write(argv[2], argv[3], std::stoi(argv[4]));
  if (what == "fk" && argc >= 4) {
    std::vector<double> q;
    for (int i = 4; i < argc; ++i) q.push_back(std::stod(argv[i]));
    return Fk(argv[2], argv[3], q);
  }
  std::fprintf(stderr,
               "usage: robot_run_fixture write DB WORKCELL_FOLDER TICKS | "
               "robot_run_fixture fk WORKCELL_FOLDER ROBOT Q...\n");
  return 2;
}
