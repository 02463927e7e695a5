// The web viewer's robot preview data: a compiled program's segments placed
// on a robot run's timeline. Internal to clients/web (robot_api.cc serves it
// as GET /api/robot_program; docs/web-viewer.md).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

#include "democap/v1/robot_program.pb.h"
#include "democap/v1/scene.pb.h"

namespace democap::web::internal {

// Which program sample each robot was at in each tick: accumulated frame by
// frame from a run's Frame.robots (RobotJointState.program_sample).
class SampleTicks {
 public:
  void Add(const democap::v1::Frame& frame);
  // The first and last tick at which `robot` was at a sample in
  // [first_sample, last_sample]; {-1, -1} when it never was (a segment the
  // run has not reached, or never executed).
  std::pair<int64_t, int64_t> TicksOf(const std::string& robot, int64_t first_sample,
                                      int64_t last_sample) const;

 private:
  struct At {
    int64_t tick;
    int64_t sample;
  };
  std::vector<std::pair<std::string, std::vector<At>>> robots_;  // frame order
};

// {control_cycle_s, duration_s, robots: [{robot, joint_names, samples,
// segments: [{kind, step, first_sample, last_sample, first_tick, last_tick,
// collision_checked, note}]}]}: kind a short name ("gross", "wait", ...).
nlohmann::json ProgramTimeline(const democap::v1::RobotProgram& program, const SampleTicks& ticks);

}  // namespace democap::web::internal
