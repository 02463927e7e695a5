// Gross-motion queries on kr5-cell with a wall between the pick area
// (x > 0) and the place area (x < 0) (issue 13 "Measure"): median and p95
// query time and collision checks per query over a fixed seeded set of
// start/goal pairs, for RRTConnect per query and for a lazy roadmap built
// once and reused. Also the cost of one collision check.
//   build/tests/bench/bench_gross_motion --benchmark_counters_tabular=true
#include <time.h>
#include <algorithm>
#include <chrono>
#include <random>
#include <vector>

#include <benchmark/benchmark.h>
#include <google/protobuf/text_format.h>

#include <fstream>
#include <sstream>

#include "server/core/transforms.h"
#include "server/robot/cspace_planner.h"

namespace democap::robot {
namespace {

constexpr int kPairs = 24;

struct Setup {
  WorkcellModel cell;
  std::unique_ptr<CollisionWorld> world;
  std::vector<std::pair<Eigen::VectorXd, Eigen::VectorXd>> pairs;
};

Setup& Shared() {
  static Setup* s = [] {
    auto* out = new Setup;
    const std::string folder = std::string(DEMOCAP_SOURCE_DIR) + "/server/workcells/kr5-cell";
    std::ifstream in(folder + "/workcell.textproto");
    std::stringstream text;
    text << in.rdbuf();
    google::protobuf::TextFormat::ParseFromString(text.str(), &out->cell.spec);
    out->cell.folder = folder;
    for (const auto& r : out->cell.spec.robots()) {
      out->cell.robots.push_back(RobotKinematics::Load(folder + "/" + r.urdf(), r).value());
    }
    out->cell.T_cell_fixture = core::ToEigen(out->cell.spec.fixture_pose());
    // As in the tests: kr5-cell's table (z within +-0.3) overlaps the
    // shoulder on its stand; end it 0.2 m short of the stand.
    out->cell.spec.mutable_table_half_extents_m()->set_z(0.2);
    auto* o = out->cell.spec.add_obstacles();  // the tests' wall
    o->set_name("wall");
    o->mutable_pose()->mutable_position_m()->set_y(0.12);
    o->mutable_pose()->mutable_orientation()->set_w(1);
    o->mutable_box_half_extents_m()->set_x(0.02);
    o->mutable_box_half_extents_m()->set_y(0.12);
    o->mutable_box_half_extents_m()->set_z(0.15);
    out->world = CollisionWorld::Build(out->cell, 0).value();
    const RobotKinematics& r = out->cell.robots[0];
    std::mt19937 gen(2026);
    auto uni = [&](double a, double b) {
      return std::uniform_real_distribution<double>(a, b)(gen);
    };
    const Eigen::Isometry3d T_home = r.Fk(r.home());
    auto config = [&](double x_lo, double x_hi) {
      for (;;) {
        Eigen::Isometry3d T = T_home;
        T.translation() = Eigen::Vector3d(uni(x_lo, x_hi), uni(0.04, 0.15), uni(-0.12, 0.12));
        auto q = r.Ik(T, r.home(), IkOptions{.seed = static_cast<uint32_t>(gen())});
        if (q.ok() && out->world->IsValid(*q)) return *q;
      }
    };
    for (int i = 0; i < kPairs; ++i) {
      auto a = config(0.12, 0.24), b = config(-0.24, -0.12);
      out->pairs.push_back({a, b});
    }
    return out;
  }();
  return *s;
}

// This thread's CPU time: the machine is shared, wall time includes waits.
double CpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

void Report(benchmark::State& state, std::vector<double> ms, std::vector<double> checks,
            std::vector<double> cpu) {
  std::sort(ms.begin(), ms.end());
  std::sort(checks.begin(), checks.end());
  std::sort(cpu.begin(), cpu.end());
  auto pct = [](const std::vector<double>& v, double p) {
    return v[std::min<size_t>(v.size() - 1, static_cast<size_t>(p * (v.size() - 1) + 0.5))];
  };
  state.counters["median_ms"] = pct(ms, 0.5);
  state.counters["cpu_median_ms"] = pct(cpu, 0.5);
  state.counters["cpu_p95_ms"] = pct(cpu, 0.95);
  state.counters["p95_ms"] = pct(ms, 0.95);
  state.counters["checks_median"] = pct(checks, 0.5);
  state.counters["checks_p95"] = pct(checks, 0.95);
}

void BM_CollisionCheck(benchmark::State& state) {
  Setup& s = Shared();
  size_t i = 0;
  const int64_t n0 = s.world->narrowphase_checks(), q0 = s.world->queries();
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.world->IsValid(s.pairs[i % kPairs].first));
    ++i;
  }
  state.counters["mesh_pairs_per_check"] =
      double(s.world->narrowphase_checks() - n0) / double(s.world->queries() - q0);
}
BENCHMARK(BM_CollisionCheck)->Unit(benchmark::kMicrosecond);

// Its forward-kinematics part (RobotKinematics::LinkPoses).
void BM_LinkPoses(benchmark::State& state) {
  Setup& s = Shared();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(s.cell.robots[0].LinkPoses(s.pairs[i % kPairs].first));
    ++i;
  }
}
BENCHMARK(BM_LinkPoses)->Unit(benchmark::kMicrosecond);

void BM_GrossRrtConnect(benchmark::State& state) {
  Setup& s = Shared();
  std::vector<double> ms, checks, cpu;
  for (auto _ : state) {
    for (const auto& [a, b] : s.pairs) {
      const double c0 = CpuMs();
      auto p = PlanGrossMotion(*s.world, a, b, GrossPlanOptions{});
      cpu.push_back(CpuMs() - c0);
      if (!p.ok()) state.SkipWithError(p.status().message().c_str());
      ms.push_back(p->planning_time_s * 1e3);
      checks.push_back(p->collision_checks);
    }
  }
  Report(state, ms, checks, cpu);
}
BENCHMARK(BM_GrossRrtConnect)->Iterations(1)->Unit(benchmark::kMillisecond);

// The roadmap is built once (its time and checks reported), then every
// query reuses it and its cache of checked edges.
void BM_GrossRoadmap(benchmark::State& state) {
  Setup& s = Shared();
  const auto t0 = std::chrono::steady_clock::now();
  auto roadmap = CSpaceRoadmap::Build(*s.world, state.range(0), 10, 7);
  state.counters["build_ms"] =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  state.counters["build_checks"] = roadmap->build_checks();
  std::vector<double> ms, checks, cpu;
  int from_roadmap = 0;
  for (auto _ : state) {
    for (const auto& [a, b] : s.pairs) {
      const double c0 = CpuMs();
      auto p = PlanGrossMotion(*s.world, a, b, GrossPlanOptions{}, roadmap.get());
      cpu.push_back(CpuMs() - c0);
      if (!p.ok()) state.SkipWithError(p.status().message().c_str());
      ms.push_back(p->planning_time_s * 1e3);
      checks.push_back(p->collision_checks);
      from_roadmap += p->from_roadmap;
    }
  }
  state.counters["from_roadmap"] = from_roadmap;
  Report(state, ms, checks, cpu);
}
BENCHMARK(BM_GrossRoadmap)->Arg(300)->Arg(1000)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace democap::robot

BENCHMARK_MAIN();
