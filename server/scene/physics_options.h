// Settings of one session's scene that are not part of the assembly model.
#pragma once

#include <functional>
#include <string>

#include "server/common/status.h"
#include "server/core/scene_simulator.h"

namespace democap::scene {

struct PhysicsOptions {
  int substeps = 2;                 // of 10 ms each per 20 ms tick
  double touch_distance_m = 0.001;  // a contact point this close counts as touching
  double gravity_m_s2 = 9.81;
  // A screwdriver engages a bolt head when its tip is this close to it and
  // its axis (class y) within engage_angle_deg of the hole axis.
  double engage_distance_m = 0.006;
  double engage_angle_deg = 20;
  core::SceneOverrides overrides;
  // Fault injection for tests: called before the order state joins a mate
  // whose conditions hold; an error refuses the join with that cause (as a
  // failing OrderState::Join would), so nothing of the mate is applied.
  std::function<Status(const std::string& mate)> join_fault;
};

}  // namespace democap::scene
