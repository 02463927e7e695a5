#include "server/robot/gripper.h"

#include <cmath>
#include <sstream>

#include "server/analysis/assembly_plan.h"

namespace democap::robot {

Result<GripperGrasp> GraspToGripper(const democap::v1::Grasp& grasp,
                                    const democap::v1::GripperSpec& gripper, int step) {
  std::ostringstream where;
  where << "step " << step << " (part " << grasp.part() << ")";
  if (gripper.kind() != democap::v1::GRIPPER_KIND_PARALLEL) {
    return InvalidArgument(where.str() + ": gripper.kind: only GRIPPER_KIND_PARALLEL");
  }
  if (!(gripper.stroke_m() > 0)) return InvalidArgument(where.str() + ": gripper.stroke_m: <= 0");
  const democap::v1::ContactPoint* thumb = nullptr;
  for (const auto& c : grasp.contacts()) {
    if (c.finger() == democap::v1::FINGER_THUMB) thumb = &c;
  }
  auto point = [](const democap::v1::ContactPoint& c) {
    return Eigen::Vector3d(c.point_x_m(), c.point_y_m(), c.point_z_m());
  };
  const democap::v1::ContactPoint* opposing = nullptr;
  double widest = -1;
  if (thumb) {
    for (const auto& c : grasp.contacts()) {
      if (c.finger() == democap::v1::FINGER_THUMB || c.finger() == democap::v1::FINGER_PALM) {
        continue;
      }
      const double d = (point(c) - point(*thumb)).norm();
      if (d > widest) {
        widest = d;
        opposing = &c;
      }
    }
  }
  if (!thumb || !opposing || widest < 1e-4) {
    std::ostringstream m;
    m << where.str() << ": the grasp needs a thumb contact and an opposing finger's; it has";
    if (grasp.contacts().empty()) m << " none";
    for (const auto& c : grasp.contacts()) m << " " << democap::v1::Finger_Name(c.finger());
    return FailedPrecondition(m.str());
  }
  GripperGrasp g;
  g.width_m = widest;
  if (g.width_m > gripper.stroke_m()) {
    std::ostringstream m;
    m.precision(4);
    m << where.str() << ": grasp width " << g.width_m * 1e3
      << " mm is wider than the gripper's stroke " << gripper.stroke_m() * 1e3 << " mm";
    return FailedPrecondition(m.str());
  }
  const Eigen::Isometry3d T_part_palm = analysis::FromTransform4x4(grasp.t_part_palm());
  const Eigen::Vector3d pt = point(*thumb), pf = point(*opposing);
  const Eigen::Vector3d y = (pf - pt).normalized();
  // Leap palm basis: y = -palm normal (hand.proto), z = -direction.
  Eigen::Vector3d n = -T_part_palm.linear().col(1);
  Eigen::Vector3d z = n - n.dot(y) * y;
  if (z.norm() < 0.1) {  // palm normal along the closing line: use the fingers' direction
    n = -T_part_palm.linear().col(2);
    z = n - n.dot(y) * y;
  }
  z.normalize();
  Eigen::Matrix3d R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  g.T_part_tcp.linear() = R;
  g.T_part_tcp.translation() = (pt + pf) / 2;
  g.T_palm_tcp = T_part_palm.inverse() * g.T_part_tcp;
  return g;
}

}  // namespace democap::robot
