// The physical scene's tick (docs/physics.md records the figures). Budget
// (DESIGN "Budgets"): a scene with 2 hands and 6 parts with 1000/200-sphere
// colliders ticks with p99 <= 2 ms on this 2-core machine.
//
// The scene: six different parts: a plate on the table with a block resting
// on it and a disc standing against its side, an upright peg, and a cube and
// a cylinder grasped by the left and the right hand. The hands then carry
// their parts round 5 cm circles, 3 cm above the table, mirrored (one turn
// per 2 s), for the whole run. Each iteration is one tick; its time is
// taken around PhysicsScene::Step alone (hand samples are built outside it),
// both as wall time (steady_clock) and as the thread's CPU time, and mean,
// p50, p99 and max of each are reported as counters (tick_*, tick_cpu_*). The
// CPU figures leave out time the thread spent preempted, so on a machine
// shared with other work they show what the tick itself costs.
#include <benchmark/benchmark.h>
#include <google/protobuf/text_format.h>

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "server/scene/assembly_loader.h"
#include "server/scene/physics_scene.h"
#include "tests/scene/airplane_script.h"
#include "tests/scene/scripted_hand.h"

namespace democap::scene {
namespace {

using democap::v1::HAND_SIDE_LEFT;
using democap::v1::HAND_SIDE_RIGHT;

constexpr char kSpec[] = R"pb(
  name: "bench"
  classes { name: "plate" mesh: "box:0.08,0.01,0.06" }
  classes { name: "block" mesh: "box:0.025,0.015,0.02" }
  classes { name: "disc" mesh: "cylinder:0.03,0.008" }
  classes { name: "peg" mesh: "cylinder:0.01,0.04" }
  classes { name: "cube" mesh: "box:0.02,0.02,0.02" }
  classes { name: "can" mesh: "cylinder:0.02,0.02" }
  instances {
    name: "plate"
    part_class: "plate"
    initial_pose { position_m { y: 0.01 } }
  }
  instances {
    name: "block"
    part_class: "block"
    initial_pose { position_m { y: 0.035 } }
  }
  instances {
    name: "disc"
    part_class: "disc"
    initial_pose {
      position_m { y: 0.03 z: 0.068 }  # stands on its rim against the plate's +z face
    }
  }
  instances {
    name: "peg"
    part_class: "peg"
    initial_pose {
      position_m { x: 0.15 y: 0.04 }
      orientation { w: 0.70710678118654752 x: -0.70710678118654752 }
    }
  }
  instances {
    name: "cube"
    part_class: "cube"
    initial_pose { position_m { x: -0.2 y: 0.02 } }
  }
  instances {
    name: "can"
    part_class: "can"
    initial_pose {
      position_m { x: 0.2 y: 0.02 z: -0.12 }
      orientation { w: 0.70710678118654752 x: -0.70710678118654752 }
    }
  }
)pb";

const PhysicsAssemblyModel& Model() {
  static const std::shared_ptr<PhysicsAssemblyModel> model = [] {
    democap::v1::AssemblySpec spec;
    if (!google::protobuf::TextFormat::ParseFromString(kSpec, &spec)) std::abort();
    auto m =
        BuildAssemblyModel(spec, ".", "bench", std::make_shared<geometry::PointColliderCache>());
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      std::abort();
    }
    return *m;
  }();
  return *model;
}

// Pinches of both hands at tick t of the run: closed on the cube and the
// can, lifted 3 cm over 10 ticks from t = 30, then circling from t = 40.
core::TickHands HandsAt(int64_t t, const Eigen::Vector3d& cube, const Eigen::Vector3d& can) {
  const double lift = std::clamp((t - 30) / 10.0, 0.0, 1.0) * 0.03;
  const double phase = t < 40 ? 0.0 : 2 * M_PI * (t - 40) / 100.0;
  // A circle through the grasp point, centred 5 cm outward (-x left, +x right).
  auto at = [&](const Eigen::Vector3d& c, double outward) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() =
        c + Eigen::Vector3d(outward * 0.05 * (1 - std::cos(phase)), lift, 0.05 * std::sin(phase));
    return T;
  };
  core::TickHands hands;
  hands.left = testing::ScriptedPinchAt(HAND_SIDE_LEFT, at(cube, -1), 0.039);
  hands.right = testing::ScriptedPinchAt(HAND_SIDE_RIGHT, at(can, 1), 0.039);
  return hands;
}

