// The recommended view of a live session (issue 14, workcell paper §4): a
// close-up around a hand in fine motion, the whole workspace in gross
// motion, eased so that it does not jump. One ViewEasing per viewer stream
// (viewer_service.cc); pure, any thread.
#pragma once

#include <cstdint>

#include <Eigen/Geometry>

#include "democap/v1/scene.pb.h"
#include "democap/v1/viewer.pb.h"

namespace democap::core {

// The goals: a close-up 0.35 m from the hand at 30°, the workspace (the
// 1.2 × 0.8 m table) 1.6 m from its centre at 50°.
inline constexpr double kCloseUpDistanceM = 0.35;
inline constexpr double kCloseUpFovDeg = 30;
inline constexpr double kWorkspaceDistanceM = 1.6;
inline constexpr double kWorkspaceFovDeg = 50;
inline constexpr double kViewTimeConstantS = 0.4;

struct ViewEasing {
  bool started = false;
  int64_t tick = 0;
  Eigen::Vector3d target_m = Eigen::Vector3d::Zero();
  double distance_m = kWorkspaceDistanceM;
  double fov_deg = kWorkspaceFovDeg;
};

// The view after `frame` into *out; false (out untouched) for a frame
// without a hand mapping. Fine motion: a hand in position mode with a target
// nearer than the mapping's gross distance (its virtual palm is the close-up's
// target; of two, the nearer to its target). Otherwise the workspace. The
// first frame takes its goal at once; later ones move towards it by
// 1 − exp(−Δt / 0.4 s) of the way, Δt from the ticks since the last.
bool UpdateView(const democap::v1::Frame& frame, ViewEasing* easing,
                democap::v1::RecommendedView* out);

}  // namespace democap::core
