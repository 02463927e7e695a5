#include "server/scene/scene_hands.h"

#include <algorithm>

#include "server/core/transforms.h"

namespace democap::scene {
namespace {

void PoseHand(const democap::v1::Hand& hand, HandGeometry* hg) {
  const double palm_w = hand.palm_width_m() > 0.02 ? hand.palm_width_m() : 0.085;
  hg->T_world_palm = Eigen::Isometry3d::Identity();
  hg->T_world_palm.linear() =
      core::ToEigen(hand.palm_orientation()).normalized().toRotationMatrix();
  hg->T_world_palm.translation() = core::ToEigen(hand.palm_position_m());
  for (int i = 0; i < kBonesPerHand; ++i) {
    if (i == kPalmBone) {
      hg->radius_m[i] = palm_w / 2;
      hg->palm_half_m = Eigen::Vector3d(palm_w / 2, 0.012, 0.09 / 2);
    } else {
      const int d = i / 4, b = i % 4;
      if (d >= hand.digits_size() || b >= hand.digits(d).bones_size()) continue;
      const auto& bone = hand.digits(d).bones(b);
      hg->prev_m[i] = core::ToEigen(bone.prev_joint_m());
      hg->next_m[i] = core::ToEigen(bone.next_joint_m());
      hg->radius_m[i] = std::max(0.004, bone.width_m() / 2);
    }
    hg->present[i] = true;
  }
}

}  // namespace

void PoseHands(const core::TickHands& hands, SceneState* state) {
  for (int side = 0; side < 2; ++side) {
    const auto& hand = side == 0 ? hands.left : hands.right;
    if (!hand) {
      state->hands[side].reset();
      continue;
    }
    if (!state->hands[side]) state->hands[side].emplace();
    PoseHand(*hand, &*state->hands[side]);
  }
}

}  // namespace democap::scene
