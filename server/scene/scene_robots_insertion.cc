// The run's controller at a threaded insertion (scene_robots.h
// InsertionModel; docs/robot-run.md "The insertion: closed loop"). The
// compile aims the insertion at the mating part as it stood in the capture
// and assumes the held part sits in the gripper as the compile's grip put
// it; in the run the robot's own assembly stands where the robot built it
// (0.7-1.5 mm away) and the Ø4 shank has 0.25 mm of clearance in its hole.
// So at the insertion's start the controller measures both, as a
// vision-guided cell measures the hole and the part in its gripper, and
// moves the rest of the step by the difference. It moves the robot only:
// the parts move by contacts, the grasp servo and the mate rules as ever.
// The correction is the measured difference of the parts from the
// compile's model, not the distance from the program to its goal, so a
// program made to miss (the test hook, which moves the program and not the
// parts) still misses by what it was made to.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include "server/scene/scene_robots.h"

namespace democap::scene {
namespace {

// A corrected sample's TCP must be within these of its set point.
constexpr double kResidualM = 5e-5;
constexpr double kResidualRad = 0.05 * M_PI / 180;
constexpr int kDlsIterations = 30;
constexpr double kDlsDamping = 1e-4;  // λ², m² (rad²) per unit joint step

double Smooth(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// The share of the correction at sample k.
double Weight(const InsertionModel& in, int64_t k) {
  if (k <= in.first || k >= in.last) return 0;
  if (k < in.full)
    return Smooth(static_cast<double>(k - in.first) / static_cast<double>(in.full - in.first));
  if (k <= in.release) return 1;
  return Smooth(static_cast<double>(in.last - k) / static_cast<double>(in.last - in.release));
}

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double f) {
  Eigen::Isometry3d out = Eigen::Isometry3d::Identity();
  out.translation() = a.translation() + f * (b.translation() - a.translation());
  out.linear() = Eigen::Quaterniond(a.rotation())
                     .slerp(f, Eigen::Quaterniond(b.rotation()))
                     .toRotationMatrix();
  return out;
}

double AngleDeg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(Eigen::Quaterniond(R).normalized()).angle() * 180 / M_PI;
}

// The TCP error of q against `target` (cell frame): position, rotation vector.
Eigen::Matrix<double, 6, 1> Error(const robot::RobotKinematics& kin, const Eigen::VectorXd& q,
                                  const Eigen::Isometry3d& target) {
  const Eigen::Isometry3d T = kin.Fk(q);
  const Eigen::AngleAxisd aa(
      Eigen::Quaterniond(target.rotation() * T.rotation().transpose()).normalized());
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = target.translation() - T.translation();
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

// Damped least squares from `q` onto `target` (cell frame): q moves by
// Jᵀ(JJᵀ + λ²I)⁻¹ e until the error is within the residual bounds.
Eigen::VectorXd Dls(const robot::RobotKinematics& kin, const Eigen::Isometry3d& target,
                    Eigen::VectorXd q) {
  for (int i = 0; i < kDlsIterations; ++i) {
    const Eigen::Matrix<double, 6, 1> e = Error(kin, q, target);
    if (e.head<3>().norm() < 1e-7 && e.tail<3>().norm() < 1e-6) break;
    const Eigen::Matrix<double, 6, Eigen::Dynamic> J = kin.Jacobian(q);
    const Eigen::Matrix<double, 6, 6> A =
        J * J.transpose() + kDlsDamping * Eigen::Matrix<double, 6, 6>::Identity();
    q += J.transpose() * A.ldlt().solve(e);
  }
  return q;
}

std::string Figures(double m, double deg) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2f mm / %.2f deg", m * 1000, deg);
  return buf;
}

}  // namespace

