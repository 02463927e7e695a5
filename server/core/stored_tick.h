// A stored frame as the input of a run of its tick again: what Resimulate
// (core/resimulate.h) feeds a fresh scene, and what bench_capture_tick times.
#pragma once

#include <optional>

#include "democap/v1/hand_mapping.pb.h"
#include "democap/v1/scene.pb.h"
#include "server/core/scene_simulator.h"

namespace democap::core {

struct StoredTickInput {
  TickHands hands;  // as tracked (a hand mapping's input), contacts cleared
  std::optional<democap::v1::HandMapping> mapping;  // the mapping the frame recorded, if any
  bool ended = false;                               // the frame carried SESSION_ENDED
};

// Takes the tick's input out of a stored `frame` and leaves in it what the
// session owns, for SceneSimulator::Step to fill again: each hand's tracked
// pose becomes its hand (mode and mapping fields cleared), contacts, parts,
// arrows, tutorial and the scene's events (IsSceneEvent) are removed, and so
// are the hand mapping and SESSION_ENDED (returned: the caller re-adds the
// latter after the Step, where the live tick put it).
StoredTickInput TakeStoredTickInput(democap::v1::Frame* frame);

}  // namespace democap::core
