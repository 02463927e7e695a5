// The hand mapping a session owns (workcell paper §4, issue 14): per hand,
// position control (fine motion: the virtual hand moves as the tracked one
// from an anchor, optionally scaled) or velocity control (gross motion: the
// tracked palm's displacement from a neutral point, beyond a dead zone, is
// the virtual palm's velocity, capped), switched by a distance rule with
// hysteresis or an explicit override. The virtual hand is the tracked hand
// translated: its orientation and shape are the tracked hand's in both
// modes. At a switch the mapping is re-anchored, so the virtual palm is
// continuous. docs/hand-mapping.md.
//
// Pure functions over one copyable state; deterministic (re-simulation runs
// them again on the recorded tracked hands).
#pragma once

#include <array>
#include <functional>
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "democap/v1/hand_mapping.pb.h"
#include "democap/v1/scene.pb.h"
#include "server/common/status.h"
#include "server/core/scene_simulator.h"

namespace democap::core {

// The defaults of a zero field (docs/hand-mapping.md gives their reasons).
inline constexpr double kDefaultPositionScale = 1.0;
inline constexpr double kDefaultVelocityGainPerS = 3.0;
inline constexpr double kDefaultDeadZoneM = 0.02;
inline constexpr double kDefaultCapM = 0.15;
inline constexpr double kDefaultFineDistanceM = 0.10;
inline constexpr double kDefaultGrossDistanceM = 0.15;

// `in` with its zero fields set to their defaults, or INVALID_ARGUMENT naming
// the field (`prefix` + name) and the cause: a negative, NaN or infinite
// value, a scale outside (0, 10], a dead zone not below the cap, a fine
// distance not below the gross distance, an unknown mode.
Result<democap::v1::HandMapping> ResolveHandMapping(const democap::v1::HandMapping& in,
                                                    const std::string& prefix);

// The virtual palm's velocity in velocity mode for a displacement `d_m` of
// the tracked palm from the neutral point (m/s, along d).
Eigen::Vector3d VelocityCommand(const democap::v1::HandMapping& m, const Eigen::Vector3d& d_m);

// One hand's mapping state.
struct HandMappingSide {
  democap::v1::HandControlMode mode = democap::v1::HAND_CONTROL_MODE_POSITION;
  bool seen = false;      // a virtual palm exists (the hand was tracked once)
  bool tracked = false;   // tracked last tick
  bool reanchor = false;  // re-anchor position mode at the next tick (options changed)
  Eigen::Vector3d anchor_tracked_m = Eigen::Vector3d::Zero();  // position mode
  Eigen::Vector3d anchor_virtual_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d neutral_m = Eigen::Vector3d::Zero();  // velocity mode, tracked palm
  Eigen::Vector3d virtual_m = Eigen::Vector3d::Zero();  // virtual palm, last tick
};

struct HandMappingState {
  democap::v1::HandMapping options;      // resolved (defaults filled in)
  std::array<HandMappingSide, 2> sides;  // 0 left, 1 right
};

// Replaces the options (already resolved); position-mode hands re-anchor at
// their next tick so that a new scale does not move the virtual hand.
void SetOptions(const democap::v1::HandMapping& resolved, HandMappingState* state);

// The rule's distance for one side (m): nullopt when the scene has no rule
// (hands only: the mode changes only by override), +inf when nothing is near.
using TargetDistance = std::function<std::optional<double>(int side)>;

// Maps one tick: each hand of `hands` (tracked, world frame) becomes its
// virtual hand; each of `frame->hands` gets the virtual hand in `hand`, the
// tracked one in `tracked`, its mode, neutral point and target distance, and
// the frame the options. `target` is asked once per tracked side, before
// the mode is decided.
void MapHands(const TargetDistance& target, HandMappingState* state, TickHands* hands,
              democap::v1::Frame* frame);

// Appends the state's canonical bytes (SceneState::Encode's conventions).
void EncodeHandMapping(const HandMappingState& state, std::string* out);

}  // namespace democap::core
