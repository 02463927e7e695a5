// Stage 1 of a tick: the tracked hands as collision geometry.
#pragma once

#include "server/common/environment.h"
#include "server/core/scene_simulator.h"
#include "server/scene/scene_state.h"

namespace democap::scene {

// Reads this tick's hand samples; writes state->hands: a side with no
// sample loses its geometry, a tracked side gets its bones as capsules
// between their joints (radius half the bone width, at least 4 mm) and its
// palm as a box 0.09 m long, 24 mm thick and palm_width_m wide (0.085 m when
// the sample has none): the model's HandCollisionGeometry. Geometry for scene_contacts, not Bullet
// bodies: a hand never pushes parts.
void PoseHands(const HandCollisionGeometry& geometry, const core::TickHands& hands,
               SceneState* state);

}  // namespace democap::scene
