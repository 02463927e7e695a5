// Stage 6 of a tick: mates are made (capture framework §II-B, C).
//
// When a mate's three conditions hold while one of its parts is grasped and
// the order graph allows the join, B snaps to its CAD pose relative to A and
// both bodies become one (one compound, combined mass and inertia, momentum
// kept). A threaded mate (§II-F) instead inserts the bolt: it is then
// constrained to the hole axis and driven by scene_screws, its target body
// held fixed meanwhile.
#pragma once

#include <string>
#include <vector>

#include "democap/v1/scene.pb.h"
#include "server/scene/assembly_model.h"
#include "server/scene/physics_options.h"
#include "server/scene/scene_state.h"
#include "server/scene/scene_world.h"

namespace democap::scene {

// Reads the parts' poses, the bodies' grasps, state->order and
// state->screws; writes state->mate_was_satisfied, and for a mate made:
// B's pose, the merged body (BuildBody), state->order (ASSEMBLED events), or
// for a threaded one a new state->screws entry with both bodies fixed
// (SCREW_PROGRESS "inserted"); REFUSED once per approach when the order
// does not allow the join yet.
void CheckMates(const PhysicsAssemblyModel& model, const PhysicsOptions& options, SceneState* state,
                SceneWorld* world, democap::v1::Frame* frame);

// The last act of a mate the order state has joined (here, and for a bolt
// screwed home in scene_screws): the bodies of A and B become one body
// (BuildBody) and an ASSEMBLED event is raised for every mate in `made`
// (B "assembled <preposition>" A).
void MergeJoined(const PhysicsAssemblyModel& model, const MateModel& m, int a_body, int b_body,
                 const std::vector<std::string>& made, const char* preposition, SceneState* state,
                 SceneWorld* world, democap::v1::Frame* frame);

}  // namespace democap::scene
