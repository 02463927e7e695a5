// democap-loadgen --replay: physics sessions as load (issue 17). The hand
// samples a stored capture applied (its `inputs` table) are streamed again,
// open loop, at their original ticks, into N new sessions of the capture's
// assembly; every replayed session is checked against its original (the same
// ASSEMBLED events on the same ticks, when the server keeps up).
#ifndef DEMOCAP_TESTS_BENCH_REPLAY_LOAD_H_
#define DEMOCAP_TESTS_BENCH_REPLAY_LOAD_H_

#include <cstdint>
#include <string>
#include <vector>

#include "democap/v1/tracker.pb.h"
#include "server/common/status.h"

namespace democap::bench {

// One stored capture to replay: what its tracker sent, by the tick that
// applied it, and what it assembled.
struct ReplaySource {
  int64_t id = 0;
  std::string assembly;
  std::string settings;  // the serialized CreateSessionRequest it was created with
  int64_t last_tick = -1;
  std::vector<std::pair<int64_t, democap::v1::HandFrame>> applied;  // (tick, sample), by tick
  std::vector<std::pair<int64_t, std::string>> assembled;           // (tick, mate), by tick
  int64_t ticks_with_two_samples = 0;  // a capture of two streams cannot replay as one
};

// Reads each session of `ids` from the SQLite file at `db_path` (opened from a
// copy in `scratch_dir`, so that a file of a stopped server is not changed).
// Errors name the file and the session.
Result<std::vector<ReplaySource>> LoadReplaySources(const std::string& db_path,
                                                    const std::vector<int64_t>& ids,
                                                    const std::string& scratch_dir);

// The p-quantile (0..1; 1: the max) of microsecond figures, in ms; 0 if
// empty. Shared by both modes of democap-loadgen.
double PercentileMs(std::vector<int64_t> us, double p);

struct ReplayOptions {
  std::string address;  // the server under load
  int sessions = 1;     // replayed sessions, the sources taken in turn
  // Each sample is sent this long before the tick that applied it started in
  // the original (half a tick: as far from both neighbours as possible).
  int64_t lead_us = 10'000;
  int server_pid = 0;  // > 0: read this process's CPU time and RSS from /proc
  // Pause between two CreateSession calls: 0 starts every session at once (their first
  // ticks, the dearest of a capture, then coincide); > 0 as stations would start.
  int64_t stagger_us = 0;
  // Non-empty: also write the figures as one JSON object to this file (the
  // curves' scripts read it: tests/bench/sessions_curve.py).
  std::string json_path;
};

// Replays, prints a line per session and a summary; returns the process exit
// code (0: every session ran; 3: some replayed session differed from its
// original; 1: an RPC failed).
int RunReplay(const std::vector<ReplaySource>& sources, const ReplayOptions& options);

}  // namespace democap::bench

#endif  // DEMOCAP_TESTS_BENCH_REPLAY_LOAD_H_
