#include "server/robot/fine_motion.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include <Eigen/SVD>

namespace democap::robot {
namespace {

// Trapezoidal speed profile over arc length S, rest to rest (a triangle
// when S is too short to reach the speed).
struct Trapezoid {
  double S, v, a, t_acc, t_flat, T;
  Trapezoid(double S_, double v_, double a_) : S(S_), v(v_), a(a_) {
    if (S * a < v * v) v = std::sqrt(S * a);
    t_acc = v > 0 ? v / a : 0;
    t_flat = v > 0 ? (S - v * t_acc) / v : 0;
    T = 2 * t_acc + t_flat;
  }
  double At(double t) const {  // s(t)
    if (t <= 0) return 0;
    if (t >= T) return S;
    if (t < t_acc) return 0.5 * a * t * t;
    if (t < t_acc + t_flat) return 0.5 * a * t_acc * t_acc + v * (t - t_acc);
    const double r = T - t;
    return S - 0.5 * a * r * r;
  }
  double TimeAt(double s) const {  // t(s), the inverse
    if (s <= 0) return 0;
    if (s >= S) return T;
    const double s_acc = 0.5 * a * t_acc * t_acc;
    if (s < s_acc) return std::sqrt(2 * s / a);
    if (s < S - s_acc) return t_acc + (s - s_acc) / v;
    return T - std::sqrt(2 * (S - s) / a);
  }
};

Eigen::Isometry3d Interpolate(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double u) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = a.translation() + u * (b.translation() - a.translation());
  T.linear() =
      Eigen::Quaterniond(a.linear()).slerp(u, Eigen::Quaterniond(b.linear())).toRotationMatrix();
  return T;
}

// The refinement's bounds: iterations per sample, and the target error as
// a fraction of the tolerance (0.01 mm, 0.01°).
constexpr int kRefineIterations = 12;
constexpr double kRefineFraction = 0.1;
// At most this many cycles for one cycle's stretch of path (1/64 the speed).
constexpr int kMaxSubsteps = 64;

}  // namespace

Eigen::Matrix<double, 6, 1> PoseError(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to) {
  Eigen::Matrix<double, 6, 1> e;
  e.head<3>() = to.translation() - from.translation();
  const Eigen::AngleAxisd aa(to.linear() * from.linear().transpose());
  e.tail<3>() = aa.axis() * aa.angle();
  return e;
}

std::string DescribePose(const Eigen::Isometry3d& T) {
  std::ostringstream m;
  m.setf(std::ios::fixed);
  m.precision(4);
  const Eigen::Vector3d p = T.translation();
  const Eigen::Vector3d rpy = T.linear().eulerAngles(2, 1, 0).reverse() * 180 / M_PI;
  m << "(" << p.x() << ", " << p.y() << ", " << p.z() << ") m, rpy (";
  m.precision(2);
  m << rpy.x() << ", " << rpy.y() << ", " << rpy.z() << ") deg";
  return m.str();
}

Eigen::VectorXd DampedLeastSquaresStep(const RobotKinematics& robot, const Eigen::VectorXd& q,
                                       const Eigen::Matrix<double, 6, 1>& dx,
                                       const FineMotionSettings& s, double* sigma_min) {
  const int n = robot.dof();
  Eigen::Matrix<double, 6, Eigen::Dynamic> J = robot.Jacobian(q);
  // Angular rows in metres at the rotation radius: one unit for the SVD.
  J.bottomRows<3>() *= s.rotation_radius_m;
  Eigen::Matrix<double, 6, 1> e = dx;
  e.tail<3>() *= s.rotation_radius_m;
  // Joint-limit weights w = 1 + |∂H/∂q|, H = Σ (u−l)² / (4 (u−q)(q−l))
  // (Chan & Dubey): 1 mid-range, growing without bound at a limit.
  Eigen::VectorXd inv_sqrt_w(n);
  for (int i = 0; i < n; ++i) {
    const JointLimit& l = robot.limits()[i];
    double w = 1;
    if (std::isfinite(l.lower) && std::isfinite(l.upper)) {
      const double r = l.upper - l.lower;
      const double du = std::max(l.upper - q[i], 1e-9), dl = std::max(q[i] - l.lower, 1e-9);
      w += std::abs(r * r * (2 * q[i] - l.upper - l.lower) / (4 * du * du * dl * dl));
    }
    inv_sqrt_w[i] = 1 / std::sqrt(w);
  }
  const Eigen::MatrixXd Jw = J * inv_sqrt_w.asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Jw, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd& sv = svd.singularValues();
  const double smin = sv.size() < 6 ? 0.0 : sv[sv.size() - 1];
  if (sigma_min) *sigma_min = smin;
  double lambda2 = 0;
  if (smin < s.singular_band) {
    const double r = smin / s.singular_band;
    lambda2 = (1 - r * r) * s.damping_max * s.damping_max;
  }
  const Eigen::VectorXd ue = svd.matrixU().transpose() * e;
  Eigen::VectorXd y(sv.size());
  for (int i = 0; i < sv.size(); ++i) {
    const double d = sv[i] * sv[i] + lambda2;
    y[i] = d > 0 ? sv[i] / d * ue[i] : 0;
  }
  return inv_sqrt_w.asDiagonal() * (svd.matrixV() * y);
}

