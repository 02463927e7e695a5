#include "server/core/recommended_view.h"

#include <cmath>

#include "server/common/clock.h"
#include "server/core/transforms.h"

namespace democap::core {

bool UpdateView(const democap::v1::Frame& frame, ViewEasing* e, democap::v1::RecommendedView* out) {
  if (!frame.has_hand_mapping()) return false;
  const democap::v1::HandState* fine = nullptr;
  for (const auto& hs : frame.hands()) {
    if (hs.mode() != democap::v1::HAND_CONTROL_MODE_POSITION || hs.target_distance_m() < 0 ||
        hs.target_distance_m() >= frame.hand_mapping().gross_distance_m())
      continue;
    if (!fine || hs.target_distance_m() < fine->target_distance_m()) fine = &hs;
  }
  const Eigen::Vector3d target =
      fine ? ToEigen(fine->hand().palm_position_m()) : Eigen::Vector3d::Zero();
  const double distance = fine ? kCloseUpDistanceM : kWorkspaceDistanceM;
  const double fov = fine ? kCloseUpFovDeg : kWorkspaceFovDeg;
  if (!e->started) {
    e->started = true;
    e->target_m = target;
    e->distance_m = distance;
    e->fov_deg = fov;
  } else {
    const double dt = std::max<int64_t>(0, frame.tick() - e->tick) * kTickS;
    const double a = 1 - std::exp(-dt / kViewTimeConstantS);
    e->target_m += a * (target - e->target_m);
    e->distance_m += a * (distance - e->distance_m);
    e->fov_deg += a * (fov - e->fov_deg);
  }
  e->tick = frame.tick();
  ToProto(e->target_m, out->mutable_target_m());
  out->set_distance_m(e->distance_m);
  out->set_fov_deg(e->fov_deg);
  out->set_mode(fine ? democap::v1::HAND_CONTROL_MODE_POSITION
                     : democap::v1::HAND_CONTROL_MODE_VELOCITY);
  return true;
}

}  // namespace democap::core
