#include "server/core/transforms.h"

namespace democap::core {
namespace {

void Point(const Eigen::Isometry3d& t, democap::v1::Vec3* v) {
  ToProto(Eigen::Vector3d(t * ToEigen(*v)), v);
}
void Direction(const Eigen::Isometry3d& t, democap::v1::Vec3* v) {
  ToProto(Eigen::Vector3d(t.linear() * ToEigen(*v)), v);
}
void Rotation(const Eigen::Quaterniond& r, democap::v1::Quat* q) {
  ToProto(Eigen::Quaterniond(r * ToEigen(*q)), q);
}

}  // namespace

void TransformHand(const Eigen::Isometry3d& t, democap::v1::Hand* hand) {
  if (t.isApprox(Eigen::Isometry3d::Identity(), 0.0)) return;
  const Eigen::Quaterniond r(t.rotation());
  Point(t, hand->mutable_palm_position_m());
  Rotation(r, hand->mutable_palm_orientation());
  Direction(t, hand->mutable_palm_velocity_m_s());
  Direction(t, hand->mutable_palm_normal());
  Direction(t, hand->mutable_direction());
  for (auto& digit : *hand->mutable_digits()) {
    for (auto& bone : *digit.mutable_bones()) {
      Point(t, bone.mutable_prev_joint_m());
      Point(t, bone.mutable_next_joint_m());
      Rotation(r, bone.mutable_rotation());
    }
  }
}

}  // namespace democap::core
