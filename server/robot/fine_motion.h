// Fine motion as the workcell paper does it (§5.1; issue 12 item 5): the key
// locations (TCP poses in the cell frame) joined by straight segments
// (position linear, orientation slerp), timed by a trapezoidal tool speed
// profile along the arc length (rest to rest, limited by the tool's speed
// and acceleration), turned into joint rates by ẋ = Jθ̇ solved by damped
// least squares with joint-limit weighting (Maciejewski & Klein 1988;
// weights after Chan & Dubey 1995), with the pose error fed back so drift
// stays bounded, integrated and sampled at the control cycle. Each key is
// reached exactly at a sample: the time between two keys is rounded up to
// whole cycles (never faster than the profile). docs/robot.md states the
// rules and numbers.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "server/common/status.h"
#include "server/robot/kinematics.h"

namespace democap::robot {

struct FineMotionSettings {
  double cycle_s = 0.004;
  double max_tool_speed_m_s = 0.25;
  double max_tool_accel_m_s2 = 1.0;
  // Rotation counts as arc length times this radius (a tool turning at
  // ω moves a point this far out at r·ω): 0.1 m, so 2.5 rad/s at 0.25 m/s.
  double rotation_radius_m = 0.1;
  // Damped least squares: λ² = (1 − (σ_min/ε)²)·λ_max² when the smallest
  // singular value σ_min of the weighted, scaled Jacobian is below ε, else 0.
  double damping_max = 0.03;    // λ_max (m)
  double singular_band = 0.03;  // ε (m)
  // Tracking tolerance at every sample: above it the motion fails.
  double position_tolerance_m = 1e-4;
  double orientation_tolerance_rad = 0.1 * M_PI / 180;
  // Between waypoints inside the singular band (σ_min < ε), where the
  // damping trades accuracy for bounded joint rates (Maciejewski & Klein),
  // the bound instead; every waypoint (each key) keeps the tolerance above.
  double singular_position_tolerance_m = 1e-3;
  double singular_orientation_tolerance_rad = 1.0 * M_PI / 180;
};

struct JointTrajectory {
  std::vector<Eigen::VectorXd> q;         // one per cycle; q[0] the start configuration
  std::vector<Eigen::Isometry3d> target;  // the TCP set point per sample (cell frame)
  std::vector<int64_t> waypoint_sample;   // per waypoint, the sample that reaches it
  double max_position_error_m = 0;
  double max_orientation_error_rad = 0;
  double sum_sq_position_error = 0;  // over the samples, for an RMS
  double sum_sq_orientation_error = 0;
  int64_t error_samples = 0;
  double min_singular_value = 0;  // σ_min over the motion
};

// Tracks the path from Fk(q_start) through `waypoints` (cell frame; the
// first may equal Fk(q_start)). `where` prefixes errors (e.g. "step 2
// PLAN_STEP_ASSEMBLE"). FailedPrecondition when a sample leaves the joint
// limits (names the joint), a joint rate exceeds its velocity limit or the
// tracking error exceeds the tolerance (names the sample's time in the
// motion, the pose and σ_min: near a singularity). Pure; any thread.
Result<JointTrajectory> TrackToolPath(const RobotKinematics& robot, const Eigen::VectorXd& q_start,
                                      const std::vector<Eigen::Isometry3d>& waypoints,
                                      const FineMotionSettings& settings, const std::string& where);

// One resolved-rate step: the joint increment that moves the TCP by the
// twist `dx` (linear m, angular rad; cell frame) from q by the weighted
// damped least squares above. `sigma_min` gets the smallest singular value.
Eigen::VectorXd DampedLeastSquaresStep(const RobotKinematics& robot, const Eigen::VectorXd& q,
                                       const Eigen::Matrix<double, 6, 1>& dx,
                                       const FineMotionSettings& settings, double* sigma_min);

// The twist (position difference; rotation vector of R_to·R_fromᵀ) from
// `from` to `to`, both cell frame.
Eigen::Matrix<double, 6, 1> PoseError(const Eigen::Isometry3d& from, const Eigen::Isometry3d& to);

// "(x, y, z) m, rpy (r, p, y) deg" for messages.
std::string DescribePose(const Eigen::Isometry3d& T);

}  // namespace democap::robot
