// Stage 3 of a tick: which finger of which hand touches which part.
#pragma once

#include <array>
#include <vector>

#include "server/scene/assembly_model.h"
#include "server/scene/grasp_classifier.h"
#include "server/scene/physics_options.h"
#include "server/scene/scene_state.h"

namespace democap::scene {

// Per part, per side (0 left, 1 right).
using PartContacts = std::vector<std::array<HandPartContacts, 2>>;

// Reads state->hands and the parts' poses; writes nothing of the state.
// A query of our own on the point colliders' sphere centres (it replaced
// Bullet manifolds between hand bones and kinematic 1000-sphere sensor
// bodies, computed in every substep: up to 20 ms a tick with a hand inside
// the assembled airplane). A free part's contacts come from its accurate
// level, a sphere touching a bone when their surfaces are within
// touch_distance_m; a grasped part's from its fast level within its hold
// tolerance (the fast level's Poisson radius), the level the frame reports.
PartContacts QueryContacts(const PhysicsAssemblyModel& model, const PhysicsOptions& options,
                           const SceneState& state);

}  // namespace democap::scene
