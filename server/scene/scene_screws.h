// Stage 5 of a tick: inserted bolts are driven (capture framework §II-F).
//
// An inserted bolt turns about its hole axis (its class y) when the hand
// holding it, or a screwdriver whose tip engages its head, turns; it
// advances pitch·θ/360 and is assembled when the advance reaches the thread
// length TL, when its target body is freed and both become one body.
#pragma once

#include "democap/v1/scene.pb.h"
#include "server/scene/assembly_model.h"
#include "server/scene/physics_options.h"
#include "server/scene/scene_state.h"
#include "server/scene/scene_world.h"

namespace democap::scene {

// Reads the parts' poses, the tools' grasps and state->hands; writes each
// screw in state->screws (rotation, driver_prev, reported_deg) and the bolt's
// pose (SCREW_PROGRESS events every 90°); a screw done leaves state->screws,
// frees both bodies, merges them and joins state->order (SCREW_DONE and
// ASSEMBLED events).
void DriveScrews(const PhysicsAssemblyModel& model, const PhysicsOptions& options,
                 SceneState* state, SceneWorld* world, democap::v1::Frame* frame);

}  // namespace democap::scene
