#include "clients/web/robot_timeline.h"

#include <algorithm>

#include "clients/web/frame_json.h"

namespace democap::web::internal {

using nlohmann::json;

void SampleTicks::Add(const democap::v1::Frame& frame) {
  for (const auto& r : frame.robots()) {
    auto it = std::find_if(robots_.begin(), robots_.end(),
                           [&](const auto& e) { return e.first == r.robot(); });
    if (it == robots_.end()) it = robots_.insert(robots_.end(), {r.robot(), {}});
    it->second.push_back({frame.tick(), r.program_sample()});
  }
}

std::pair<int64_t, int64_t> SampleTicks::TicksOf(const std::string& robot, int64_t first_sample,
                                                 int64_t last_sample) const {
  std::pair<int64_t, int64_t> out{-1, -1};
  for (const auto& [name, at] : robots_) {
    if (name != robot) continue;
    // A scan, not a search: a run holding still (a sync wait) or starting
    // over is not assumed to keep samples in tick order.
    for (const At& a : at) {
      if (a.sample < first_sample || a.sample > last_sample) continue;
      if (out.first < 0 || a.tick < out.first) out.first = a.tick;
      out.second = std::max(out.second, a.tick);
    }
  }
  return out;
}

json ProgramTimeline(const democap::v1::RobotProgram& program, const SampleTicks& ticks) {
  json robots = json::array();
  for (const auto& track : program.robots()) {
    json segments = json::array();
    for (const auto& s : track.segments()) {
      const auto [first_tick, last_tick] =
          ticks.TicksOf(track.robot(), s.first_sample(), s.last_sample());
      segments.push_back(
          json{{"kind", ShortEnumName(democap::v1::SegmentKind_Name(s.kind()), "SEGMENT_KIND_")},
               {"step", s.step()},
               {"first_sample", s.first_sample()},
               {"last_sample", s.last_sample()},
               {"first_tick", first_tick},
               {"last_tick", last_tick},
               {"collision_checked", s.collision_checked()},
               {"note", s.note()}});
    }
    robots.push_back(json{{"robot", track.robot()},
                          {"joint_names", std::vector<std::string>(track.joint_names().begin(),
                                                                   track.joint_names().end())},
                          {"samples", track.samples_size()},
                          {"segments", std::move(segments)}});
  }
  return json{{"control_cycle_s", program.control_cycle_s()},
              {"duration_s", program.duration_s()},
              {"robots", std::move(robots)}};
}

}  // namespace democap::web::internal
