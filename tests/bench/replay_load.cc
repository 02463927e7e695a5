#include "tests/bench/replay_load.h"

#include <grpcpp/grpcpp.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/common/clock.h"
#include "storage/database.h"

namespace democap::bench {
namespace {

namespace fs = std::filesystem;
constexpr int64_t kTickUs = 20'000;

// CPU seconds (user + system) and resident bytes of a process, from /proc.
struct ProcessUsage {
  double cpu_s = 0;
  int64_t rss_bytes = 0;
};

ProcessUsage ReadUsage(int pid) {
  ProcessUsage u;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  // Fields after the command (which may hold spaces) start after the last ')'.
  std::istringstream rest(line.substr(line.rfind(')') + 2));
  std::string field;
  long long utime = 0, stime = 0;
  for (int i = 3; rest >> field; ++i) {
    if (i == 14) utime = std::stoll(field);
    if (i == 15) {
      stime = std::stoll(field);
      break;
    }
  }
  u.cpu_s = static_cast<double>(utime + stime) / static_cast<double>(sysconf(_SC_CLK_TCK));
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) u.rss_bytes = std::stoll(line.substr(6)) * 1024;
  return u;
}

// One replayed session: filled by its viewer and tracker threads.
struct Replay {
  const ReplaySource* source = nullptr;
  std::string id;
  std::mutex mu;
  std::condition_variable cv;
  bool phased = false;          // the first update arrived: the tick schedule is known
  int64_t first_tick = 0;       // its tick
  int64_t phase_tick = 0;       // the newest update's tick; guarded by mu
  int64_t tick_steady_us = 0;   // when phase_tick was due, this process's steady clock; mu
  int64_t shift = 0;            // replayed tick = original tick + shift
  int64_t last_tick_seen = -1;  // guarded by mu
  std::unordered_map<uint64_t, int64_t> sent_us;  // sequence -> send time; guarded by mu
  std::vector<int64_t> latencies_us;              // guarded by mu
  std::vector<std::pair<int64_t, std::string>> assembled;
  int64_t samples_sent = 0, late_sends = 0;
  democap::v1::TickStats stats;
  bool failed = false;
};

void Viewer(const std::shared_ptr<grpc::Channel>& channel, Replay* r) {
  auto stub = democap::v1::ViewerService::NewStub(channel);
  grpc::ClientContext ctx;
  democap::v1::SubscribeRequest req;
  req.set_session_id(r->id);
  auto reader = stub->Subscribe(&ctx, req);
  democap::v1::SceneUpdate u;
  uint64_t last_seq = UINT64_MAX;
  while (reader->Read(&u)) {
    const int64_t now = SteadyNowUs();
    const auto& f = u.frame();
    std::lock_guard lock(r->mu);
    // Each tick ran lateness_us after it was due, its wall_time_us taken at
    // its start (the wall clock of this machine is the server's: same host).
    // Taken from every update, so the schedule follows a rebased server.
    r->tick_steady_us = f.wall_time_us() - f.lateness_us() + (now - WallNowUs());
    r->phase_tick = f.tick();
    if (!r->phased) {
      r->first_tick = f.tick();
      r->phased = true;
    }
    r->last_tick_seen = f.tick();
    r->cv.notify_all();
    for (const auto& e : f.events())
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED)
        r->assembled.emplace_back(f.tick(), e.mate());
    for (const auto& h : f.hands()) {
      if (h.input_sequence() == last_seq) continue;
      last_seq = h.input_sequence();
      auto it = r->sent_us.find(last_seq);
      if (it != r->sent_us.end()) {
        r->latencies_us.push_back(now - it->second);
        r->sent_us.erase(it);
      }
    }
  }
  reader->Finish();
}

void Tracker(const std::shared_ptr<grpc::Channel>& channel, const ReplayOptions& options,
             Replay* r) {
  {
    std::unique_lock lock(r->mu);
    r->cv.wait(lock, [&] { return r->phased; });
    // Two ticks of margin after the first one seen; a capture whose hands
    // came earlier than that replays shifted (said in the report).
    const int64_t t0 = r->source->applied.empty() ? 0 : r->source->applied.front().first;
    r->shift = std::max<int64_t>(0, r->first_tick + 2 - t0);
  }
  auto stub = democap::v1::TrackerService::NewStub(channel);
  grpc::ClientContext ctx;
  auto stream = stub->StreamHands(&ctx);
  std::thread acks([&] {
    democap::v1::HandAck a;
    while (stream->Read(&a)) {
    }
  });
  for (const auto& [tick, sample] : r->source->applied) {
    int64_t due;
    {
      std::lock_guard lock(r->mu);
      due = r->tick_steady_us + (tick + r->shift - r->phase_tick) * kTickUs - options.lead_us;
    }
    const int64_t now = SteadyNowUs();
    if (now < due)
      std::this_thread::sleep_for(std::chrono::microseconds(due - now));
    else
      r->late_sends += now - due > options.lead_us;  // sent after its tick started
    democap::v1::HandFrame msg = sample;
    msg.set_session_id(r->id);
    {
      std::lock_guard lock(r->mu);
      r->sent_us[msg.sequence()] = SteadyNowUs();
    }
    ++r->samples_sent;
    if (!stream->Write(msg)) {
      r->failed = true;
      break;
    }
  }
  stream->WritesDone();
  acks.join();
  if (auto st = stream->Finish(); !st.ok()) {
    std::fprintf(stderr, "session %s: StreamHands: %s\n", r->id.c_str(),
                 st.error_message().c_str());
    r->failed = true;
  }
  // The original's last tick is where it ended: wait for it, then end.
  std::unique_lock lock(r->mu);
  r->cv.wait(lock, [&] { return r->last_tick_seen >= r->source->last_tick + r->shift; });
}