// Ticks per benchmark: 3000 (60 s of a session), or DEMOCAP_BENCH_TICKS, so
// that callgrind can count a few hundred ticks instead of 3000 (see TimedStep).
int64_t Ticks() {
  const char* env = std::getenv("DEMOCAP_BENCH_TICKS");
  return env && std::atoll(env) > 0 ? std::atoll(env) : 3000;
}

// Every timed PhysicsScene::Step goes through this one function, and nothing
// else does, so that instructions per tick can be counted with
//   valgrind --tool=callgrind --toggle-collect='*TimedStep*' ...
// (the scenes' settling and grasping ticks before the timed run stay out).
[[gnu::noinline]] void TimedStep(PhysicsScene& scene, const core::TickHands& hands,
                                 democap::v1::Frame* frame) {
  scene.Step(hands, frame);
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A scene that has settled, grasped both parts and started circling.
struct RunningScene {
  PhysicsScene scene{Model()};
  int64_t tick = 0;
  Eigen::Vector3d cube, can;
  RunningScene() {
    democap::v1::Frame f;
    for (; tick < 25; ++tick) scene.Step({}, &f);
    cube = scene.PartPose(4).translation();
    can = scene.PartPose(5).translation();
    while (tick < 60) Step();
    if (scene.Holder(4) != democap::v1::GRASP_HOLDER_LEFT ||
        scene.Holder(5) != democap::v1::GRASP_HOLDER_RIGHT) {
      std::fprintf(stderr, "bench scene: the hands did not grasp their parts\n");
      std::abort();
    }
  }
  double last_cpu_s = 0;  // thread CPU time of the last Step
  // One tick; returns the wall seconds spent in Step.
  double Step(bool timed = false) {
    const core::TickHands hands = HandsAt(tick, cube, can);
    democap::v1::Frame f;
    f.set_tick(tick++);
    if (hands.left) *f.add_hands()->mutable_hand() = *hands.left;
    if (hands.right) *f.add_hands()->mutable_hand() = *hands.right;
    const double c0 = ThreadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    if (timed)
      TimedStep(scene, hands, &f);
    else
      scene.Step(hands, &f);
    const auto t1 = std::chrono::steady_clock::now();
    last_cpu_s = ThreadCpuSeconds() - c0;
    benchmark::DoNotOptimize(f);
    return std::chrono::duration<double>(t1 - t0).count();
  }
};

void Report(benchmark::State& state, std::vector<double> seconds, const char* prefix) {
  if (seconds.empty()) return;
  std::sort(seconds.begin(), seconds.end());
  double sum = 0;
  for (double s : seconds) sum += s;
  auto pct = [&](double p) {
    return seconds[std::min(seconds.size() - 1, static_cast<size_t>(p * seconds.size()))];
  };
  const std::string p(prefix);
  state.counters[p + "mean_ms"] = 1e3 * sum / seconds.size();
  state.counters[p + "p50_ms"] = 1e3 * pct(0.50);
  state.counters[p + "p99_ms"] = 1e3 * pct(0.99);
  state.counters[p + "max_ms"] = 1e3 * seconds.back();
}

// PhysicsScene::Step: hands applied, 2 × 10 ms Bullet substeps with the
// servo, contacts, grasp decisions, the frame's parts and contacts.
void BM_SceneTick(benchmark::State& state) {
  RunningScene run;
  std::vector<double> seconds, cpu_seconds;
  for (auto _ : state) {
    const double s = run.Step(/*timed=*/true);
    state.SetIterationTime(s);
    seconds.push_back(s);
    cpu_seconds.push_back(run.last_cpu_s);
  }
  if (run.scene.Holder(4) == democap::v1::GRASP_HOLDER_NONE ||
      run.scene.Holder(5) == democap::v1::GRASP_HOLDER_NONE)
    state.SkipWithError("a part was dropped during the run");
  Report(state, std::move(seconds), "tick_");
  Report(state, std::move(cpu_seconds), "tick_cpu_");
}
BENCHMARK(BM_SceneTick)->UseManualTime()->Iterations(Ticks())->Unit(benchmark::kMicrosecond);

// PhysicsScene::StepWorldOnly on the same running world: the bare Bullet
// step (2 substeps, no servo, no contacts, no frame). Each timed bare step is
// followed by an untimed Step so the hands keep moving and the parts keep
// following them, as in BM_SceneTick.
void BM_BulletStepOnly(benchmark::State& state) {
  RunningScene run;
  std::vector<double> seconds, cpu_seconds;
  for (auto _ : state) {
    const double c0 = ThreadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    run.scene.StepWorldOnly();
    const auto t1 = std::chrono::steady_clock::now();
    cpu_seconds.push_back(ThreadCpuSeconds() - c0);
    const double s = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(s);
    seconds.push_back(s);
    run.Step();
  }
  Report(state, std::move(seconds), "bare_");
  Report(state, std::move(cpu_seconds), "bare_cpu_");
}
BENCHMARK(BM_BulletStepOnly)->UseManualTime()->Iterations(Ticks())->Unit(benchmark::kMicrosecond);

// The budget's own scene (DESIGN "Budgets"): the catalog's airplane, six
// parts with 1000/200-sphere colliders, while the scripted right hand of
// tests/scene/airplane_script.h assembles the body, wing and cockpit (grasps,
// carries, merges) and the left hand hovers open over the bolt, so two
// hands are tracked in every tick. Every tick of the script is timed (285
// ticks: 3 mates of 95), on a fresh scene each time it starts over, as often
// as needed for 3000 ticks; DEMOCAP_BENCH_TICKS=285 runs it exactly once.
void BM_AirplaneAssemblyTick(benchmark::State& state) {
  static const std::shared_ptr<PhysicsAssemblyModel> model = [] {
    auto m = LoadAssemblyFolder(std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog/airplane",
                                std::make_shared<geometry::PointColliderCache>());
    if (!m.ok()) {
      std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
      std::abort();
    }
    return *m;
  }();
  const std::vector<democap::v1::Hand> script =
      testing::ScriptAssembly(*model, {"bu_bl", "wt_bu", "c_wt"});
  Eigen::Isometry3d hover = Eigen::Isometry3d::Identity();
  hover.translation() = Eigen::Vector3d(0.09, 0.08, 0.06);
  const democap::v1::Hand left = testing::ScriptedPinchAt(HAND_SIDE_LEFT, hover, 0.06);
  std::vector<double> seconds, cpu_seconds;
  int assembled = 0;
  auto scene = std::make_unique<PhysicsScene>(*model);
  size_t i = 0;
  int64_t tick = 0;
  for (auto _ : state) {
    if (i == script.size()) {
      scene = std::make_unique<PhysicsScene>(*model);
      i = 0;
    }
    core::TickHands hands;
    hands.left = left;
    hands.right = script[i++];
    democap::v1::Frame f;
    f.set_tick(tick++);
    *f.add_hands()->mutable_hand() = *hands.left;
    *f.add_hands()->mutable_hand() = *hands.right;
    const double c0 = ThreadCpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    TimedStep(*scene, hands, &f);
    const auto t1 = std::chrono::steady_clock::now();
    cpu_seconds.push_back(ThreadCpuSeconds() - c0);
    const double s = std::chrono::duration<double>(t1 - t0).count();
    state.SetIterationTime(s);
    seconds.push_back(s);
    for (const auto& e : f.events()) assembled += e.kind() == democap::v1::EVENT_KIND_ASSEMBLED;
    benchmark::DoNotOptimize(f);
  }
  if (assembled < 3) state.SkipWithError("the script did not assemble the airplane's three mates");
  state.counters["assembled"] = assembled;
  Report(state, std::move(seconds), "tick_");
  Report(state, std::move(cpu_seconds), "tick_cpu_");
}
BENCHMARK(BM_AirplaneAssemblyTick)
    ->UseManualTime()
    ->Iterations(Ticks())
    ->Unit(benchmark::kMicrosecond);

// Cost as the scene grows (issue 17 item 3): a generated kit of N 4 cm
// cubes in a grid 8 cm apart, dropped from 5 mm above the table, no hands.
// Second argument 0: each iteration is one tick of the first 100 of a fresh
// scene (the kit settles and stays awake: Bullet puts a body to sleep after
// 2 s at rest), the all-awake cost; 1: ticks 150-249, the kit asleep, as
// parts left lying are in a capture. A twin scene steps the bare Bullet
// world (StepWorldOnly) on the same ticks, the ratio's denominator.
std::shared_ptr<PhysicsAssemblyModel> KitModel(int parts) {
  democap::v1::AssemblySpec spec;
  spec.set_name("kit");
  auto* c = spec.add_classes();
  c->set_name("cube");
  c->set_mesh("box:0.02,0.02,0.02");
  const int columns = 8;
  for (int i = 0; i < parts; ++i) {
    auto* in = spec.add_instances();
    in->set_name("cube" + std::to_string(i));
    in->set_part_class("cube");
    auto* p = in->mutable_initial_pose()->mutable_position_m();
    p->set_x(-0.28 + 0.08 * (i % columns));
    p->set_y(0.025);
    p->set_z(-0.20 + 0.08 * (i / columns));
  }
  static auto cache = std::make_shared<geometry::PointColliderCache>();
  auto m = BuildAssemblyModel(spec, ".", "kit", cache);
  if (!m.ok()) {
    std::fprintf(stderr, "%s\n", m.status().ToString().c_str());
    std::abort();
  }
  return *m;
}

void BM_KitTick(benchmark::State& state) {
  const auto model = KitModel(static_cast<int>(state.range(0)));
  std::vector<double> tick_cpu, bare_cpu;
  std::unique_ptr<PhysicsScene> scene, twin;
  int64_t t = 0;
  for (auto _ : state) {
    if (t % 100 == 0) {
      scene = std::make_unique<PhysicsScene>(*model);
      twin = std::make_unique<PhysicsScene>(*model);
      for (int k = 0; state.range(1) == 1 && k < 150; ++k) {
        democap::v1::Frame settle;
        scene->Step({}, &settle);
        twin->StepWorldOnly();
      }
    }
    democap::v1::Frame f;
    f.set_tick(t++);
    double c0 = ThreadCpuSeconds();
    const auto w0 = std::chrono::steady_clock::now();
    TimedStep(*scene, {}, &f);
    const auto w1 = std::chrono::steady_clock::now();
    tick_cpu.push_back(ThreadCpuSeconds() - c0);
    state.SetIterationTime(std::chrono::duration<double>(w1 - w0).count());
    c0 = ThreadCpuSeconds();
    twin->StepWorldOnly();
    bare_cpu.push_back(ThreadCpuSeconds() - c0);
    benchmark::DoNotOptimize(f);
  }
  double tick_sum = 0, bare_sum = 0;
  for (double v : tick_cpu) tick_sum += v;
  for (double v : bare_cpu) bare_sum += v;
  state.counters["parts"] = static_cast<double>(state.range(0));
  state.counters["asleep"] = static_cast<double>(state.range(1));
  state.counters["bare_over_tick"] = bare_sum / tick_sum;
  Report(state, std::move(tick_cpu), "tick_cpu_");
  Report(state, std::move(bare_cpu), "bare_cpu_");
}
BENCHMARK(BM_KitTick)
    ->ArgsProduct({{6, 12, 24, 48}, {0, 1}})
    ->UseManualTime()
    ->Iterations(1000)
    ->Unit(benchmark::kMicrosecond);

// Cost against tracked hands (issue 17 item 3): the 12-cube kit of
// BM_KitTick asleep (settled 150 ticks), with 0, 1 or 2 open hands moving
// round 6 cm circles 8 cm above it, one turn per 2 s, never touching a cube
// (the hands' bones are kinematic bodies; the contact query and the frame
// cover them). A twin scene gets the same hands (an untimed Step) and then
// steps the bare Bullet world (StepWorldOnly), timed: the ratio's
// denominator. 1000 ticks per point.
core::TickHands HoverHands(int hands, int64_t t) {
  const double phase = 2 * M_PI * static_cast<double>(t) / 100.0;
  auto at = [&](double cx) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(cx + 0.06 * std::cos(phase), 0.10, 0.06 * std::sin(phase));
    return T;
  };
  core::TickHands h;
  if (hands >= 1) h.right = testing::ScriptedPinchAt(HAND_SIDE_RIGHT, at(0.12), 0.08);
  if (hands >= 2) h.left = testing::ScriptedPinchAt(HAND_SIDE_LEFT, at(-0.12), 0.08);
  return h;
}