namespace {

// The joint increment from q to the set point: feed-forward (the set
// point's advance) and feedback (the error left at q) in one twist, then
// refined offline (damped Newton on the pose error) until within a tenth
// of the tolerance: the step's second-order residue and, near a
// singularity, what the damping withheld. After the second iteration the
// damping halves each one; an iteration is kept only if it lowers the error
// and every joint stays within its velocity limit.
Eigen::VectorXd Solve(const RobotKinematics& robot, const Eigen::VectorXd& q,
                      const Eigen::Isometry3d& target, const FineMotionSettings& s,
                      double* sigma_min) {
  const auto err = [&](const Eigen::VectorXd& d) {
    const Eigen::Matrix<double, 6, 1> r = PoseError(robot.Fk(q + d), target);
    return std::max(r.head<3>().norm() / s.position_tolerance_m,
                    r.tail<3>().norm() / s.orientation_tolerance_rad);
  };
  const auto within_velocity = [&](const Eigen::VectorXd& d) {
    for (int j = 0; j < robot.dof(); ++j) {
      if (std::abs(d[j]) > robot.limits()[j].velocity * s.cycle_s) return false;
    }
    return true;
  };
  Eigen::VectorXd dq =
      DampedLeastSquaresStep(robot, q, PoseError(robot.Fk(q), target), s, sigma_min);
  FineMotionSettings refine = s;
  double e_dq = err(dq);
  for (int it = 0; it < kRefineIterations && e_dq > kRefineFraction; ++it) {
    const Eigen::Matrix<double, 6, 1> r = PoseError(robot.Fk(q + dq), target);
    const Eigen::VectorXd cand = dq + DampedLeastSquaresStep(robot, q + dq, r, refine, nullptr);
    const double e_cand = err(cand);
    const bool better = e_cand < e_dq && within_velocity(cand);
    if (better) {
      dq = cand;
      e_dq = e_cand;
    }
    if (!better || it >= 1) refine.damping_max *= 0.5;
  }
  return dq;
}

// Empty when q + dq is a good sample for `target`, else why not (a joint
// leaving its limits or above its velocity, or the tracking error above the
// tolerance; between waypoints in the singular band, above its bound).
std::string Check(const RobotKinematics& robot, const Eigen::VectorXd& q, const Eigen::VectorXd& dq,
                  const Eigen::Isometry3d& target, const FineMotionSettings& s, double smin,
                  bool at_waypoint, double t_s, const std::string& where) {
  const Eigen::VectorXd q_next = q + dq;
  std::ostringstream m;
  m.precision(4);
  for (int j = 0; j < robot.dof(); ++j) {
    const JointLimit& l = robot.limits()[j];
    if (q_next[j] < l.lower || q_next[j] > l.upper) {
      m << where << ": joint \"" << l.joint << "\" would leave its limits [" << l.lower << ", "
        << l.upper << "] at " << q_next[j] << " rad, " << t_s
        << " s into the motion, TCP set point " << DescribePose(target);
      return m.str();
    }
    if (std::abs(dq[j]) > l.velocity * s.cycle_s) {
      m << where << ": joint \"" << l.joint << "\" would move at " << dq[j] / s.cycle_s
        << " rad/s, above its limit " << l.velocity << ", " << t_s << " s into the motion near "
        << DescribePose(target) << " (smallest singular value " << smin
        << " m: near a singularity)";
      return m.str();
    }
  }
  const Eigen::Matrix<double, 6, 1> e = PoseError(robot.Fk(q_next), target);
  const double ep = e.head<3>().norm(), er = e.tail<3>().norm();
  const bool band = !at_waypoint && smin < s.singular_band;
  if (ep > (band ? s.singular_position_tolerance_m : s.position_tolerance_m) ||
      er > (band ? s.singular_orientation_tolerance_rad : s.orientation_tolerance_rad)) {
    m << where << ": tracking error " << ep * 1e3 << " mm, " << er * 180 / M_PI << " deg at " << t_s
      << " s into the motion, set point " << DescribePose(target) << " (smallest singular value "
      << smin << " m: near a singularity)";
    return m.str();
  }
  return "";
}

}  // namespace