// The tick threads' own figures (TickCapacity.load, issue 17 item 4).
democap::v1::TickLoad ServerLoad(democap::v1::SessionService::Stub* sessions) {
  democap::v1::ListSessionsRequest req;
  req.set_status(democap::v1::SESSION_STATUS_LIVE);
  req.set_page_size(1);
  democap::v1::ListSessionsResponse resp;
  grpc::ClientContext ctx;
  if (!sessions->ListSessions(&ctx, req, &resp).ok()) return {};
  return resp.capacity().load();
}

}  // namespace

double PercentileMs(std::vector<int64_t> us, double p) {
  if (us.empty()) return 0;
  const size_t k = std::min(us.size() - 1, static_cast<size_t>(static_cast<double>(us.size()) * p));
  std::nth_element(us.begin(), us.begin() + static_cast<std::ptrdiff_t>(k), us.end());
  return static_cast<double>(us[k]) / 1000.0;
}

Result<std::vector<ReplaySource>> LoadReplaySources(const std::string& db_path,
                                                    const std::vector<int64_t>& ids,
                                                    const std::string& scratch_dir) {
  std::error_code ec;
  if (!fs::is_regular_file(db_path, ec)) return NotFound(db_path + ": no such database file");
  fs::create_directories(scratch_dir, ec);
  const fs::path copy = fs::path(scratch_dir) / "replay-source.db";
  for (const std::string suffix : {"", "-wal"}) {
    if (!fs::exists(db_path + suffix)) continue;
    fs::copy_file(db_path + suffix, copy.string() + suffix, fs::copy_options::overwrite_existing,
                  ec);
    if (ec) return IoError(db_path + suffix + ": cannot copy: " + ec.message());
  }
  auto db = storage::Database::Open(copy.string());
  if (!db.ok()) return db.status();
  std::vector<ReplaySource> out;
  for (int64_t id : ids) {
    auto rec = (*db)->GetSession(id);
    if (!rec.ok())
      return NotFound(db_path + ": session " + std::to_string(id) + ": " + rec.status().message());
    ReplaySource s;
    s.id = id;
    s.assembly = rec->assembly;
    s.settings = rec->settings;
    s.last_tick = rec->last_tick;
    Status st = (*db)->ReadInputs(id, 0, -1, [&](const storage::InputRecord& in) {
      if (!in.applied) return true;
      democap::v1::HandFrame f;
      if (!f.ParseFromString(in.data)) return true;
      if (!s.applied.empty() && s.applied.back().first == in.tick) ++s.ticks_with_two_samples;
      s.applied.emplace_back(in.tick, std::move(f));
      return true;
    });
    if (!st.ok()) return st;
    st = (*db)->ReadEvents(id, {democap::v1::EVENT_KIND_ASSEMBLED},
                           [&](const storage::EventRecord& e) {
                             democap::v1::Event ev;
                             if (ev.ParseFromString(e.data))
                               s.assembled.emplace_back(e.tick, ev.mate());
                             return true;
                           });
    if (!st.ok()) return st;
    if (s.applied.empty())
      return FailedPrecondition(db_path + ": session " + std::to_string(id) +
                                " has no applied hand samples to replay");
    out.push_back(std::move(s));
  }
  return out;
}

