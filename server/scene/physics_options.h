// Settings of one session's scene that are not part of the assembly model.
#pragma once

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
};

}  // namespace democap::scene