democap::v1::Frame FrameWithHands(int64_t tick, const core::TickHands& hands) {
  democap::v1::Frame f;
  f.set_tick(tick);
  if (hands.left) *f.add_hands()->mutable_hand() = *hands.left;
  if (hands.right) *f.add_hands()->mutable_hand() = *hands.right;
  return f;
}

void BM_HandsTick(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const auto model = KitModel(12);
  PhysicsScene scene(*model), twin(*model);
  int64_t t = 0;
  for (; t < 150; ++t) {
    democap::v1::Frame settle;
    scene.Step({}, &settle);
    twin.Step({}, &settle);
  }
  std::vector<double> tick_cpu, bare_cpu;
  for (auto _ : state) {
    const core::TickHands hands = HoverHands(n, t);
    democap::v1::Frame f = FrameWithHands(t, hands);
    double c0 = ThreadCpuSeconds();
    const auto w0 = std::chrono::steady_clock::now();
    TimedStep(scene, hands, &f);
    const auto w1 = std::chrono::steady_clock::now();
    tick_cpu.push_back(ThreadCpuSeconds() - c0);
    state.SetIterationTime(std::chrono::duration<double>(w1 - w0).count());
    democap::v1::Frame g = FrameWithHands(t, hands);
    twin.Step(hands, &g);
    c0 = ThreadCpuSeconds();
    twin.StepWorldOnly();
    bare_cpu.push_back(ThreadCpuSeconds() - c0);
    ++t;
    benchmark::DoNotOptimize(f);
    if (n > 0 && f.hands_size() != n) state.SkipWithError("a hand was not applied");
    for (const auto& hs : f.hands())
      if (hs.contacts_size() > 0) state.SkipWithError("a hovering hand touched a part");
  }
  double tick_sum = 0, bare_sum = 0;
  for (double v : tick_cpu) tick_sum += v;
  for (double v : bare_cpu) bare_sum += v;
  state.counters["hands"] = n;
  state.counters["bare_over_tick"] = bare_sum / tick_sum;
  Report(state, std::move(tick_cpu), "tick_cpu_");
  Report(state, std::move(bare_cpu), "bare_cpu_");
}
BENCHMARK(BM_HandsTick)
    ->Arg(0)
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Iterations(1000)
    ->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace democap::scene

BENCHMARK_MAIN();