int RunReplay(const std::vector<ReplaySource>& sources, const ReplayOptions& options) {
  auto channel = grpc::CreateChannel(options.address, grpc::InsecureChannelCredentials());
  auto sessions = democap::v1::SessionService::NewStub(channel);
  const ProcessUsage before =
      options.server_pid > 0 ? ReadUsage(options.server_pid) : ProcessUsage{};
  const democap::v1::TickLoad load_before = ServerLoad(sessions.get());
  std::vector<std::unique_ptr<Replay>> replays;
  for (int i = 0; i < options.sessions; ++i) {
    if (i > 0 && options.stagger_us > 0)
      std::this_thread::sleep_for(std::chrono::microseconds(options.stagger_us));
    auto r = std::make_unique<Replay>();
    r->source = &sources[static_cast<size_t>(i) % sources.size()];
    democap::v1::CreateSessionRequest req;
    if (!req.ParseFromString(r->source->settings)) req.set_assembly(r->source->assembly);
    req.set_name("replay of " + std::to_string(r->source->id));
    democap::v1::Session s;
    grpc::ClientContext ctx;
    if (auto st = sessions->CreateSession(&ctx, req, &s); !st.ok()) {
      std::fprintf(stderr, "CreateSession (replay %d of session %lld): %s\n", i,
                   static_cast<long long>(r->source->id), st.error_message().c_str());
      return 1;
    }
    r->id = s.id();
    replays.push_back(std::move(r));
  }
  std::vector<std::thread> viewers, trackers;
  for (auto& r : replays) viewers.emplace_back(Viewer, channel, r.get());
  for (auto& r : replays) trackers.emplace_back(Tracker, channel, std::cref(options), r.get());
  for (auto& t : trackers) t.join();
  const ProcessUsage during =
      options.server_pid > 0 ? ReadUsage(options.server_pid) : ProcessUsage{};
  const democap::v1::TickLoad load_during = ServerLoad(sessions.get());
  for (auto& r : replays) {
    democap::v1::Session s;
    grpc::ClientContext c1;
    democap::v1::GetSessionRequest g;
    g.set_id(r->id);
    if (sessions->GetSession(&c1, g, &s).ok()) r->stats = s.tick_stats();
    grpc::ClientContext c2;
    democap::v1::EndSessionRequest e;
    e.set_id(r->id);
    sessions->EndSession(&c2, e, &s);
  }
  for (auto& t : viewers) t.join();

  int differed = 0, failed = 0;
  int64_t ticks = 0, late = 0, rebased = 0;
  double tick_p99 = 0, tick_max = 0, cpu_p99 = 0;
  std::vector<int64_t> all;
  std::string json_sessions;
  for (auto& r : replays) {
    std::vector<std::pair<int64_t, std::string>> expected;
    for (const auto& [t, mate] : r->source->assembled) expected.emplace_back(t + r->shift, mate);
    const bool same = expected == r->assembled;
    differed += !same;
    failed += r->failed;
    ticks += r->stats.ticks();
    late += r->stats.late_ticks();
    rebased += r->stats.rebased();
    tick_p99 = std::max(tick_p99, r->stats.tick_duration_p99_ms());
    tick_max = std::max(tick_max, r->stats.tick_duration_max_ms());
    cpu_p99 = std::max(cpu_p99, r->stats.tick_cpu_p99_ms());
    all.insert(all.end(), r->latencies_us.begin(), r->latencies_us.end());
    std::string got;
    for (const auto& [t, mate] : r->assembled) got += " " + mate + "@" + std::to_string(t);
    std::printf(
        "session %s (replay of %lld, shift %lld): %s; assembled%s; ticks %lld, late %lld, "
        "rebased %lld, tick compute p50 %.3f p99 %.3f max %.3f ms (CPU p50 %.3f p99 %.3f), "
        "sample->viewer p99 %.2f ms, samples %lld (%lld sent late)\n",
        r->id.c_str(), static_cast<long long>(r->source->id), static_cast<long long>(r->shift),
        same ? "same ASSEMBLED ticks as the original" : "DIFFERS from the original",
        got.empty() ? " nothing" : got.c_str(), static_cast<long long>(r->stats.ticks()),
        static_cast<long long>(r->stats.late_ticks()), static_cast<long long>(r->stats.rebased()),
        r->stats.tick_duration_p50_ms(), r->stats.tick_duration_p99_ms(),
        r->stats.tick_duration_max_ms(), r->stats.tick_cpu_p50_ms(), r->stats.tick_cpu_p99_ms(),
        PercentileMs(r->latencies_us, 0.99), static_cast<long long>(r->samples_sent),
        static_cast<long long>(r->late_sends));
    char js[512];
    std::snprintf(js, sizeof js,
                  "%s{\"id\":\"%s\",\"source\":%lld,\"shift\":%lld,\"same\":%s,\"ticks\":%lld,"
                  "\"late\":%lld,\"rebased\":%lld,\"tick_p50_ms\":%.4f,\"tick_p99_ms\":%.4f,"
                  "\"tick_max_ms\":%.4f,\"tick_cpu_p99_ms\":%.4f,\"sample_viewer_p99_ms\":%.3f,"
                  "\"late_sends\":%lld}",
                  json_sessions.empty() ? "" : ",", r->id.c_str(),
                  static_cast<long long>(r->source->id), static_cast<long long>(r->shift),
                  same ? "true" : "false", static_cast<long long>(r->stats.ticks()),
                  static_cast<long long>(r->stats.late_ticks()),
                  static_cast<long long>(r->stats.rebased()), r->stats.tick_duration_p50_ms(),
                  r->stats.tick_duration_p99_ms(), r->stats.tick_duration_max_ms(),
                  r->stats.tick_cpu_p99_ms(), PercentileMs(r->latencies_us, 0.99),
                  static_cast<long long>(r->late_sends));
    json_sessions += js;
  }
  std::vector<double> p50s, p99s;
  for (auto& r : replays) {
    p50s.push_back(r->stats.tick_duration_p50_ms());
    p99s.push_back(r->stats.tick_duration_p99_ms());
  }
  std::sort(p50s.begin(), p50s.end());
  std::sort(p99s.begin(), p99s.end());
  const double median_p50 = p50s.empty() ? 0 : p50s[p50s.size() / 2];
  const double median_p99 = p99s.empty() ? 0 : p99s[p99s.size() / 2];
  std::printf(
      "replay: %d sessions, %d same as their original, %d differ, %d failed; ticks %lld, late "
      "%lld (%.3f %%), rebased %lld; worst tick compute p99 %.3f ms, max %.3f ms, CPU p99 %.3f "
      "ms; "
      "sample->viewer p50 %.2f "
      "p99 %.2f max %.2f ms\n",
      options.sessions, options.sessions - differed, differed, failed,
      static_cast<long long>(ticks), static_cast<long long>(late),
      ticks ? 100.0 * static_cast<double>(late) / static_cast<double>(ticks) : 0.0,
      static_cast<long long>(rebased), tick_p99, tick_max, cpu_p99, PercentileMs(all, 0.5),
      PercentileMs(all, 0.99), PercentileMs(all, 1.0));
  if (options.server_pid > 0 && ticks > 0)
    std::printf(
        "server: CPU %.3f ms per tick (all threads), RSS %.1f MB before, %.1f MB with the "
        "sessions (%.2f MB per session)\n",
        1000.0 * (during.cpu_s - before.cpu_s) / static_cast<double>(ticks),
        static_cast<double>(before.rss_bytes) / 1e6, static_cast<double>(during.rss_bytes) / 1e6,
        static_cast<double>(during.rss_bytes - before.rss_bytes) / 1e6 /
            static_cast<double>(options.sessions));
  const int64_t load_ticks = load_during.ticks() - load_before.ticks();
  const double tick_cpu_ms =
      load_ticks > 0
          ? (load_during.tick_cpu_ms_total() - load_before.tick_cpu_ms_total()) / load_ticks
          : 0;
  if (load_ticks > 0)
    std::printf("tick threads: CPU %.3f ms per tick (%lld ticks, the server's TickLoad)\n",
                tick_cpu_ms, static_cast<long long>(load_ticks));
  if (!options.json_path.empty()) {
    const double cpu_per_tick =
        options.server_pid > 0 && ticks > 0
            ? 1000.0 * (during.cpu_s - before.cpu_s) / static_cast<double>(ticks)
            : 0;
    FILE* out = std::fopen(options.json_path.c_str(), "w");
    if (!out) {
      std::fprintf(stderr, "%s: cannot write\n", options.json_path.c_str());
      return 1;
    }
    std::fprintf(
        out,
        "{\"sessions\":%d,\"same\":%d,\"differ\":%d,\"failed\":%d,\"ticks\":%lld,"
        "\"late\":%lld,\"rebased\":%lld,\"worst_tick_p99_ms\":%.4f,\"worst_tick_max_ms\":%.4f,"
        "\"median_tick_p50_ms\":%.4f,\"median_tick_p99_ms\":%.4f,"
        "\"sample_viewer_p50_ms\":%.3f,\"sample_viewer_p99_ms\":%.3f,"
        "\"sample_viewer_max_ms\":%.3f,\"server_cpu_ms_per_tick\":%.4f,"
        "\"tick_thread_cpu_ms_per_tick\":%.4f,\"rss_before_bytes\":%lld,"
        "\"rss_during_bytes\":%lld,\"per_session\":[%s]}\n",
        options.sessions, options.sessions - differed, differed, failed,
        static_cast<long long>(ticks), static_cast<long long>(late),
        static_cast<long long>(rebased), tick_p99, tick_max, median_p50, median_p99,
        PercentileMs(all, 0.5), PercentileMs(all, 0.99), PercentileMs(all, 1.0), cpu_per_tick,
        tick_cpu_ms, static_cast<long long>(before.rss_bytes),
        static_cast<long long>(during.rss_bytes), json_sessions.c_str());
    std::fclose(out);
  }
  if (failed) return 1;
  return differed ? 3 : 0;
}

}  // namespace democap::bench
