// Stages 2 and 4 of a tick: grasped bodies follow their hands, and grasps
// are decided (capture framework §II-E; DESIGN "Grasp").
//
// A body moves when it is grasped, following its hand through a velocity
// servo that keeps the hand-relative pose it had when grasped while the
// solver still resolves its contacts with the table and the other bodies.
#pragma once

#include "democap/v1/scene.pb.h"
#include "server/scene/scene_contacts.h"
#include "server/scene/scene_state.h"
#include "server/scene/scene_world.h"

namespace democap::scene {

// Reads state->hands; writes each driven body's target_prev (last tick's
// target) and target (its palm's pose times T_palm_body; a lost hand's body
// holds still).
void AdvanceGraspTargets(SceneState* state);

// Before the substep that ends `fraction` (0..1] of the tick: reads each
// driven, free body's pose and targets; writes its velocity in the engine
// so that it reaches the goal interpolated between target_prev and target.
void ServoGrasped(double fraction, int substeps, SceneState* state, SceneWorld* world);

// Reads this tick's contacts (grasps are per rigid body: the contacts of all
// its parts count together) and state->hands; writes each live body's grasp
// hysteresis, its driver and the driver's T_palm_body and targets, and
// gravity in the engine (off while driven); raises GRASP and RELEASE events
// on the frame that changes the state (the 5th, §II-E).
void UpdateGrasps(const PartContacts& contacts, const PhysicsAssemblyModel& model,
                  SceneState* state, SceneWorld* world, democap::v1::Frame* frame);

}  // namespace democap::scene
