// The synthetic hands in a session with a hand mapping (docs/hand-mapping.md,
// docs/synthetic.md "Beyond reach"): the planner's grips are where the
// virtual hand must go; this turns them into tracked palms, and moves long
// distances in velocity control so that the tracked hand stays within reach.
#include <algorithm>
#include <chrono>

#include "clients/common/grpc_client.h"
#include "clients/synthetic/demonstrator_internal.h"

namespace democap::synthetic::internal {
namespace {

constexpr double kLongMoveM = 0.3;      // a move this long is gross motion
constexpr double kTauS = 0.25;          // velocity mode closes the gap at 1/τ
constexpr double kTopSpeedShare = 0.8;  // of the mapping's top speed, for the path
constexpr double kMaxTrackedSpeedMS = 1.0;
constexpr double kSettledM = 0.002;

double TopSpeed(const democap::v1::HandMapping& m) {
  return m.velocity_gain_per_s() * (m.cap_m() - m.dead_zone_m());
}

}  // namespace

Eigen::Vector3d Run::TrackedPalm(Arm& arm, const Eigen::Vector3d& desired) {
  const democap::v1::HandMapping& m = *mapping_;
  Eigen::Vector3d target = desired;
  ObservedHand o;
  if (live_.Hand(arm.side, &o)) {
    if (o.mode == democap::v1::HAND_CONTROL_MODE_VELOCITY) {
      const Eigen::Vector3d e = desired - o.virtual_palm_m;
      Eigen::Vector3d v = e / kTauS;
      const double v_max = kTopSpeedShare * TopSpeed(m);
      if (v.norm() > v_max) v *= v_max / v.norm();
      target = e.norm() < 0.001
                   ? o.neutral_m
                   : Eigen::Vector3d(o.neutral_m +
                                     v.normalized() *
                                         (m.dead_zone_m() + v.norm() / m.velocity_gain_per_s()));
    } else {
      // Position mode is linear: this frame's pair gives the map exactly.
      target = o.tracked_palm_m + (desired - o.virtual_palm_m) / m.position_scale();
    }
  }
  if (arm.has_tracked) {
    const Eigen::Vector3d step = target - arm.last_tracked;
    const double max_step = kMaxTrackedSpeedMS / o_.rate_hz;
    if (step.norm() > max_step) target = arm.last_tracked + step * (max_step / step.norm());
  }
  arm.last_tracked = target;
  arm.has_tracked = true;
  return target;
}

Status Run::SetMode(const Arm& arm, democap::v1::HandControlMode mode) {
  democap::v1::HandMapping m = *mapping_;
  if (arm.side == democap::v1::HAND_SIDE_LEFT)
    m.set_left_mode(mode);
  else
    m.set_right_mode(mode);
  if (m.SerializeAsString() == mapping_->SerializeAsString()) return Status::Ok();
  democap::v1::SetHandMappingRequest req;
  req.set_session_id(o_.session_id);
  *req.mutable_mapping() = m;
  democap::v1::SetHandMappingResponse resp;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(5));
  if (auto st = sessions_->SetHandMapping(&ctx, req, &resp); !st.ok())
    return Unavailable("SetHandMapping: " + client::DescribeStatus(st));
  mapping_ = resp.mapping();
  if (mode == democap::v1::HAND_CONTROL_MODE_VELOCITY) ++report_.velocity_moves;
  return Status::Ok();
}

bool Run::IsLongMove(const Eigen::Isometry3d& from, const Waypoint& wp) const {
  return mapping_ && (wp.T_world_grip.translation() - from.translation()).norm() > kLongMoveM;
}

double Run::LongMoveDuration(const Eigen::Isometry3d& from, const Waypoint& wp) const {
  // A minimum-jerk path's peak speed is 1.875 × its mean.
  const double d = (wp.T_world_grip.translation() - from.translation()).norm();
  return std::max(wp.duration_s / o_.speed, 1.875 * d / (kTopSpeedShare * TopSpeed(*mapping_)));
}

Status Run::Settle(Arm& arm, const Mate& m, const Waypoint& wp) {
  const auto deadline =
      Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o_.step_timeout_s * 1e3));
  for (;;) {
    ObservedHand o;
    if (live_.Hand(arm.side, &o) && arm.has_warm &&
        (o.virtual_palm_m - arm.warm.T_world_palm.translation()).norm() < kSettledM)
      break;
    if (Clock::now() > deadline)
      return FailedPrecondition("mate " + m.name + ", " + PhaseName(wp.phase) +
                                ": the virtual hand did not settle within " +
                                std::to_string(static_cast<int>(o_.step_timeout_s)) +
                                " s of velocity control; giving up");
    Emit();
    if (!ok_stream_) return Unavailable("StreamHands: the server closed the stream");
  }
  return SetMode(arm, democap::v1::HAND_CONTROL_MODE_UNSPECIFIED);
}

}  // namespace democap::synthetic::internal
