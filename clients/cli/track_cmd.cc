// democap track: streams a hand source into a live session.
#include <chrono>
#include <cstdio>
#include <thread>

#include "clients/cli/cli_common.h"
#include "clients/leap/leap_json.h"
#include "democap/v1/tracker.grpc.pb.h"

namespace democap::cli {
namespace {

struct AckCounts {
  int64_t applied = 0, superseded = 0, rejected = 0;
  std::string first_rejection;
};

}  // namespace

int RunTrack(int argc, char** argv) {
  Flags f("democap track --session ID --source leap-json:FILE [--speed X] [--loop]",
          "Streams a hand source into a live session at the source's own timing (scaled by\n"
          "--speed), then closes the stream, which removes the hands at the next tick.\n"
          "Sources: leap-json:FILE, a Leap Motion WebSocket/leap.js JSON recording.");
  AddServerFlag(&f);
  f.Add("session", "ID", "", "live session to stream into (required)");
  f.Add("source", "SPEC", "", "hand source, e.g. leap-json:recording.json (required)");
  f.Add("speed", "X", "1", "playback speed factor, 0.1..100");
  f.Add("loop", "", "", "play the source again and again (until --duration or Ctrl-C)");
  f.Add("duration", "S", "0", "stop after S seconds of streaming (0: at the source's end)");
  if (int rc = ParseOrExit("track", &f, argc, argv, 2); rc >= 0) return rc;
  if (f.Get("session").empty()) return Fail("track", "--session: required"), kExitUsage;
  const std::string source = f.Get("source");
  const std::string kLeap = "leap-json:";
  if (source.rfind(kLeap, 0) != 0)
    return Fail("track", "--source: '" + source + "' is not a known source (leap-json:FILE)"), kExitUsage;
  auto speed = f.GetDouble("speed");
  if (!speed.ok() || *speed < 0.1 || *speed > 100) return Fail("track", "--speed: must be 0.1..100"), kExitUsage;
  auto duration = f.GetDouble("duration");
  if (!duration.ok() || *duration < 0) return Fail("track", "--duration: must be >= 0 seconds"), kExitUsage;

  auto rec = leap::LoadLeapJson(source.substr(kLeap.size()));
  if (!rec.ok()) return Fail("track", rec.status().message());
  if (rec->frames.empty()) return Fail("track", source + ": the recording has no frames");
  const int64_t period_us =
      rec->frames.size() > 1 ? rec->duration_us / static_cast<int64_t>(rec->frames.size() - 1) : 10'000;
  const int64_t loop_us = rec->duration_us + period_us;

  auto stub = democap::v1::TrackerService::NewStub(Connect(f));
  grpc::ClientContext ctx;
  ctx.AddMetadata("democap-session", f.Get("session"));
  auto stream = stub->StreamHands(&ctx);
  AckCounts counts;
  std::thread reader([&] {
    democap::v1::HandAck ack;
    while (stream->Read(&ack)) {
      switch (ack.result()) {
        case democap::v1::HandAck::RESULT_APPLIED: ++counts.applied; break;
        case democap::v1::HandAck::RESULT_SUPERSEDED: ++counts.superseded; break;
        default:
          if (counts.rejected++ == 0) counts.first_rejection = ack.reason();
      }
    }
  });

  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto stop_after = std::chrono::microseconds(static_cast<int64_t>(*duration * 1e6));
  uint64_t sequence = 0;
  bool write_failed = false;
  for (int64_t loop = 0; !write_failed; ++loop) {
    for (const auto& tf : rec->frames) {
      const int64_t t_us = loop * loop_us + tf.t_us;
      const auto due = start + std::chrono::microseconds(static_cast<int64_t>(t_us / *speed));
      if (*duration > 0 && due - start > stop_after) break;
      std::this_thread::sleep_until(due);
      democap::v1::HandFrame msg = tf.frame;
      msg.set_session_id(f.Get("session"));
      msg.set_sequence(sequence++);
      msg.set_capture_time_us(tf.frame.capture_time_us() + loop * loop_us);
      if (!stream->Write(msg)) {
        write_failed = true;
        break;
      }
    }
    if (!f.GetBool("loop")) break;
    if (*duration > 0 && Clock::now() - start >= stop_after) break;
  }
  stream->WritesDone();
  reader.join();
  grpc::Status st = stream->Finish();
  const double secs = std::chrono::duration<double>(Clock::now() - start).count();
  if (!st.ok()) return FailRpc("track", st, f);
  if (f.GetBool("json")) {
    std::printf("{\"samples\":%llu,\"applied\":%lld,\"superseded\":%lld,\"rejected\":%lld,\"seconds\":%.3f}\n",
                static_cast<unsigned long long>(sequence), static_cast<long long>(counts.applied),
                static_cast<long long>(counts.superseded), static_cast<long long>(counts.rejected), secs);
  } else {
    std::printf("streamed %llu samples of %s in %.2f s into session %s: %lld applied, %lld superseded, "
                "%lld rejected\n",
                static_cast<unsigned long long>(sequence), source.c_str(), secs, f.Get("session").c_str(),
                static_cast<long long>(counts.applied), static_cast<long long>(counts.superseded),
                static_cast<long long>(counts.rejected));
  }
  if (counts.rejected)
    std::fprintf(stderr, "democap track: first rejection: %s\n", counts.first_rejection.c_str());
  return kExitOk;
}

}  // namespace democap::cli
