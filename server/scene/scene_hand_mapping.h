// Stage 0 of a tick, before scene_hands: the tracked hands mapped into the
// virtual hands the scene applies (core/hand_mapping.h, workcell paper §4),
// with the switching rule's distances read from the state of the last tick.
#pragma once

#include <optional>

#include "democap/v1/scene.pb.h"
#include "server/core/scene_simulator.h"
#include "server/scene/assembly_model.h"
#include "server/scene/scene_state.h"

namespace democap::scene {

// The rule's distance for `side` (m; +inf when nothing qualifies): a hand
// holding a body, from the assembly centre of each of its parts to that of
// each partner a mate not yet made joins it to and the order allows now,
// the least; an empty hand, from its palm to the assembly centre of the
// nearest part in a body no hand holds. nullopt (the hand keeps its mode)
// for a held body with no such mate (the work just done, or no order) and
// for an empty hand not posed last tick (just found).
std::optional<double> TargetDistance(const PhysicsAssemblyModel& model, const SceneState& state,
                                     int side);

// With state->hand_mapping: replaces `hands` by the virtual hands and
// records both in frame->hands (core::MapHands). Without: nothing.
void MapHands(const PhysicsAssemblyModel& model, SceneState* state, core::TickHands* hands,
              democap::v1::Frame* frame);

}  // namespace democap::scene
