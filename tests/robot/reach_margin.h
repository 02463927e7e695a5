// Test-only: how far inside a KR5-like arm's reach a TCP pose lies, from
// the arm's geometry alone (no IK). Such an arm (a yaw joint, two parallel
// pitch joints, a spherical wrist) puts a TCP pose's wrist centre W at a
// fixed point of the TCP frame, and W is reachable by position exactly when
// its distance d from the shoulder pitch axis, with the yaw turned towards
// W, lies in [|l1 − l2|, l1 + l2] (upper arm l1: shoulder to elbow axis;
// forearm l2: elbow axis to W). The margin is l1 + l2 − d: positive inside,
// negative by how far W lies outside. Joint limits (the wrist's ±120°) are
// not part of it; the compile checks those.
//
// The constants come from the chain at q = 0 (RobotKinematics::LinkPoses),
// so a different placement (base_pose) or TCP offset needs no new numbers.
#pragma once

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "server/robot/kinematics.h"

namespace democap::robot::testing {

struct ArmReach {
  // The yaw joint's link at q = 0: its z is the yaw axis, x the arm's
  // direction at yaw 0.
  Eigen::Isometry3d T_cell_base = Eigen::Isometry3d::Identity();
  Eigen::Vector3d wrist_in_tcp = Eigen::Vector3d::Zero();  // W in the TCP frame
  double shoulder_radial_m = 0;  // shoulder pitch axis from the yaw axis (base x at q = 0)
  double shoulder_height_m = 0;  // ... and along it from T_cell_base's origin
  double wrist_lateral_m = 0;    // W off the yaw plane, along the pitch axes
  double upper_arm_m = 0, forearm_m = 0;
  double max_m() const { return upper_arm_m + forearm_m; }
};

namespace internal {
// The point of line (p, u) nearest line (q, v); u, v unit, not parallel.
inline Eigen::Vector3d NearestOnLine(const Eigen::Vector3d& p, const Eigen::Vector3d& u,
                                     const Eigen::Vector3d& q, const Eigen::Vector3d& v) {
  const Eigen::Vector3d w = p - q;
  const double b = u.dot(v), d = u.dot(w), e = v.dot(w);
  const double s = (b * e - d) / (1 - b * b);
  return p + s * u;
}
inline double DistanceToLine(const Eigen::Vector3d& x, const Eigen::Vector3d& p,
                             const Eigen::Vector3d& u) {
  const Eigen::Vector3d r = x - p;
  return (r - r.dot(u) * u).norm();
}
}  // namespace internal

// `yaw`, `shoulder`, `elbow`, `wrist`, `flange`: the child links of the
// yaw, shoulder pitch, elbow pitch, wrist pitch and wrist roll joints (the
// KR5 URDF's names by default). The yaw axis is its link's z, the pitch
// axes the links' y, the roll axis the flange's x (as in the KR5's URDF).
inline ArmReach ArmReachOf(const RobotKinematics& k, const std::string& yaw = "shoulder",
                           const std::string& shoulder = "bicep",
                           const std::string& elbow = "elbow", const std::string& wrist = "wrist",
                           const std::string& flange = "palm") {
  const Eigen::VectorXd q0 = Eigen::VectorXd::Zero(k.dof());
  const std::vector<Eigen::Isometry3d> poses = k.LinkPoses(q0);
  auto pose = [&](const std::string& name) {
    for (size_t i = 0; i < k.link_names().size(); ++i)
      if (k.link_names()[i] == name) return poses[i];
    std::abort();  // a test's wrong link name
  };
  ArmReach a;
  a.T_cell_base = pose(yaw);
  const Eigen::Isometry3d S = pose(shoulder), E = pose(elbow), Wr = pose(wrist), F = pose(flange);
  const Eigen::Vector3d w = internal::NearestOnLine(F.translation(), F.linear().col(0),
                                                    Wr.translation(), Wr.linear().col(1));
  a.wrist_in_tcp = k.Fk(q0).inverse() * w;
  const Eigen::Vector3d s_b = a.T_cell_base.inverse() * S.translation();
  const Eigen::Vector3d w_b = a.T_cell_base.inverse() * w;
  a.shoulder_radial_m = s_b.x();
  a.shoulder_height_m = s_b.z();
  a.wrist_lateral_m = w_b.y();
  a.upper_arm_m =
      internal::DistanceToLine(E.translation(), S.translation(), S.linear().col(1).normalized());
  a.forearm_m = internal::DistanceToLine(w, E.translation(), E.linear().col(1).normalized());
  return a;
}

// W of a TCP pose, in the cell frame.
inline Eigen::Vector3d WristCentre(const ArmReach& a, const Eigen::Isometry3d& T_cell_tcp) {
  return T_cell_tcp * a.wrist_in_tcp;
}

// d of W from the shoulder pitch axis with the yaw turned towards W (the
// front of the arm: the shorter of the two).
inline double ShoulderToWrist(const ArmReach& a, const Eigen::Isometry3d& T_cell_tcp) {
  const Eigen::Vector3d w = a.T_cell_base.inverse() * WristCentre(a, T_cell_tcp);
  const double radial2 = w.x() * w.x() + w.y() * w.y() - a.wrist_lateral_m * a.wrist_lateral_m;
  const double radial = std::sqrt(std::max(radial2, 0.0));
  return std::hypot(radial - a.shoulder_radial_m, w.z() - a.shoulder_height_m);
}

// l1 + l2 − d: how far inside the reach (m); negative: outside by that much.
inline double ReachMargin(const ArmReach& a, const Eigen::Isometry3d& T_cell_tcp) {
  return a.max_m() - ShoulderToWrist(a, T_cell_tcp);
}

}  // namespace democap::robot::testing
