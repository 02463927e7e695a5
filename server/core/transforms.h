// Conversions between proto geometry and Eigen, and rigid transforms of hands.
#pragma once

#include <Eigen/Geometry>

#include "democap/v1/geometry.pb.h"
#include "democap/v1/hand.pb.h"

namespace democap::core {

inline Eigen::Vector3d ToEigen(const democap::v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }
inline Eigen::Quaterniond ToEigen(const democap::v1::Quat& q) {
  return Eigen::Quaterniond(q.w(), q.x(), q.y(), q.z());
}
inline Eigen::Isometry3d ToEigen(const democap::v1::Pose& p) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  if (p.has_orientation()) t.linear() = ToEigen(p.orientation()).normalized().toRotationMatrix();
  t.translation() = ToEigen(p.position_m());
  return t;
}

inline void ToProto(const Eigen::Vector3d& v, democap::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}
inline void ToProto(const Eigen::Quaterniond& q, democap::v1::Quat* out) {
  out->set_w(q.w());
  out->set_x(q.x());
  out->set_y(q.y());
  out->set_z(q.z());
}
inline democap::v1::Pose ToProtoPose(const Eigen::Isometry3d& t) {
  democap::v1::Pose p;
  ToProto(Eigen::Vector3d(t.translation()), p.mutable_position_m());
  ToProto(Eigen::Quaterniond(t.rotation()), p.mutable_orientation());
  return p;
}

// Applies T_world_tracker to every position, orientation and direction of a
// hand given in the tracker frame. Identity leaves the hand bit-for-bit unchanged.
void TransformHand(const Eigen::Isometry3d& T_world_tracker, democap::v1::Hand* hand);

}  // namespace democap::core
