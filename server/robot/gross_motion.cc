#include "server/robot/gross_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace democap::robot {
namespace {

// Rest-to-rest trapezoid on u in [0, 1] (a triangle when short).
double TrapezoidAt(double t, double v, double a, double* T_out) {
  if (a * 1.0 < v * v) v = std::sqrt(a);
  const double t_acc = v / a, t_flat = (1.0 - v * t_acc) / v, T = 2 * t_acc + t_flat;
  if (T_out) *T_out = T;
  if (t <= 0) return 0;
  if (t >= T) return 1;
  if (t < t_acc) return 0.5 * a * t * t;
  if (t < t_acc + t_flat) return 0.5 * a * t_acc * t_acc + v * (t - t_acc);
  return 1 - 0.5 * a * (T - t) * (T - t);
}

}  // namespace

Result<std::vector<Eigen::VectorXd>> JointSpaceMove(const RobotKinematics& robot,
                                                    const Eigen::VectorXd& q0,
                                                    const Eigen::VectorXd& q1,
                                                    const GrossMotionSettings& s) {
  if (q0.size() != robot.dof() || q1.size() != robot.dof()) {
    return InvalidArgument("gross motion: configurations must have one value per joint");
  }
  for (int j = 0; j < robot.dof(); ++j) {
    const JointLimit& l = robot.limits()[j];
    for (double v : {q0[j], q1[j]}) {
      if (v < l.lower || v > l.upper) {
        return InvalidArgument("gross motion: joint \"" + l.joint + "\" outside its limits");
      }
    }
  }
  const Eigen::VectorXd dq = q1 - q0;
  std::vector<Eigen::VectorXd> out{q0};
  if (dq.cwiseAbs().maxCoeff() < 1e-12) return out;
  double v_u = std::numeric_limits<double>::infinity(), a_u = v_u;
  for (int j = 0; j < robot.dof(); ++j) {
    if (std::abs(dq[j]) < 1e-12) continue;
    const double vj = s.joint_speed_fraction * robot.limits()[j].velocity;
    v_u = std::min(v_u, vj / std::abs(dq[j]));
    a_u = std::min(a_u, vj / s.joint_accel_time_s / std::abs(dq[j]));
  }
  // TCP speed per unit du/dt along the line, sampled: |J_v(q(u)) Δq|.
  double c = 0;
  for (int i = 0; i <= 64; ++i) {
    const Eigen::VectorXd q = q0 + (i / 64.0) * dq;
    c = std::max(c, (robot.Jacobian(q).topRows<3>() * dq).norm());
  }
  double scale = 1.0;  // slows the move until the sampled TCP chords keep the speed
  for (int attempt = 0; attempt < 4; ++attempt) {
    const double vu = std::min(v_u, s.max_tool_speed_m_s / (c * 1.05 * scale));
    const double au = std::min(a_u, s.max_tool_accel_m_s2 / (c * 1.05 * scale));
    double T = 0;
    TrapezoidAt(0, vu, au, &T);
    const int64_t n = std::max<int64_t>(1, std::ceil(T / s.cycle_s));
    out.assign(1, q0);
    double worst = 0;
    Eigen::Vector3d p_prev = robot.Fk(q0).translation();
    for (int64_t k = 1; k <= n; ++k) {
      const double u = TrapezoidAt(k * T / n, vu, au, nullptr);
      out.push_back(k == n ? q1 : Eigen::VectorXd(q0 + u * dq));
      const Eigen::Vector3d p = robot.Fk(out.back()).translation();
      worst = std::max(worst, (p - p_prev).norm() / s.cycle_s);
      p_prev = p;
    }
    if (worst <= s.max_tool_speed_m_s) break;
    scale *= worst / s.max_tool_speed_m_s * 1.01;
  }
  return out;
}

}  // namespace democap::robot
