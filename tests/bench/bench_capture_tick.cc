// The tick of a real capture, without the server around it: a stored
// session's hands, tick by tick, through a fresh scene of its assembly, as
// Resimulate runs them (core::TakeStoredTickInput), each Step timed in
// thread CPU and wall time. The synthetic bench_scene restarts its airplane
// every 285 ticks, so it measures parts that have just been spawned; a
// capture has them at rest most of the time, as the live server does.
//
//   bench_capture_tick DB SESSION [--catalog DIR] [--repeat N] [--top K]
//
// --top K lists the K ticks of the first run that cost the most CPU, with
// the events of each (what made them dear: grasps, snaps, screw steps).
//
// The database is copied first (the original is not opened). Every timed
// PhysicsScene::Step goes through TimedStep, so that instructions per tick
// can be counted with
//   valgrind --tool=callgrind --toggle-collect='*TimedStep*' bench_capture_tick ...
// It also reports whether the replay reproduced the stored state hashes: a
// capture made by this build must (resimulation is bit-identical); one made
// before a change of the physics will differ from the first changed tick.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "server/core/scene_simulator.h"
#include "server/core/stored_tick.h"
#include "server/scene/assembly_loader.h"
#include "storage/database.h"

namespace {

using democap::core::TickHands;

struct Tick {
  TickHands hands;
  democap::v1::Frame frame;  // the stored frame, scene parts cleared
  std::optional<democap::v1::HandMapping> mapping;
  uint64_t stored_hash = 0;
  int assembled = 0;
};

[[gnu::noinline]] void TimedStep(democap::core::SceneSimulator& scene, const TickHands& hands,
                                 democap::v1::Frame* frame) {
  scene.Step(hands, frame);
}

double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(p / 100 * static_cast<double>(v.size())))];
}

