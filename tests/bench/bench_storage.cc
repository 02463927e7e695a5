// Storage budgets (DESIGN.md "Budgets"): frame ingest >= 50,000 frames/s sustained, and a
// 10-minute session (30,000 frames) read back in <= 0.5 s. 2 KB frames, as the server's are
// 1-3 KB. Files go to a fresh directory under $TMPDIR (default /tmp).
#include <stdlib.h>
#include <time.h>

#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <benchmark/benchmark.h>
#include <sqlite3.h>

#include "storage/database.h"
#include "storage/sync.h"
#include "tests/pg/pg_server.h"

namespace democap::storage {
namespace {

constexpr size_t kFrameBytes = 2048;
constexpr int64_t kTickUs = 20'000;

class BenchDir {
 public:
  BenchDir() {
    const char* tmp = getenv("TMPDIR");
    std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/democap_bench_XXXXXX";
    if (!mkdtemp(pattern.data())) abort();
    path_ = pattern;
  }
  ~BenchDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

// Distinct incompressible payloads, so that no two consecutive frames are equal.
const std::vector<std::string>& Payloads() {
  static const std::vector<std::string> payloads = [] {
    std::mt19937_64 rng(42);
    std::vector<std::string> out(64, std::string(kFrameBytes, '\0'));
    for (auto& p : out) {
      for (char& c : p) c = static_cast<char>(rng());
    }
    return out;
  }();
  return payloads;
}

std::unique_ptr<Database> OpenOrDie(const std::string& path) {
  auto db = Database::Open(path);
  if (!db.ok()) {
    fprintf(stderr, "%s\n", db.status().ToString().c_str());
    abort();
  }
  return std::move(db).value();
}

double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Enqueues `count` frames round-robin over `sessions`, retrying while the queue is full.
int64_t EnqueueFrames(Database& db, const std::vector<int64_t>& sessions,
                      std::vector<int64_t>& next_tick, int count) {
  int64_t retries = 0;
  const auto& payloads = Payloads();
  for (int i = 0; i < count; ++i) {
    const size_t s = i % sessions.size();
    const int64_t tick = next_tick[s]++;
    while (
        !db.EnqueueFrame({sessions[s], tick, tick * kTickUs, payloads[tick % payloads.size()]})) {
      ++retries;
      std::this_thread::yield();
    }
  }
  return retries;
}

// A new PostgreSQL database (issue 18): on $DEMOCAP_BENCH_PG_URL's server if set (a database
// the benchmark may fill), else on a server of tests/pg/pg_server.h (fsync off: an upper
// bound). Aborts if there is none.
std::string PgUrl() {
  if (const char* url = getenv("DEMOCAP_BENCH_PG_URL"); url && *url) return url;
  std::string why;
  std::string url = democap::testing::NewPgDatabase(&why);
  if (url.empty()) {
    fprintf(stderr, "no PostgreSQL: %s\n", why.c_str());
    abort();
  }
  return url;
}

// Frames/s through EnqueueFrame + Flush (one Flush per 10,000 frames: commit included), with
// state.range(0) sessions recording at once, into `path` (a file or a postgresql:// URL).
void FrameIngest(benchmark::State& state, const std::string& path) {
  constexpr int kFramesPerIteration = 10'000;
  auto db = OpenOrDie(path);
  std::vector<int64_t> sessions;
  for (int i = 0; i < state.range(0); ++i) sessions.push_back(*db->CreateSession({.name = "b"}));
  std::vector<int64_t> next_tick(sessions.size(), 0);
  int64_t retries = 0;
  const double cpu_start = ProcessCpuSeconds();
  for (auto _ : state) {
    retries += EnqueueFrames(*db, sessions, next_tick, kFramesPerIteration);
    if (!db->Flush().ok()) state.SkipWithError("flush failed");
  }
  const double cpu_s = ProcessCpuSeconds() - cpu_start;
  const WriterStats stats = db->writer_stats();
  // CPU of all threads per frame: steadier than wall time when other work shares the cores.
  state.counters["cpu_us_per_frame"] =
      1e6 * cpu_s / static_cast<double>(state.iterations() * kFramesPerIteration);
  state.SetItemsProcessed(state.iterations() * kFramesPerIteration);
  state.SetBytesProcessed(state.iterations() * kFramesPerIteration * kFrameBytes);
  state.counters["batches"] = static_cast<double>(stats.batches);
  state.counters["queue_full_retries"] = static_cast<double>(retries);
  state.counters["write_errors"] = static_cast<double>(stats.write_errors);
}
void BM_FrameIngest(benchmark::State& state) {
  BenchDir dir;
  FrameIngest(state, dir.File("ingest.db"));
}
void BM_FrameIngestPg(benchmark::State& state) { FrameIngest(state, PgUrl()); }
BENCHMARK(BM_FrameIngestPg)
    ->Arg(1)
    ->Arg(16)
    ->UseRealTime()
    ->MinTime(3.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FrameIngest)
    ->Arg(1)
    ->Arg(16)
    ->UseRealTime()
    ->MinTime(3.0)
    ->Unit(benchmark::kMillisecond);

// What a tick thread pays per frame: one EnqueueFrame of a ready 2 KB record, with the writer
// committing in the background (its Flush is not timed).
void BM_EnqueueFrameCall(benchmark::State& state) {
  constexpr int kBatch = 1000;
  BenchDir dir;
  auto db = OpenOrDie(dir.File("enqueue.db"));
  const int64_t id = *db->CreateSession({.name = "e"});
  std::vector<FrameRecord> frames(kBatch);
  int64_t tick = 0;
  for (auto _ : state) {
    state.PauseTiming();
    if (!db->Flush().ok()) state.SkipWithError("flush failed");
    for (auto& f : frames) {
      f = FrameRecord{id, tick, tick * kTickUs, Payloads()[tick % Payloads().size()]};
      ++tick;
    }
    state.ResumeTiming();
    for (auto& f : frames) {
      if (!db->EnqueueFrame(std::move(f))) state.SkipWithError("queue full");
    }
  }
  state.SetItemsProcessed(state.iterations() * kBatch);
}
// Fixed iterations: the untimed Flush dominates the wall time.
BENCHMARK(BM_EnqueueFrameCall)->Iterations(200)->Unit(benchmark::kMicrosecond);

// A stored 30,000-frame session (10 minutes at 50 Hz), recorded interleaved with 3 others.
struct StoredSession {
  static constexpr int kFrames = 30'000;
  static constexpr int kSessions = 4;
  explicit StoredSession(bool pg = false) : db(OpenOrDie(pg ? PgUrl() : dir.File("read.db"))) {
    std::vector<int64_t> sessions;
    for (int i = 0; i < kSessions; ++i) sessions.push_back(*db->CreateSession({.name = "r"}));
    std::vector<int64_t> next_tick(sessions.size(), 0);
    EnqueueFrames(*db, sessions, next_tick, kFrames * kSessions);
    if (!db->Flush().ok()) abort();
    id = sessions[1];
  }
  BenchDir dir;
  std::unique_ptr<Database> db;
  int64_t id = 0;
};

StoredSession& Stored() {
  static StoredSession stored;  // built on first use, removed at exit
  return stored;
}

StoredSession& StoredPg() {
  static StoredSession stored(/*pg=*/true);
  return stored;
}

void ReadSession30k(benchmark::State& state, StoredSession& s) {
  int64_t frames = 0, bytes = 0;
  for (auto _ : state) {
    frames = bytes = 0;
    Status status = s.db->ReadFrames(s.id, 0, -1, [&](const FrameRecord& f) {
      ++frames;
      bytes += static_cast<int64_t>(f.data.size());
      return true;
    });
    if (!status.ok() || frames != StoredSession::kFrames) state.SkipWithError("bad read");
    benchmark::DoNotOptimize(bytes);
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.SetBytesProcessed(state.iterations() * bytes);
}
void BM_ReadSession30k(benchmark::State& state) { ReadSession30k(state, Stored()); }
void BM_ReadSession30kPg(benchmark::State& state) { ReadSession30k(state, StoredPg()); }
BENCHMARK(BM_ReadSession30kPg)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadSession30k)->UseRealTime()->Unit(benchmark::kMillisecond);

// Read time against session length (issue 17 item 3): one stored session of N frames (2 KB
// each), recorded interleaved with one other session of the same length, read back whole.
// One database at a time (the previous argument's is removed): at 100k frames it is ~400 MB.
//   bench_storage --benchmark_filter='BM_ReadSession(Pg)?/' --benchmark_out=read.json
//       --benchmark_out_format=json   (stdout has the storage log lines)
//   /usr/bin/python3 docs/tools/plot_read_vs_frames.py read.json docs/img/read-vs-frames.png
struct StoredOfLength {
  StoredOfLength(bool pg, int n) : frames(n), db(OpenOrDie(pg ? PgUrl() : dir.File("len.db"))) {
    std::vector<int64_t> sessions;
    for (int i = 0; i < 2; ++i) sessions.push_back(*db->CreateSession({.name = "len"}));
    std::vector<int64_t> next_tick(sessions.size(), 0);
    EnqueueFrames(*db, sessions, next_tick, 2 * frames);
    if (!db->Flush().ok()) abort();
    id = sessions[0];
  }
  int frames;
  BenchDir dir;
  std::unique_ptr<Database> db;
  int64_t id = 0;
};

void ReadSessionOfLength(benchmark::State& state, bool pg) {
  static std::unique_ptr<StoredOfLength> stored;
  static std::pair<bool, int> key{false, -1};
  const int n = static_cast<int>(state.range(0));
  if (!stored || key != std::pair{pg, n}) {
    stored.reset();  // the previous length's files go first
    stored = std::make_unique<StoredOfLength>(pg, n);
    key = {pg, n};
  }
  int64_t frames = 0, bytes = 0;
  for (auto _ : state) {
    frames = bytes = 0;
    Status status = stored->db->ReadFrames(stored->id, 0, -1, [&](const FrameRecord& f) {
      ++frames;
      bytes += static_cast<int64_t>(f.data.size());
      return true;
    });
    if (!status.ok() || frames != n) state.SkipWithError("bad read");
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["frames"] = static_cast<double>(n);
  state.SetItemsProcessed(state.iterations() * frames);
  state.SetBytesProcessed(state.iterations() * bytes);
}
void BM_ReadSession(benchmark::State& state) { ReadSessionOfLength(state, false); }
void BM_ReadSessionPg(benchmark::State& state) { ReadSessionOfLength(state, true); }
BENCHMARK(BM_ReadSession)
    ->Arg(1'000)
    ->Arg(3'000)
    ->Arg(10'000)
    ->Arg(30'000)
    ->Arg(100'000)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ReadSessionPg)
    ->Arg(1'000)
    ->Arg(3'000)
    ->Arg(10'000)
    ->Arg(30'000)
    ->Arg(100'000)
    ->UseRealTime()
    ->Unit(benchmark::kMillisecond);

// frame_count/last_tick as the writer maintains them (one row read) ...
void BM_SessionCountsMaintained(benchmark::State& state) {
  StoredSession& s = Stored();
  for (auto _ : state) benchmark::DoNotOptimize(s.db->GetSession(s.id)->frame_count);
}
BENCHMARK(BM_SessionCountsMaintained)->Unit(benchmark::kMicrosecond);

// ... against computing them on read from the covering (session, tick) index.
void BM_SessionCountsComputed(benchmark::State& state) {
  StoredSession& s = Stored();
  sqlite3* db = nullptr;
  sqlite3_open_v2(s.db->path().c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  sqlite3_stmt* stmt = nullptr;
  sqlite3_prepare_v2(db, "SELECT count(*), max(tick) FROM frames WHERE session = ?1", -1, &stmt,
                     nullptr);
  sqlite3_bind_int64(stmt, 1, s.id);
  for (auto _ : state) {
    if (sqlite3_step(stmt) != SQLITE_ROW ||
        sqlite3_column_int64(stmt, 0) != StoredSession::kFrames) {
      state.SkipWithError("bad count");
    }
    sqlite3_reset(stmt);
  }
  sqlite3_finalize(stmt);
  sqlite3_close(db);
}
BENCHMARK(BM_SessionCountsComputed)->Unit(benchmark::kMicrosecond);

// `session list` over an archive of 10,000 sessions (issue 18's goal: <= 50 ms), filtered by
// status, assembly and operator as `democap session list` filters, newest 50 first.
struct Archive10k {
  static constexpr int kSessions = 10'000;
  explicit Archive10k(bool pg) : db(OpenOrDie(pg ? PgUrl() : dir.File("archive.db"))) {
    const char* assemblies[] = {"airplane", "cassette", "cube", "gearbox"};
    const char* operators[] = {"ann", "bob", "cy"};
    for (int i = 0; i < kSessions; ++i) {
      const int64_t id = *db->CreateSession({.assembly = assemblies[i % 4],
                                             .name = "s",
                                             .operator_name = operators[i % 3],
                                             .created_us = 1'000'000 * int64_t{i}});
      if (i % 2 == 0 && !db->FinishSession(id, SessionStatus::kEnded, 1, "").ok()) abort();
    }
  }
  BenchDir dir;
  std::unique_ptr<Database> db;
};

void ListSessions10k(benchmark::State& state, Archive10k& a) {
  size_t listed = 0;
  for (auto _ : state) {
    auto got = a.db->ListSessions(
        {.status = SessionStatus::kEnded, .assembly = "cube", .operator_name = "bob", .limit = 50});
    if (!got.ok()) state.SkipWithError("list failed");
    listed = got.ok() ? got->size() : 0;
  }
  state.counters["listed"] = static_cast<double>(listed);
}
void BM_ListSessions10k(benchmark::State& state) {
  static Archive10k archive(/*pg=*/false);
  ListSessions10k(state, archive);
}
void BM_ListSessions10kPg(benchmark::State& state) {
  static Archive10k archive(/*pg=*/true);
  ListSessions10k(state, archive);
}
BENCHMARK(BM_ListSessions10kPg)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ListSessions10k)->Unit(benchmark::kMillisecond);

// Sync (issue 18 item 3, storage/sync.h): one ended 30,000-frame session of a station's SQLite
// file pushed to the archive, each iteration as a new station (so never "already there"):
// session row, binary COPY in 4 MB parts, the read-back verification, COMMIT, the mark.
void BM_SyncSession30kPg(benchmark::State& state) {
  static BenchDir dir;
  static const std::string station = [] {
    const std::string file = dir.File("station.db");
    auto db = OpenOrDie(file);
    const int64_t id = *db->CreateSession({.name = "long"});
    std::vector<int64_t> next_tick(1, 0);
    EnqueueFrames(*db, {id}, next_tick, StoredSession::kFrames);
    if (!db->FinishSession(id, SessionStatus::kEnded, 1, "").ok()) abort();
    return file;
  }();
  const std::string url = PgUrl();
  int round = 0;
  for (auto _ : state) {
    state.PauseTiming();
    sqlite3* db = nullptr;
    if (sqlite3_open(station.c_str(), &db) != SQLITE_OK ||
        sqlite3_exec(db, "UPDATE sessions SET archived_us = 0", nullptr, nullptr, nullptr) !=
            SQLITE_OK)
      abort();
    sqlite3_close(db);
    state.ResumeTiming();
    auto r = SyncToArchive(station, url, {.station = "bench-" + std::to_string(++round)});
    if (!r.ok() || r->frames != StoredSession::kFrames) {
      state.SkipWithError(r.ok() ? "wrong frame count" : r.status().message().c_str());
      break;
    }
  }
  state.SetItemsProcessed(state.iterations() * StoredSession::kFrames);
  state.SetBytesProcessed(state.iterations() * StoredSession::kFrames * int64_t{kFrameBytes});
}
BENCHMARK(BM_SyncSession30kPg)->Iterations(3)->UseRealTime()->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace democap::storage

BENCHMARK_MAIN();
