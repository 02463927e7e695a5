// democap-loadgen: a load-generating client for the live path. It starts a
// real democap-server in this process on loopback (or uses --server), opens
// N sessions, each with one tracker streaming a real Leap recording at its
// own rate and one viewer, and measures:
//  - tracker sample -> first viewer update carrying it (HandState.input_sequence), p50/p99/max;
//  - the sessions' tick lateness and late/rebased ticks (GetSession);
// It runs for a bounded time and stops by itself.
// With --replay DB --ids ID,... it instead replays stored captures into N
// physics sessions (tests/bench/replay_load.h, docs/benchmarks.md).
#include <grpcpp/grpcpp.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <mutex>
#include <sstream>
#include <thread>
#include <unordered_map>

#include "clients/leap/leap_json.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/common/clock.h"
#include "server/common/flags.h"
#include "server/rpc/capture_server.h"
#include "tests/bench/replay_load.h"

namespace {

using Clock = std::chrono::steady_clock;

struct SessionLoad {
  std::string id;
  std::mutex mu;
  std::unordered_map<uint64_t, int64_t> sent_us;  // sequence -> send time; guarded by mu
  std::vector<int64_t> latencies_us;              // guarded by mu
  int64_t updates = 0, dropped = 0;
};

}  // namespace

int main(int argc, char** argv) {
  democap::Flags flags(
      "democap-loadgen [--sessions N] [--seconds S]\n"
      "       democap-loadgen --replay DB --ids ID[,ID...] [--sessions N]",
      "Load on the live path: N sessions, each with a tracker and a viewer; with --replay, N\n"
      "physics sessions replaying the hand samples stored captures applied, each checked\n"
      "against its original.");
  flags.Add("sessions", "N", "1", "concurrent live sessions");
  flags.Add("seconds", "S", "10", "how long to stream (bounded: at most 120)");
  flags.Add("server", "ADDR", "",
            "use this server instead of starting one in-process (which has no tick budget and "
            "no --max-sessions, as --tick-budget 0 --max-sessions 0)");
  flags.Add("recording", "FILE", std::string(DEMOCAP_SOURCE_DIR) + "/tests/data/leap/pinch.json",
            "Leap JSON recording, looped");
  flags.Add("replay", "DB", "", "replay captures stored in this SQLite file (read from a copy)");
  flags.Add("ids", "ID,...", "", "with --replay: the sessions to replay, taken in turn");
  flags.Add("catalog", "DIR", std::string(DEMOCAP_SOURCE_DIR) + "/server/catalog",
            "assembly folders of the in-process server");
  flags.Add("server-pid", "PID", "0",
            "with --server: read that process's CPU time and RSS from /proc (in-process: this "
            "process, client threads included)");
  flags.Add("json", "FILE", "", "with --replay: also write the figures as JSON to FILE");
  flags.Add("stagger-ms", "MS", "0",
            "with --replay: pause between creating two sessions (0: all at once)");
  if (auto s = flags.Parse(argc, argv); !s.ok() || flags.help_requested()) {
    std::fputs(s.ok() ? flags.Help().c_str() : (s.message() + "\n").c_str(),
               s.ok() ? stdout : stderr);
    return s.ok() ? 0 : 2;
  }
  const int n = static_cast<int>(flags.GetInt("sessions").ok() ? *flags.GetInt("sessions") : 1);
  const double seconds =
      std::min(120.0, flags.GetDouble("seconds").ok() ? *flags.GetDouble("seconds") : 10);
  if (n < 1 || n > 256) {
    std::fprintf(stderr, "--sessions: %d is not in [1, 256]\n", n);
    return 2;
  }
  const auto stagger = flags.GetDouble("stagger-ms");
  if (!stagger.ok() || *stagger < 0 || *stagger > 60'000) {
    std::fprintf(stderr, "--stagger-ms: want a number of ms in [0, 60000]\n");
    return 2;
  }
  const bool replay = flags.IsSet("replay");
  std::vector<democap::bench::ReplaySource> sources;
  auto dir =
      std::filesystem::temp_directory_path() / ("democap-loadgen-" + std::to_string(getpid()));
  if (replay) {
    std::vector<int64_t> ids;
    std::stringstream list(flags.Get("ids"));
    for (std::string item; std::getline(list, item, ',');) {
      char* end = nullptr;
      const long long id = std::strtoll(item.c_str(), &end, 10);
      if (item.empty() || *end != '\0' || id <= 0) {
        std::fprintf(stderr, "--ids: '%s' is not a session id\n", item.c_str());
        return 2;
      }
      ids.push_back(id);
    }
    if (ids.empty()) {
      std::fprintf(stderr, "--replay needs --ids ID[,ID...]\n");
      return 2;
    }
    auto loaded = democap::bench::LoadReplaySources(flags.Get("replay"), ids, dir.string());
    if (!loaded.ok()) {
      std::fprintf(stderr, "%s\n", loaded.status().message().c_str());
      std::filesystem::remove_all(dir);
      return 1;
    }
    sources = std::move(loaded).value();
  }
  auto rec = democap::leap::LoadLeapJson(flags.Get("recording"));
  if (!rec.ok()) {
    std::fprintf(stderr, "%s\n", rec.status().message().c_str());
    return 1;
  }

  std::unique_ptr<democap::rpc::CaptureServer> server;
  std::string address = flags.Get("server");
  if (address.empty()) {
    std::filesystem::create_directories(dir);
    democap::rpc::ServerConfig config;
    config.listen = "127.0.0.1:0";
    config.db_path = (dir / "load.db").string();
    if (replay) config.catalog_dir = flags.Get("catalog");
    // A load client measures what the sessions cost; admission would refuse the 7th airplane
    // on the default budget (its estimate is 5 ms until measured). No budget, no cap.
    config.session.tick_budget_fraction = 0;
    config.session.max_sessions = 0;
    spdlog::set_level(spdlog::level::warn);
    auto s = democap::rpc::CaptureServer::Start(config);
    if (!s.ok()) {
      std::fprintf(stderr, "%s\n", s.status().message().c_str());
      return 1;
    }
    server = std::move(s).value();
    address = server->address();
  }
  if (replay) {
    democap::bench::ReplayOptions options;
    options.address = address;
    options.sessions = n;
    const auto pid = flags.GetInt("server-pid");
    options.server_pid = server ? getpid() : (pid.ok() ? static_cast<int>(*pid) : 0);
    options.json_path = flags.Get("json");
    options.stagger_us = static_cast<int64_t>(*stagger * 1000);
    const int rc = democap::bench::RunReplay(sources, options);
    server.reset();
    std::filesystem::remove_all(dir);
    return rc;
  }
  auto channel = grpc::CreateChannel(address, grpc::InsecureChannelCredentials());
  auto sessions = democap::v1::SessionService::NewStub(channel);

  std::vector<std::unique_ptr<SessionLoad>> loads;
  for (int i = 0; i < n; ++i) {
    auto l = std::make_unique<SessionLoad>();
    democap::v1::CreateSessionRequest req;
    req.set_name("loadgen");
    democap::v1::Session s;
    grpc::ClientContext ctx;
    if (auto st = sessions->CreateSession(&ctx, req, &s); !st.ok()) {
      std::fprintf(stderr, "CreateSession: %s\n", st.error_message().c_str());
      return 1;
    }
    l->id = s.id();
    loads.push_back(std::move(l));
  }

  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  for (auto& lp : loads) {
    SessionLoad* l = lp.get();
    threads.emplace_back([&, l] {  // viewer
      auto stub = democap::v1::ViewerService::NewStub(channel);
      grpc::ClientContext ctx;
      democap::v1::SubscribeRequest req;
      req.set_session_id(l->id);
      auto reader = stub->Subscribe(&ctx, req);
      democap::v1::SceneUpdate u;
      uint64_t last_seq = UINT64_MAX;
      while (reader->Read(&u)) {
        const int64_t now = democap::SteadyNowUs();
        l->updates++;
        l->dropped = u.dropped_total();
        for (const auto& h : u.frame().hands()) {
          if (h.input_sequence() == last_seq) continue;
          last_seq = h.input_sequence();
          std::lock_guard lock(l->mu);
          auto it = l->sent_us.find(last_seq);
          if (it != l->sent_us.end()) {
            l->latencies_us.push_back(now - it->second);
            l->sent_us.erase(it);
          }
        }
      }
      reader->Finish();
    });
    threads.emplace_back([&, l] {  // tracker
      auto stub = democap::v1::TrackerService::NewStub(channel);
      grpc::ClientContext ctx;
      auto stream = stub->StreamHands(&ctx);
      std::thread acks([&] {
        democap::v1::HandAck a;
        while (stream->Read(&a)) {
        }
      });
      const auto start = Clock::now();
      const int64_t loop_us = rec->duration_us + 9000;
      uint64_t seq = 0;
      for (int64_t loop = 0; !stop; ++loop) {
        for (const auto& tf : rec->frames) {
          const auto due = start + std::chrono::microseconds(loop * loop_us + tf.t_us);
          if (due - start > std::chrono::duration<double>(seconds)) {
            stop = true;
            break;
          }
          std::this_thread::sleep_until(due);
          auto msg = tf.frame;
          msg.set_session_id(l->id);
          msg.set_sequence(seq);
          {
            std::lock_guard lock(l->mu);
            l->sent_us[seq] = democap::SteadyNowUs();
          }
          ++seq;
          if (!stream->Write(msg)) break;
        }
      }
      stream->WritesDone();
      acks.join();
      stream->Finish();
    });
  }
  for (size_t i = 1; i < threads.size(); i += 2) threads[i].join();

  std::vector<int64_t> all;
  int64_t late = 0, rebased = 0, ticks = 0, dropped = 0;
  double p99_lateness = 0, max_lateness = 0, p99_tick = 0;
  for (auto& l : loads) {
    democap::v1::GetSessionRequest g;
    g.set_id(l->id);
    democap::v1::Session s;
    grpc::ClientContext ctx;
    sessions->GetSession(&ctx, g, &s);
    late += s.tick_stats().late_ticks();
    rebased += s.tick_stats().rebased();
    ticks += s.tick_stats().ticks();
    p99_lateness = std::max(p99_lateness, s.tick_stats().lateness_p99_ms());
    max_lateness = std::max(max_lateness, s.tick_stats().lateness_max_ms());
    p99_tick = std::max(p99_tick, s.tick_stats().tick_duration_p99_ms());
    democap::v1::EndSessionRequest e;
    e.set_id(l->id);
    grpc::ClientContext ctx2;
    sessions->EndSession(&ctx2, e, &s);
  }
  for (size_t i = 0; i < threads.size(); i += 2) threads[i].join();
  for (auto& l : loads) {
    all.insert(all.end(), l->latencies_us.begin(), l->latencies_us.end());
    dropped += l->dropped;
  }
  std::printf(
      "sessions %d, %.0f s: sample->viewer latency p50 %.2f ms, p99 %.2f ms, max %.2f ms (%zu "
      "samples)\n",
      n, seconds, democap::bench::PercentileMs(all, 0.5), democap::bench::PercentileMs(all, 0.99),
      democap::bench::PercentileMs(all, 1.0), all.size());
  std::printf(
      "ticks %lld, late (>2 ms) %lld, rebased %lld, worst session lateness p99 %.2f ms max %.2f "
      "ms, "
      "tick compute p99 %.3f ms, viewer states dropped %lld\n",
      static_cast<long long>(ticks), static_cast<long long>(late), static_cast<long long>(rebased),
      p99_lateness, max_lateness, p99_tick, static_cast<long long>(dropped));
  server.reset();
  std::filesystem::remove_all(dir);
  return 0;
}
