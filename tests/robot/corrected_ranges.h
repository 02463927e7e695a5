// The samples of a robot track that a run's controller corrects
// (docs/robot-run.md "The insertion: closed loop"): per step, the last FINE
// segment after the step's GRIPPER_CLOSE through the DEPART after it. A
// run's Frame.robots equal the track's samples exactly outside them.
#pragma once

#include <cstdint>
#include <set>
#include <utility>
#include <vector>

#include "democap/v1/robot_program.pb.h"

namespace democap::e2e {

inline std::vector<std::pair<int64_t, int64_t>> CorrectedRanges(
    const democap::v1::RobotTrack& track) {
  namespace v1 = democap::v1;
  std::vector<std::pair<int64_t, int64_t>> out;
  std::set<int> steps;
  for (const auto& s : track.segments())
    if (s.step() >= 0) steps.insert(s.step());
  for (int step : steps) {
    int64_t close = -1;
    for (const auto& i : track.instructions())
      if (close < 0 && i.step() == step && i.kind() == v1::INSTRUCTION_KIND_GRIPPER_CLOSE)
        close = i.sample();
    if (close < 0) continue;
    const v1::ProgramSegment* fine = nullptr;
    for (const auto& s : track.segments()) {
      if (s.step() != step || s.first_sample() < close) continue;
      if (s.kind() == v1::SEGMENT_KIND_FINE) fine = &s;
      if (fine && s.kind() == v1::SEGMENT_KIND_DEPART) {
        out.emplace_back(fine->first_sample(), s.last_sample());
        break;
      }
    }
  }
  return out;
}

}  // namespace democap::e2e
