// The per-session simulation a tick advances. The skeleton has a hands-only
// scene; the physical scene (Bullet, parts, contacts, grasps) and the assembly
// rules implement the same interface.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "democap/v1/hand.pb.h"
#include "democap/v1/hand_mapping.pb.h"
#include "democap/v1/scene.pb.h"
#include "democap/v1/session.pb.h"

namespace democap::core {

// The hands one tick applies, in the world frame. Absent = not tracked.
struct TickHands {
  std::optional<democap::v1::Hand> left;
  std::optional<democap::v1::Hand> right;
};

// Advances one session's scene by one fixed tick. Not thread-safe: a session
// is ticked by one thread at a time. Deterministic: the same sequence of
// TickHands gives the same frames, bit for bit (this is what re-simulation uses).
class SceneSimulator {
 public:
  virtual ~SceneSimulator() = default;
  // Steps the scene with `hands` and fills `frame`'s parts, contacts, arrows,
  // tutorial and appends events. `frame->hands` is already filled with the
  // applied hands (one HandState per tracked hand, left first).
  virtual void Step(const TickHands& hands, democap::v1::Frame* frame) = 0;
  // Maps the tracked hands of the following Steps through `resolved`
  // (core/hand_mapping.h, defaults filled in); a scene starts without a
  // mapping (the virtual hands are the tracked ones) and keeps one once set.
  // A scene without tracked hands (a robot run) ignores it.
  virtual void SetHandMapping(const democap::v1::HandMapping& resolved) { (void)resolved; }
};

// Events a SceneSimulator raises (as opposed to the session's own:
// session, tracker and hand events). Re-simulation recomputes exactly these.
bool IsSceneEvent(democap::v1::EventKind kind);

// Settings a session (or a re-simulation) may change against the assembly
// file's. Zero keeps the file's value.
struct SceneOverrides {
  double theta1_deg = 0;
  double theta2_deg = 0;
  double radius_m = 0;
};

// An assembly from the catalog: immutable, shared by every session that uses it.
struct AssemblyModel {
  std::string name;
  std::string description;
  democap::v1::Assembly proto;  // what GetAssembly returns
  virtual ~AssemblyModel() = default;
  virtual std::unique_ptr<SceneSimulator> NewScene(const SceneOverrides& overrides = {}) const;
};

}  // namespace democap::core
