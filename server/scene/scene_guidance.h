// Stage 7 of a tick: guidance arrows and tutorial cues (capture framework §II-D).
#pragma once

#include "democap/v1/scene.pb.h"
#include "server/scene/assembly_model.h"
#include "server/scene/scene_state.h"

namespace democap::scene {

// Reads the parts' poses, the bodies' grasps and state->order; writes each
// body's last_guidance and state->last_tutorial, the frame's arrows and
// tutorial cue, and GUIDANCE and TUTORIAL events when they change. While a
// body is grasped: an arrow from the assembly centre of each of its parts
// with a liaison the order allows now to the partner's assembly centre,
// coloured from the part's by the seed's rule, alpha 0.5. A tutorial cue
// when two bodies are held at once and the file has one for a pair of them.
void Guidance(const PhysicsAssemblyModel& model, SceneState* state, democap::v1::Frame* frame);

}  // namespace democap::scene