Result<JointTrajectory> TrackToolPath(const RobotKinematics& robot, const Eigen::VectorXd& q_start,
                                      const std::vector<Eigen::Isometry3d>& waypoints,
                                      const FineMotionSettings& s, const std::string& where) {
  if (!(s.cycle_s > 0) || !(s.max_tool_speed_m_s > 0) || !(s.max_tool_accel_m_s2 > 0)) {
    return InvalidArgument(where + ": cycle, tool speed and acceleration must be > 0");
  }
  // The path: the start pose, then every waypoint.
  std::vector<Eigen::Isometry3d> pts{robot.Fk(q_start)};
  pts.insert(pts.end(), waypoints.begin(), waypoints.end());
  const size_t np = pts.size();
  std::vector<double> S(np, 0.0);  // arc length at each point
  for (size_t i = 1; i < np; ++i) {
    const double dp = (pts[i].translation() - pts[i - 1].translation()).norm();
    const double dth = Eigen::AngleAxisd(pts[i].linear() * pts[i - 1].linear().transpose()).angle();
    S[i] = S[i - 1] + std::max(dp, s.rotation_radius_m * dth);
  }
  // Each sample lands within the refinement's error of its set point, so a
  // cycle's step can exceed the path's by twice that: the profile keeps
  // that much speed in hand (5 mm/s at 0.01 mm and 4 ms) and the TCP stays
  // within the tool speed (at 0.25 m/s it overshot by 0.4 % without).
  const double headroom = 2 * kRefineFraction * s.position_tolerance_m / s.cycle_s;
  const double speed = headroom < 0.5 * s.max_tool_speed_m_s ? s.max_tool_speed_m_s - headroom
                                                             : s.max_tool_speed_m_s;
  const Trapezoid profile(S.back(), speed, s.max_tool_accel_m_s2);
  // Whole cycles between points, never fewer than the profile's time needs
  // (a zero-length gap takes none).
  std::vector<int64_t> K(np, 0);
  std::vector<double> tn(np, 0.0);
  for (size_t i = 1; i < np; ++i) {
    tn[i] = profile.TimeAt(S[i]);
    const double cycles = (tn[i] - tn[i - 1]) / s.cycle_s;
    K[i] = K[i - 1] + (S[i] > S[i - 1] ? std::max<int64_t>(1, std::ceil(cycles - 1e-9)) : 0);
  }
  JointTrajectory out;
  out.q.reserve(K.back() + 1);
  out.q.push_back(q_start);
  out.target.push_back(pts[0]);
  out.min_singular_value = std::numeric_limits<double>::infinity();
  size_t seg = 1, wp = 1;
  while (wp < np && K[wp] == 0) {
    out.waypoint_sample.push_back(0);
    ++wp;
  }
  Eigen::VectorXd q = q_start;
  for (int64_t k = 1; k <= K.back(); ++k) {
    while (K[seg] < k) ++seg;
    const double f = static_cast<double>(k - K[seg - 1]) / (K[seg] - K[seg - 1]);
    const double sk = profile.At(tn[seg - 1] + f * (tn[seg] - tn[seg - 1]));
    const double u =
        S[seg] > S[seg - 1] ? std::clamp((sk - S[seg - 1]) / (S[seg] - S[seg - 1]), 0.0, 1.0) : 1.0;
    const Eigen::Isometry3d target = Interpolate(pts[seg - 1], pts[seg], u);
    // The cycle from the last set point to `target`; where it cannot be
    // tracked (near a singularity: joint rates or the damping's residue),
    // the same stretch of path again in 2, 4, ... up to kMaxSubsteps cycles:
    // the profile slowed there. The first attempt's failure is reported.
    const Eigen::Isometry3d from = out.target.back();
    const bool at_waypoint = wp < np && K[wp] == k;
    std::string failure;
    bool done = false;
    for (int m = 1; m <= kMaxSubsteps && !done; m *= 2) {
      Eigen::VectorXd qs = q;
      std::vector<Eigen::VectorXd> qv;
      std::vector<Eigen::Isometry3d> tv;
      double smin_m = std::numeric_limits<double>::infinity();
      std::string why;
      for (int j = 1; j <= m && why.empty(); ++j) {
        const Eigen::Isometry3d tj = j == m ? target : Interpolate(from, target, double(j) / m);
        const double t_s = (static_cast<int64_t>(out.q.size()) + j - 1) * s.cycle_s;
        double smin = 0;
        const Eigen::VectorXd dq = Solve(robot, qs, tj, s, &smin);
        smin_m = std::min(smin_m, smin);
        why = Check(robot, qs, dq, tj, s, smin, j == m && at_waypoint, t_s, where);
        qs += dq;
        qv.push_back(qs);
        tv.push_back(tj);
      }
      if (!why.empty()) {
        if (failure.empty()) failure = why;
        continue;
      }
      for (size_t j = 0; j < qv.size(); ++j) {
        const Eigen::Matrix<double, 6, 1> e = PoseError(robot.Fk(qv[j]), tv[j]);
        const double ep = e.head<3>().norm(), er = e.tail<3>().norm();
        out.max_position_error_m = std::max(out.max_position_error_m, ep);
        out.max_orientation_error_rad = std::max(out.max_orientation_error_rad, er);
        out.sum_sq_position_error += ep * ep;
        out.sum_sq_orientation_error += er * er;
        ++out.error_samples;
        out.q.push_back(qv[j]);
        out.target.push_back(tv[j]);
      }
      out.min_singular_value = std::min(out.min_singular_value, smin_m);
      q = qs;
      done = true;
    }
    if (!done) return FailedPrecondition(failure);
    while (wp < np && K[wp] <= k) {
      out.waypoint_sample.push_back(static_cast<int64_t>(out.q.size()) - 1);
      ++wp;
    }
  }
  if (!std::isfinite(out.min_singular_value)) out.min_singular_value = 0;
  return out;
}

}  // namespace democap::robot
