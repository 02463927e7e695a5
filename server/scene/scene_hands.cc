#include "server/scene/scene_hands.h"

#include <algorithm>

#include "server/core/transforms.h"

namespace democap::scene {
namespace {

void PoseHand(const HandCollisionGeometry& geometry, const democap::v1::Hand& hand,
              HandGeometry* hg) {
  const double palm_w = geometry.PalmWidth(hand.palm_width_m());
  hg->T_world_palm = Eigen::Isometry3d::Identity();
  hg->T_world_palm.linear() =
      core::ToEigen(hand.palm_orientation()).normalized().toRotationMatrix();
  hg->T_world_palm.translation() = core::ToEigen(hand.palm_position_m());
  for (int i = 0; i < kBonesPerHand; ++i) {
    if (i == kPalmBone) {
      hg->radius_m[i] = palm_w / 2;
      hg->palm_half_m =
          Eigen::Vector3d(palm_w / 2, geometry.palm_half_thickness_m, geometry.palm_length_m / 2);
    } else {
      const int d = i / 4, b = i % 4;
      if (d >= hand.digits_size() || b >= hand.digits(d).bones_size()) continue;
      const auto& bone = hand.digits(d).bones(b);
      hg->prev_m[i] = core::ToEigen(bone.prev_joint_m());
      hg->next_m[i] = core::ToEigen(bone.next_joint_m());
      hg->radius_m[i] = geometry.BoneRadius(bone.width_m());
    }
    hg->present[i] = true;
  }
}

}  // namespace

void PoseHands(const HandCollisionGeometry& geometry, const core::TickHands& hands,
               SceneState* state) {
  for (int side = 0; side < 2; ++side) {
    const auto& hand = side == 0 ? hands.left : hands.right;
    if (!hand) {
      state->hands[side].reset();
      continue;
    }
    if (!state->hands[side]) state->hands[side].emplace();
    PoseHand(geometry, *hand, &*state->hands[side]);
  }
}

}  // namespace democap::scene