int Usage(const char* why) {
  std::fprintf(stderr,
               "bench_capture_tick: %s\n"
               "usage: bench_capture_tick DB SESSION [--catalog DIR] [--repeat N] [--top K]\n"
               "                          [--ticks-csv FILE]\n"
               "  Replays stored session SESSION of the SQLite file DB (copied first) through a\n"
               "  fresh scene of its assembly from DIR (default server/catalog) and prints the\n"
               "  CPU and wall time per tick (p50, p99, max, mean) and whether the stored state\n"
               "  hashes were reproduced. --repeat runs the whole replay N times (default 1).\n"
               "  --top K lists the first run's K dearest ticks with their events.\n"
               "  --ticks-csv writes the last run's ticks to FILE: tick,cpu_ms,wall_ms,events.\n",
               why);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> positional;
  std::string catalog_dir = "server/catalog";
  int repeat = 1, top = 0;
  std::string ticks_csv;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") return Usage("replays a stored capture's ticks"), 0;
    if (a == "--catalog" && i + 1 < argc) {
      catalog_dir = argv[++i];
    } else if (a == "--repeat" && i + 1 < argc) {
      repeat = std::atoi(argv[++i]);
      if (repeat < 1) return Usage("--repeat: want a positive integer");
    } else if (a == "--ticks-csv" && i + 1 < argc) {
      ticks_csv = argv[++i];
    } else if (a == "--top" && i + 1 < argc) {
      top = std::atoi(argv[++i]);
      if (top < 1) return Usage("--top: want a positive integer");
    } else if (!a.empty() && a[0] == '-') {
      return Usage(("unknown flag " + a).c_str());
    } else {
      positional.push_back(a);
    }
  }
  if (positional.size() != 2) return Usage("want DB and SESSION");
  char* end = nullptr;
  const int64_t session = std::strtoll(positional[1].c_str(), &end, 10);
  if (*end != '\0' || session <= 0) return Usage("SESSION: want a positive session id");

  namespace fs = std::filesystem;
  const fs::path copy =
      fs::temp_directory_path() / ("bench_capture_tick." + std::to_string(getpid()) + ".db");
  std::error_code ec;
  fs::copy_file(positional[0], copy, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    std::fprintf(stderr, "bench_capture_tick: cannot copy %s: %s\n", positional[0].c_str(),
                 ec.message().c_str());
    return 1;
  }
  for (const char* suffix : {"-wal", "-shm"})
    if (fs::exists(positional[0] + suffix))
      fs::copy_file(positional[0] + suffix, copy.string() + suffix,
                    fs::copy_options::overwrite_existing, ec);

  std::vector<Tick> ticks;
  std::string assembly;
  {
    auto db = democap::storage::Database::Open(copy.string());
    if (!db.ok()) {
      std::fprintf(stderr, "bench_capture_tick: %s\n", db.status().ToString().c_str());
      return 1;
    }
    auto rec = (*db)->GetSession(session);
    if (!rec.ok()) {
      std::fprintf(stderr, "bench_capture_tick: %s\n", rec.status().ToString().c_str());
      return 1;
    }
    assembly = rec->assembly;
    auto status = (*db)->ReadFrames(session, 0, -1, [&](const democap::storage::FrameRecord& r) {
      Tick t;
      if (!t.frame.ParseFromString(r.data)) return false;
      t.stored_hash = t.frame.state_hash();
      for (const auto& e : t.frame.events())
        t.assembled += e.kind() == democap::v1::EVENT_KIND_ASSEMBLED;
      auto in = democap::core::TakeStoredTickInput(&t.frame);
      t.hands = std::move(in.hands);
      t.mapping = std::move(in.mapping);
      ticks.push_back(std::move(t));
      return true;
    });
    if (!status.ok()) {
      std::fprintf(stderr, "bench_capture_tick: %s\n", status.ToString().c_str());
      return 1;
    }
  }
  for (const char* suffix : {"", "-wal", "-shm"}) fs::remove(copy.string() + suffix, ec);
  if (ticks.empty()) {
    std::fprintf(stderr, "bench_capture_tick: session %lld has no frames\n",
                 static_cast<long long>(session));
    return 1;
  }

  auto catalog = democap::scene::LoadCatalog(catalog_dir);
  if (!catalog.ok()) {
    std::fprintf(stderr, "bench_capture_tick: %s\n", catalog.status().ToString().c_str());
    return 1;
  }
  auto model = (*catalog)->Find(assembly);
  if (!model.ok()) {
    std::fprintf(stderr, "bench_capture_tick: %s\n", model.status().ToString().c_str());
    return 1;
  }

  int stored_assembled = 0;
  for (const Tick& t : ticks) stored_assembled += t.assembled;
  std::vector<std::pair<double, std::string>> dear;  // (CPU ms, tick and its events), --top
  for (int r = 0; r < repeat; ++r) {
    auto scene = (*model)->NewScene();
    std::vector<double> cpu_ms, wall_ms;
    cpu_ms.reserve(ticks.size());
    wall_ms.reserve(ticks.size());
    int64_t first_differing = -1;
    int assembled = 0;
    std::vector<int> events;
    for (const Tick& t : ticks) {
      if (t.mapping) scene->SetHandMapping(*t.mapping);
      democap::v1::Frame frame = t.frame;
      const double c0 = ThreadCpuSeconds();
      const auto w0 = std::chrono::steady_clock::now();
      TimedStep(*scene, t.hands, &frame);
      const auto w1 = std::chrono::steady_clock::now();
      cpu_ms.push_back(1e3 * (ThreadCpuSeconds() - c0));
      wall_ms.push_back(std::chrono::duration<double, std::milli>(w1 - w0).count());
      if (first_differing < 0 && frame.state_hash() != t.stored_hash)
        first_differing = frame.tick();
      for (const auto& e : frame.events())
        assembled += e.kind() == democap::v1::EVENT_KIND_ASSEMBLED;
      events.push_back(frame.events_size());
      if (top > 0 && r == 0) {
        std::string kinds;
        for (const auto& e : frame.events())
          kinds += " " + democap::v1::EventKind_Name(e.kind()).substr(11) +
                   (e.mate().empty() ? "" : "(" + e.mate() + ")");
        dear.emplace_back(cpu_ms.back(), "tick " + std::to_string(frame.tick()) +
                                             (kinds.empty() ? ": no events" : ":" + kinds));
      }
    }
    if (!dear.empty()) {
      std::sort(dear.begin(), dear.end(), std::greater<>());
      for (size_t k = 0; k < dear.size() && k < static_cast<size_t>(top); ++k)
        std::printf("  %.3f ms  %s\n", dear[k].first, dear[k].second.c_str());
      dear.clear();
    }
    if (!ticks_csv.empty() && r + 1 == repeat) {
      std::FILE* out = std::fopen(ticks_csv.c_str(), "w");
      if (!out) {
        std::fprintf(stderr, "bench_capture_tick: --ticks-csv: cannot write %s\n",
                     ticks_csv.c_str());
        return 1;
      }
      std::fputs("tick,cpu_ms,wall_ms,events\n", out);
      for (size_t i = 0; i < ticks.size(); ++i)
        std::fprintf(out, "%lld,%.4f,%.4f,%d\n", static_cast<long long>(ticks[i].frame.tick()),
                     cpu_ms[i], wall_ms[i], events[i]);
      std::fclose(out);
    }
    double cpu_sum = 0;
    for (double c : cpu_ms) cpu_sum += c;
    std::printf(
        "session %lld (%s), %zu ticks, run %d: tick CPU p50 %.3f p99 %.3f max %.3f mean %.3f ms; "
        "wall p50 %.3f p99 %.3f max %.3f ms; ASSEMBLED %d (stored %d); state hashes %s\n",
        static_cast<long long>(session), assembly.c_str(), ticks.size(), r + 1,
        Percentile(cpu_ms, 50), Percentile(cpu_ms, 99), Percentile(cpu_ms, 100),
        cpu_sum / static_cast<double>(cpu_ms.size()), Percentile(wall_ms, 50),
        Percentile(wall_ms, 99), Percentile(wall_ms, 100), assembled, stored_assembled,
        first_differing < 0 ? "all equal"
                            : ("differ from tick " + std::to_string(first_differing)).c_str());
  }
  return 0;
}
