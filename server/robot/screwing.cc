#include "server/robot/screwing.h"

#include <cmath>
#include <sstream>

namespace democap::robot {

Result<ScrewMotion> PlanScrew(const RobotKinematics& robot, const Eigen::VectorXd& q_start,
                              const Eigen::Vector3d& axis_cell, double turns, double pitch_m,
                              const democap::v1::GripperSpec& gripper, int step) {
  const Eigen::Vector3d axis = axis_cell.normalized();
  const Eigen::Isometry3d T0 = robot.Fk(q_start);
  const double theta = turns * 2 * M_PI;
  const double advance = pitch_m * std::abs(turns);
  ScrewMotion sm;
  // The last joint's axis in the cell: its Jacobian column's angular part.
  const int last = robot.dof() - 1;
  const JointLimit& lim = robot.limits()[last];
  const Eigen::Matrix<double, 6, Eigen::Dynamic> J = robot.Jacobian(q_start);
  const Eigen::Vector3d w = J.col(last).tail<3>();
  const Eigen::Vector3d v = J.col(last).head<3>();  // = w × (tcp − a point on the axis)
  const double sign = w.dot(axis) >= 0 ? 1.0 : -1.0;
  const bool aligned = !lim.prismatic && w.norm() > 0.5 &&
                       std::acos(std::min(1.0, std::abs(w.normalized().dot(axis)))) < M_PI / 180;
  const bool on_axis = v.norm() < 1e-3;  // |v| = distance of the TCP from the joint axis
  const double q_end = q_start[last] + sign * theta;
  const bool fits = q_end >= lim.lower && q_end <= lim.upper;
  std::ostringstream why;
  why.precision(4);
  if (aligned && on_axis && fits) {
    sm.by_last_joint = true;
    sm.joint = lim.joint;
    const int n =
        std::max(1, static_cast<int>(std::ceil(std::abs(turns) * 360 / kScrewWaypointDeg)));
    for (int i = 1; i <= n; ++i) {
      const double f = static_cast<double>(i) / n;
      Eigen::Isometry3d T = T0;
      T.linear() = Eigen::AngleAxisd(f * theta, axis).toRotationMatrix() * T0.linear();
      T.translation() += f * advance * axis;
      sm.waypoints.push_back(T);
    }
    why << "by joint \"" << lim.joint << "\" (its axis is the screw's; " << turns * 360
        << " deg fit in its range)";
    sm.reason = why.str();
    return sm;
  }
  std::ostringstream cause;
  cause.precision(4);
  if (!aligned || !on_axis) {
    cause << "joint \"" << lim.joint << "\"'s axis is not the screw's";
  } else {
    cause << "joint \"" << lim.joint << "\" at " << q_start[last] << " rad cannot turn "
          << turns * 360 << " deg within [" << lim.lower << ", " << lim.upper << "]";
  }
  if (!gripper.spindle()) {
    std::ostringstream m;
    m << "step " << step << ": the screw's " << turns << " turns cannot be driven: " << cause.str()
      << " and the gripper has no spindle";
    return FailedPrecondition(m.str());
  }
  sm.duration_s = std::abs(turns) / kSpindleTurnsPerS;
  Eigen::Isometry3d T = T0;
  T.translation() += advance * axis;
  sm.waypoints.push_back(T);
  sm.reason = "by the gripper's spindle: " + cause.str();
  return sm;
}

}  // namespace democap::robot
