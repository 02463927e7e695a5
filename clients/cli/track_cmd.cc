// democap track: streams a hand source into a live session.
#include <chrono>
#include <cstdio>
#include <thread>

#include "clients/cli/cli_common.h"
#include "clients/leap/leap_json.h"
#include "clients/synthetic/demonstrator.h"
#include "democap/v1/tracker.grpc.pb.h"

namespace democap::cli {
namespace {

struct AckCounts {
  int64_t applied = 0, superseded = 0, rejected = 0;
  std::string first_rejection;
};

}  // namespace

void AddSourceFlags(Flags* f) {
  f->Add("source", "SPEC", "", "hand source: leap-json:FILE or synthetic:ASSEMBLY (required)");
  f->Add("speed", "X", "1", "playback / motion speed factor, 0.1..100");
  f->Add("loop", "", "", "leap-json: play the source again and again (until --duration or Ctrl-C)");
  f->Add("duration", "S", "0",
         "leap-json: stop after S seconds of streaming (0: at the source's end)");
  f->Add("order", "LIST", "",
         "synthetic: mates in order, comma-separated, or 'random' (default: the planner's)");
  f->Add("unchecked-order", "", "",
         "synthetic, test hook: perform --order without checking its precedence, to see the "
         "server refuse a wrong one");
  f->Add("seed", "N", "1", "synthetic: seed of the random order and the tremor");
  f->Add("tremor", "MM", "0",
         "synthetic: physiological tremor (8-12 Hz), RMS millimetres per axis");
  f->Add("rate", "HZ", "110", "synthetic: tracker frame rate (a Leap's is 110)");
  f->Add("hands", "WHICH", "right", "synthetic: left, right or both");
  f->Add("step-timeout", "S", "15", "synthetic: give up when a step's grasp or join takes longer");
}

namespace {

// --speed, shared by both sources; -1 when usable, else the exit code.
int ParseSpeed(const std::string& command, const Flags& f, double* out) {
  auto speed = f.GetDouble("speed");
  if (!speed.ok() || *speed < 0.1 || *speed > 100)
    return Fail(command, "--speed: must be 0.1..100"), kExitUsage;
  *out = *speed;
  return -1;
}

// The synthetic source's options; -1 when they are usable, else the exit
// code (the message printed).
int ParseSynthetic(const std::string& command, const Flags& f, synthetic::DemoOptions* out) {
  synthetic::DemoOptions& o = *out;
  if (int rc = ParseSpeed(command, f, &o.speed); rc >= 0) return rc;
  auto seed = f.GetInt("seed");
  if (!seed.ok() || *seed < 0)
    return Fail(command, "--seed: must be a non-negative integer"), kExitUsage;
  o.seed = static_cast<uint64_t>(*seed);
  auto tremor = f.GetDouble("tremor");
  if (!tremor.ok() || *tremor < 0 || *tremor > 20)
    return Fail(command, "--tremor: must be 0..20 mm"), kExitUsage;
  o.tremor_m = *tremor / 1000;
  auto rate = f.GetDouble("rate");
  if (!rate.ok() || *rate < 10 || *rate > 1000)
    return Fail(command, "--rate: must be 10..1000 Hz"), kExitUsage;
  o.rate_hz = *rate;
  auto timeout = f.GetDouble("step-timeout");
  if (!timeout.ok() || *timeout <= 0)
    return Fail(command, "--step-timeout: must be > 0 seconds"), kExitUsage;
  o.step_timeout_s = *timeout;
  const std::string hands = f.Get("hands");
  if (hands == "right")
    o.hands = synthetic::HandChoice::kRight;
  else if (hands == "left")
    o.hands = synthetic::HandChoice::kLeft;
  else if (hands == "both")
    o.hands = synthetic::HandChoice::kBoth;
  else
    return Fail(command, "--hands: must be left, right or both, not '" + hands + "'"), kExitUsage;
  const std::string order = f.Get("order");
  if (order == "random") {
    o.random_order = true;
  } else if (!order.empty()) {
    for (size_t pos = 0;;) {
      const size_t c = order.find(',', pos);
      o.order.push_back(order.substr(pos, c == std::string::npos ? std::string::npos : c - pos));
      if (c == std::string::npos) break;
      pos = c + 1;
    }
  }
  o.unchecked_order = f.GetBool("unchecked-order");
  if (o.unchecked_order && o.order.empty())
    return Fail(command, "--unchecked-order: needs --order LIST"), kExitUsage;
  return -1;
}

// The leap-json source's timing options.
struct LeapTiming {
  double speed = 1;       // playback speed factor
  double duration_s = 0;  // stop after this much streaming; 0: at the source's end
};

// Fills *out; -1 when the options are usable, else the exit code (the message printed).
int ParseLeapTiming(const std::string& command, const Flags& f, LeapTiming* out) {
  if (int rc = ParseSpeed(command, f, &out->speed); rc >= 0) return rc;
  auto duration = f.GetDouble("duration");
  if (!duration.ok() || *duration < 0)
    return Fail(command, "--duration: must be >= 0 seconds"), kExitUsage;
  out->duration_s = *duration;
  return -1;
}

int StreamSynthetic(const std::string& command, const Flags& f, const std::string& session,
                    const std::string& assembly) {
  synthetic::DemoOptions o;
  if (int rc = ParseSynthetic(command, f, &o); rc >= 0) return rc;
  o.session_id = session;
  o.assembly = assembly;
  const bool json = f.GetBool("json");
  if (!json)
    o.log = [&](const std::string& line) {
      std::printf("%s\n", line.c_str()), std::fflush(stdout);
    };
  const auto start = std::chrono::steady_clock::now();
  auto r = synthetic::RunDemonstration(Connect(f), o);
  if (!r.ok()) return Fail(command, r.status().message());
  const double secs =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  auto join = [](const std::vector<std::string>& v) {
    std::string out;
    for (const auto& x : v) out += (out.empty() ? "" : ",") + x;
    return out;
  };
  if (json) {
    std::printf(
        "{\"samples\":%llu,\"rejected\":%lld,\"assembled\":\"%s\",\"skipped\":%zu,\"seconds\":%.3f}"
        "\n",
        static_cast<unsigned long long>(r->samples), static_cast<long long>(r->rejected),
        join(r->assembled).c_str(), r->skipped.size(), secs);
  } else {
    std::printf("streamed %llu synthetic samples in %.2f s into session %s: assembled %s\n",
                static_cast<unsigned long long>(r->samples), secs, session.c_str(),
                r->assembled.empty() ? "nothing" : join(r->assembled).c_str());
    for (const auto& sk : r->skipped) std::printf("skipped %s\n", sk.c_str());
  }
  if (r->rejected)
    std::fprintf(stderr, "democap %s: first rejection: %s\n", command.c_str(),
                 r->first_rejection.c_str());
  return kExitOk;
}

int StreamLeap(const std::string& command, const Flags& f, const std::string& session,
               const std::string& file) {
  const std::string source = f.Get("source");
  LeapTiming timing;
  if (int rc = ParseLeapTiming(command, f, &timing); rc >= 0) return rc;

  auto rec = leap::LoadLeapJson(file);
  if (!rec.ok()) return Fail(command, rec.status().message());
  if (rec->frames.empty()) return Fail(command, source + ": the recording has no frames");
  const int64_t period_us = rec->frames.size() > 1
                                ? rec->duration_us / static_cast<int64_t>(rec->frames.size() - 1)
                                : 10'000;
  const int64_t loop_us = rec->duration_us + period_us;

  auto stub = democap::v1::TrackerService::NewStub(Connect(f));
  grpc::ClientContext ctx;
  ctx.AddMetadata("democap-session", session);
  auto stream = stub->StreamHands(&ctx);
  AckCounts counts;
  std::thread reader([&] {
    democap::v1::HandAck ack;
    while (stream->Read(&ack)) {
      switch (ack.result()) {
        case democap::v1::HandAck::RESULT_APPLIED:
          ++counts.applied;
          break;
        case democap::v1::HandAck::RESULT_SUPERSEDED:
          ++counts.superseded;
          break;
        default:
          if (counts.rejected++ == 0) counts.first_rejection = ack.reason();
      }
    }
  });

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto stop_after = std::chrono::microseconds(static_cast<int64_t>(timing.duration_s * 1e6));
  uint64_t sequence = 0;
  bool write_failed = false;
  for (int64_t loop = 0; !write_failed; ++loop) {
    for (const auto& tf : rec->frames) {
      const int64_t t_us = loop * loop_us + tf.t_us;
      const auto due = start + std::chrono::microseconds(static_cast<int64_t>(t_us / timing.speed));
      if (timing.duration_s > 0 && due - start > stop_after) break;
      std::this_thread::sleep_until(due);
      democap::v1::HandFrame msg = tf.frame;
      msg.set_session_id(session);
      msg.set_sequence(sequence++);
      msg.set_capture_time_us(tf.frame.capture_time_us() + loop * loop_us);
      if (!stream->Write(msg)) {
        write_failed = true;
        break;
      }
    }
    if (!f.GetBool("loop")) break;
    if (timing.duration_s > 0 && Clock::now() - start >= stop_after) break;
  }
  stream->WritesDone();
  reader.join();
  grpc::Status st = stream->Finish();
  const double secs = std::chrono::duration<double>(Clock::now() - start).count();
  if (!st.ok()) return FailRpc(command, st, f);
  if (f.GetBool("json")) {
    std::printf(
        "{\"samples\":%llu,\"applied\":%lld,\"superseded\":%lld,\"rejected\":%lld,\"seconds\":%.3f}"
        "\n",
        static_cast<unsigned long long>(sequence), static_cast<long long>(counts.applied),
        static_cast<long long>(counts.superseded), static_cast<long long>(counts.rejected), secs);
  } else {
    std::printf(
        "streamed %llu samples of %s in %.2f s into session %s: %lld applied, %lld superseded, "
        "%lld rejected\n",
        static_cast<unsigned long long>(sequence), source.c_str(), secs, session.c_str(),
        static_cast<long long>(counts.applied), static_cast<long long>(counts.superseded),
        static_cast<long long>(counts.rejected));
  }
  if (counts.rejected)
    std::fprintf(stderr, "democap %s: first rejection: %s\n", command.c_str(),
                 counts.first_rejection.c_str());
  return kExitOk;
}

}  // namespace

int CheckSource(const std::string& command, const Flags& f) {
  const std::string source = f.Get("source");
  if (source.rfind("leap-json:", 0) == 0) {
    LeapTiming timing;
    return ParseLeapTiming(command, f, &timing);
  }
  if (source.rfind("synthetic:", 0) == 0) {
    synthetic::DemoOptions o;
    return ParseSynthetic(command, f, &o);
  }
  return Fail(command, "--source: '" + source +
                           "' is not a known source (leap-json:FILE, synthetic:ASSEMBLY)"),
         kExitUsage;
}

int StreamSource(const std::string& command, const Flags& f, const std::string& session) {
  const std::string source = f.Get("source");
  const std::string kLeap = "leap-json:", kSynthetic = "synthetic:";
  if (source.rfind(kLeap, 0) == 0)
    return StreamLeap(command, f, session, source.substr(kLeap.size()));
  if (source.rfind(kSynthetic, 0) == 0)
    return StreamSynthetic(command, f, session, source.substr(kSynthetic.size()));
  return Fail(command, "--source: '" + source +
                           "' is not a known source (leap-json:FILE, synthetic:ASSEMBLY)"),
         kExitUsage;
}

int RunTrack(int argc, char** argv) {
  Flags f("democap track --session ID --source leap-json:FILE|synthetic:ASSEMBLY [options]",
          "Streams a hand source into a live session, then closes the stream, which removes\n"
          "the hands at the next tick. Sources:\n"
          "  leap-json:FILE       a Leap Motion WebSocket/leap.js JSON recording, at its own\n"
          "                       timing scaled by --speed\n"
          "  synthetic:ASSEMBLY   synthetic hands that assemble ASSEMBLY (the session's),\n"
          "                       closed-loop on the live state (docs/synthetic.md)");
  AddServerFlag(&f);
  f.Add("session", "ID", "", "live session to stream into (required)");
  AddSourceFlags(&f);
  if (int rc = ParseOrExit("track", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.Get("session").empty()) return Fail("track", "--session: required"), kExitUsage;
  return StreamSource("track", f, f.Get("session"));
}

}  // namespace democap::cli
