// Robot compile costs (docs/robot.md records the figures). Goals from issue
// 12: position IK on 1000 random reachable KR5 poses >= 99.9 % solved,
// <= 0.5 ms mean; the airplane's plan compiled at 4 ms in <= 1 s; the fine
// motions' tracking error (max and RMS) as counters.
#include <benchmark/benchmark.h>

#include <chrono>
#include <random>

#include <time.h>

#include "server/robot/compile.h"
#include "tests/robot/robot_test_plan.h"
#include "tests/robot/robot_test_util.h"

namespace democap::robot {
namespace {

double ThreadCpuS() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

const WorkcellModel& Cell() {
  static const WorkcellModel cell = [] {
    auto c = testing::Kr5Cell();
    if (!c.ok()) std::abort();
    return std::move(*c);
  }();
  return cell;
}

// 1000 poses of uniformly random configurations within the limits (seed 1),
// solved from the home configuration, each with its own restart seed.
void BM_Kr5PositionIk(benchmark::State& state) {
  const RobotKinematics& k = Cell().robots[0];
  std::mt19937 rng(1);
  std::vector<Eigen::Isometry3d> poses;
  for (int i = 0; i < 1000; ++i) {
    Eigen::VectorXd q(k.dof());
    for (int j = 0; j < k.dof(); ++j) {
      q[j] = std::uniform_real_distribution<double>(k.limits()[j].lower, k.limits()[j].upper)(rng);
    }
    poses.push_back(k.Fk(q));
  }
  int64_t solved = 0, tried = 0;
  double seconds = 0, cpu_seconds = 0;
  for (auto _ : state) {
    for (size_t i = 0; i < poses.size(); ++i) {
      IkOptions o;
      o.seed = static_cast<uint32_t>(i);
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = ThreadCpuS();
      auto q = k.Ik(poses[i], k.home(), o);
      cpu_seconds += ThreadCpuS() - c0;
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      solved += q.ok();
      ++tried;
      benchmark::DoNotOptimize(q);
    }
  }
  state.counters["success_pct"] = 100.0 * solved / tried;
  state.counters["mean_ms"] = seconds / tried * 1e3;          // wall
  state.counters["mean_cpu_ms"] = cpu_seconds / tried * 1e3;  // this thread's CPU
}
BENCHMARK(BM_Kr5PositionIk)->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_CompileAirplane(benchmark::State& state) {
  static const testing::ScriptedCapture capture =
      testing::Capture("airplane", {"bu_bl", "wt_bu", "c_wt", "bolt"});
  const auto poses = capture.PartPoses();
  democap::v1::RobotProgram last;
  for (auto _ : state) {
    auto p = CompileRobotProgram(capture.plan, Cell(), poses, capture.meshes, {});
    if (!p.ok()) {
      state.SkipWithError(p.status().message().c_str());
      return;
    }
    last = std::move(*p);
  }
  state.counters["samples"] = last.robots(0).samples_size();
  state.counters["duration_s"] = last.duration_s();
  state.counters["track_max_mm"] = last.tracking().max_position_error_m() * 1e3;
  state.counters["track_rms_mm"] = last.tracking().rms_position_error_m() * 1e3;
  state.counters["track_max_deg"] = last.tracking().max_orientation_error_deg();
  state.counters["track_rms_deg"] = last.tracking().rms_orientation_error_deg();
}
BENCHMARK(BM_CompileAirplane)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace democap::robot

BENCHMARK_MAIN();
