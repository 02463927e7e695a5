// The synthetic demonstrator: plans an assembly (planner.h) and performs it
// with synthetic hands (hand_model.h) streamed into a live session, closing
// the loop on the session's live state: it waits for the server's GRASP
// before lifting, re-aims from the observed part pose after carrying, and
// waits for ASSEMBLED before letting go. A step that does not happen within
// `step_timeout_s` ends the run with a message naming the step.
#pragma once

#include <grpcpp/grpcpp.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "server/common/status.h"

namespace democap::synthetic {

enum class HandChoice { kRight, kLeft, kBoth };

struct DemoOptions {
  std::string session_id;
  std::string assembly;            // must be the session's; empty: the session's
  std::vector<std::string> order;  // empty: the planner's (random if `random_order`)
  bool random_order = false;
  // Test hook: perform `order` without checking it against the assembly's
  // precedence, to see the server refuse a wrong one (the run then ends
  // with FAILED_PRECONDITION naming the mate and the server's reason).
  bool unchecked_order = false;
  uint64_t seed = 1;     // order and tremor
  double speed = 1;      // motion time scale (2: twice as fast)
  double tremor_m = 0;   // RMS tremor per axis
  double rate_hz = 110;  // tracker frame rate (a Leap's)
  HandChoice hands = HandChoice::kRight;
  double step_timeout_s = 15;  // wall time allowed for each awaited event
  // Mates to leave out. Mates needing a regrasp (a part upside down) are
  // left out too, and reported as skipped.
  std::vector<std::string> skip;
  std::function<void(const std::string&)> log;  // progress lines; may be empty
};

struct DemoReport {
  std::vector<std::string> order;      // the planned order
  std::vector<std::string> assembled;  // ASSEMBLED seen, in order
  std::vector<std::string> skipped;    // with the reason, "mate: why"
  std::vector<std::string> lifted;     // an assembly without mates: parts picked up and put back
  uint64_t samples = 0;
  int velocity_moves = 0;  // long moves made in velocity control (a session with a hand mapping)
  int64_t rejected = 0;
  std::string first_rejection;
};

// Runs the demonstration over `channel` (Session, Tracker and Viewer
// services) and returns what happened. Errors: the RPC that failed, or
// FAILED_PRECONDITION naming the step that timed out or was REFUSED. Blocks
// the calling thread for the whole demonstration.
Result<DemoReport> RunDemonstration(const std::shared_ptr<grpc::Channel>& channel,
                                    const DemoOptions& options);

}  // namespace democap::synthetic
