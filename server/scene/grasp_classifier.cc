#include "server/scene/grasp_classifier.h"

namespace democap::scene {

bool ComputedAsGrasping(const HandPartContacts& c) {
  constexpr int kThumb = 0, kPalm = 5;
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero(), fingers = Eigen::Vector3d::Zero();
  if (c.touching[kThumb]) anchor += c.normal[kThumb];
  if (c.touching[kPalm]) anchor += c.normal[kPalm];
  bool any_finger = false;
  for (int f = 1; f <= 4; ++f)
    if (c.touching[f]) {
      fingers += c.normal[f];
      any_finger = true;
    }
  if (!(c.touching[kThumb] || c.touching[kPalm]) || !any_finger) return false;
  return anchor.dot(fingers) < 0.0;
}

bool GraspHysteresis::Update(bool grasping_now) {
  if (grasping_now == grasped_) {
    run_ = 0;
    return false;
  }
  if (++run_ < kHysteresisFrames) return false;
  grasped_ = grasping_now;
  run_ = 0;
  return true;
}

}  // namespace democap::scene