void SceneRobots::MeasureInsertion(int r, int insertion, const SceneState& state) {
  const SceneRobotModel& rm = model_.robots[static_cast<size_t>(r)];
  const InsertionModel& in = rm.insertions[static_cast<size_t>(insertion)];
  const RobotState& rs = state.robots[static_cast<size_t>(r)];
  const robot::RobotKinematics& kin = *rm.kinematics;
  InsertionCorrection out;
  out.robot = r;
  out.step = in.step;
  out.part_a = in.part_a;
  const std::string& held = assembly_.instances[static_cast<size_t>(in.part_b)].name;
  const BodyState& body =
      state.bodies[static_cast<size_t>(state.parts[static_cast<size_t>(in.part_b)].body)];
  if (!body.grasp[static_cast<size_t>(rs.side)].grasped()) {
    out.why_not = "the gripper does not hold " + held;
    corrections_.push_back(out);
    return;
  }
  // Measured: the mating part, and the held part in the TCP.
  const Eigen::Isometry3d T_world_tcp =
      model_.T_world_cell * kin.Fk(Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(
                                rs.q.data(), static_cast<Eigen::Index>(rs.q.size()))));
  const Eigen::Isometry3d T_world_a = PartPose(state, in.part_a);
  const Eigen::Isometry3d T_tcp_b = T_world_tcp.inverse() * PartPose(state, in.part_b);
  // D moves the compile's mating part onto the run's; G turns the held part
  // as it sits in the gripper back into the compile's grip. A TCP T of the
  // program becomes D T G: the held part then stands to the run's mating
  // part as the program had it stand to the compile's.
  const Eigen::Isometry3d D = T_world_a * in.T_world_a_compiled.inverse();
  const Eigen::Isometry3d G = in.T_tcp_b_compiled * T_tcp_b.inverse();
  out.mating_m = (T_world_a.translation() - in.T_world_a_compiled.translation()).norm();
  out.mating_deg = AngleDeg(D.rotation());
  out.grip_m = (T_tcp_b.translation() - in.T_tcp_b_compiled.translation()).norm();
  out.grip_deg = AngleDeg(T_tcp_b.rotation() * in.T_tcp_b_compiled.rotation().transpose());
  auto track_q = [&](int64_t k) {
    const auto& p = rm.track->samples(static_cast<int>(k)).position();
    return Eigen::VectorXd(
        Eigen::Map<const Eigen::VectorXd>(p.data(), static_cast<Eigen::Index>(p.size())));
  };
  {
    const Eigen::Isometry3d T = model_.T_world_cell * kin.Fk(track_q(in.full));
    const Eigen::Isometry3d C = D * T * G;
    out.tcp_m = (C.translation() - T.translation()).norm();
    out.tcp_deg = AngleDeg(C.rotation() * T.rotation().transpose());
  }
  const std::string a_name = assembly_.instances[static_cast<size_t>(in.part_a)].name;
  if (out.mating_m > kMaxInsertionCorrectionM || out.mating_deg > kMaxInsertionCorrectionDeg ||
      out.grip_m > kMaxInsertionCorrectionM || out.grip_deg > kMaxInsertionCorrectionDeg) {
    out.why_not = a_name + " " + Figures(out.mating_m, out.mating_deg) + " from the compile's, " +
                  held + " in the gripper " + Figures(out.grip_m, out.grip_deg) +
                  " from the compile's grip: beyond the " +
                  Figures(kMaxInsertionCorrectionM, kMaxInsertionCorrectionDeg) +
                  " a fine motion is corrected by";
    corrections_.push_back(out);
    return;
  }
  Corrected c;
  c.insertion = insertion;
  c.first = in.first;
  const Eigen::Isometry3d T_cell_world = model_.T_world_cell.inverse();
  Eigen::VectorXd prev_track, prev_corrected;
  for (int64_t k = in.first; k <= in.last; ++k) {
    const Eigen::VectorXd q = track_q(k);
    const Eigen::Isometry3d T = model_.T_world_cell * kin.Fk(q);
    const Eigen::Isometry3d target = T_cell_world * Interpolate(T, D * T * G, Weight(in, k));
    const Eigen::VectorXd seed =
        k == in.first ? q : Eigen::VectorXd(q + prev_corrected - prev_track);
    Eigen::VectorXd qc = Dls(kin, target, seed);
    const Eigen::Matrix<double, 6, 1> e = Error(kin, qc, target);
    out.residual_m = std::max(out.residual_m, e.head<3>().norm());
    out.residual_deg = std::max(out.residual_deg, e.tail<3>().norm() * 180 / M_PI);
    if (e.head<3>().norm() > kResidualM || e.tail<3>().norm() > kResidualRad ||
        !kin.WithinLimits(qc)) {
      out.why_not = "sample " + std::to_string(k) + ": the corrected TCP " +
                    (kin.WithinLimits(qc)
                         ? "not reached, " +
                               Figures(e.head<3>().norm(), e.tail<3>().norm() * 180 / M_PI) + " off"
                         : "beyond a joint limit");
      corrections_.push_back(out);
      return;
    }
    prev_track = q;
    prev_corrected = qc;
    c.q.push_back(std::move(qc));
  }
  out.applied = true;
  corrections_.push_back(out);
  corrected_[static_cast<size_t>(r)] = std::move(c);
}

}  // namespace democap::scene
