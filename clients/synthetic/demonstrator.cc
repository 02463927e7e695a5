#include "clients/synthetic/demonstrator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <thread>

#include "clients/common/grpc_client.h"
#include "clients/synthetic/demonstrator_internal.h"
#include "clients/synthetic/minimum_jerk.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/core/transforms.h"

namespace democap::synthetic {
namespace internal {
namespace {

using democap::v1::HandSide;

std::string RpcError(const std::string& what, const grpc::Status& s) {
  return what + ": " + client::DescribeStatus(s);
}

}  // namespace

Result<DemoReport> Run::Go() {
  sessions_ = democap::v1::SessionService::NewStub(channel_);
  auto& sessions = sessions_;
  democap::v1::Session session;
  {
    grpc::ClientContext ctx;
    democap::v1::GetSessionRequest req;
    req.set_id(o_.session_id);
    auto st = sessions->GetSession(&ctx, req, &session);
    if (!st.ok()) return Unavailable(RpcError("GetSession " + o_.session_id, st));
  }
  if (session.status() != democap::v1::SESSION_STATUS_LIVE)
    return FailedPrecondition("session " + o_.session_id + " is not live");
  const std::string assembly = o_.assembly.empty() ? session.assembly() : o_.assembly;
  if (assembly != session.assembly())
    return FailedPrecondition("session " + o_.session_id + " demonstrates '" + session.assembly() +
                              "', not '" + assembly + "'");
  if (session.has_tracker_to_world())
    T_tracker_world_ = core::ToEigen(session.tracker_to_world()).inverse();
  if (session.has_hand_mapping()) mapping_ = session.hand_mapping();
  democap::v1::Assembly proto;
  {
    grpc::ClientContext ctx;
    democap::v1::GetAssemblyRequest req;
    req.set_name(assembly);
    auto st = sessions->GetAssembly(&ctx, req, &proto);
    if (!st.ok()) return Unavailable(RpcError("GetAssembly " + assembly, st));
  }
  auto model = FromAssemblyProto(proto);
  if (!model.ok()) return model.status();
  model_ = std::move(model).value();
  OrderRequest oreq;
  oreq.given = o_.order;
  oreq.random = o_.random_order;
  oreq.seed = o_.seed;
  oreq.unchecked = o_.unchecked_order;
  auto order = PlanOrder(model_, oreq);
  if (!order.ok()) return order.status();
  report_.order = *order;

  // Live state.
  auto viewer = democap::v1::ViewerService::NewStub(channel_);
  grpc::ClientContext vctx;
  democap::v1::SubscribeRequest sreq;
  sreq.set_session_id(o_.session_id);
  sreq.set_queue_size(256);
  auto sub = viewer->Subscribe(&vctx, sreq);
  std::thread sub_thread([&] {
    democap::v1::SceneUpdate u;
    while (sub->Read(&u)) live_.OnUpdate(u);
  });
  // Tracker stream.
  auto tracker = democap::v1::TrackerService::NewStub(channel_);
  grpc::ClientContext tctx;
  tctx.AddMetadata("democap-session", o_.session_id);
  stream_ = tracker->StreamHands(&tctx);
  std::thread ack_thread([&] {
    democap::v1::HandAck ack;
    while (stream_->Read(&ack)) {
      if (ack.result() == democap::v1::HandAck::RESULT_REJECTED) {
        std::lock_guard<std::mutex> lock(ack_mu_);
        if (report_.rejected++ == 0) report_.first_rejection = ack.reason();
      }
    }
  });

  const bool right = o_.hands != HandChoice::kLeft, left = o_.hands != HandChoice::kRight;
  if (right) arms_.push_back(MakeArm(democap::v1::HAND_SIDE_RIGHT, 1));
  if (left) arms_.push_back(MakeArm(democap::v1::HAND_SIDE_LEFT, 2));
  start_ = Clock::now();
  Status result = Perform();
  // Hands away, then close the stream: the server removes them.
  for (int i = 0; i < static_cast<int>(0.2 * o_.rate_hz) && ok_stream_; ++i) Emit();
  stream_->WritesDone();
  ack_thread.join();
  grpc::Status st = stream_->Finish();
  vctx.TryCancel();
  sub_thread.join();
  if (!result.ok()) return result;
  if (!st.ok()) return Unavailable(RpcError("StreamHands", st));
  return report_;
}

Arm Run::MakeArm(HandSide side, uint64_t salt) {
  Arm a{side,
        Eigen::Isometry3d::Identity(),
        0.04,
        {},
        false,
        Eigen::Vector3d::Zero(),
        Tremor(o_.tremor_m, o_.seed * 7919 + salt),
        0.05,
        std::nullopt,
        Eigen::Vector3d::Zero(),
        Eigen::Vector3d::Zero(),
        false,
        Eigen::Vector3d::Zero()};
  a.grip.translation() = Home(side);
  return a;
}

Eigen::Vector3d Run::Home(HandSide side) {
  return {side == democap::v1::HAND_SIDE_LEFT ? -0.12 : 0.12, 0.14, 0.12};
}

void Run::Log(const std::string& line) {
  if (o_.log) o_.log(line);
}

void Run::Emit() {
  const auto due =
      start_ + std::chrono::microseconds(static_cast<int64_t>(1e6 * frame_ / o_.rate_hz));
  std::this_thread::sleep_until(due);
  const double t_s = frame_ / o_.rate_hz;
  democap::v1::HandFrame f;
  f.set_session_id(o_.session_id);
  f.set_sequence(frame_);
  f.set_capture_time_us(static_cast<int64_t>(t_s * 1e6));
  for (auto& arm : arms_) {
    PinchSolution s = SolvePinch(arm.side, arm.grip, arm.opening,
                                 arm.has_warm ? &arm.warm : nullptr, arm.depth_m);
    if (arm.fixed_palm) {
      arm.palm_shift = *arm.fixed_palm - s.pose.T_world_palm.translation();
      s.pose.T_world_palm.translation() = *arm.fixed_palm;
    }
    arm.warm = s.pose;
    arm.has_warm = true;
    HandPose p = s.pose;
    for (int d = 0; d < 2 && arm.release_flatten > 0; ++d)
      for (double& a : p.digits[d].flex) a *= 1 - arm.release_flatten;
    if (mapping_) p.T_world_palm.translation() = TrackedPalm(arm, p.T_world_palm.translation());
    p.T_world_palm = T_tracker_world_ * p.T_world_palm;
    p.T_world_palm.translation() += arm.tremor.Offset(t_s);
    democap::v1::Hand h = BuildHand(arm.side, p);
    const Eigen::Vector3d palm = p.T_world_palm.translation();
    const Eigen::Vector3d v = frame_ == 0 ? Eigen::Vector3d::Zero()
                                          : Eigen::Vector3d((palm - arm.last_palm) * o_.rate_hz);
    arm.last_palm = palm;
    h.mutable_palm_velocity_m_s()->set_x(v.x());
    h.mutable_palm_velocity_m_s()->set_y(v.y());
    h.mutable_palm_velocity_m_s()->set_z(v.z());
    h.set_tracker_hand_id(arm.side);
    h.set_time_visible_s(t_s);
    *f.add_hands() = std::move(h);
  }
  ++frame_;
  report_.samples = frame_;
  if (!stream_->Write(f)) ok_stream_ = false;
}

bool Run::Waited(const Arm& arm, const Mate& m, Wait w) const {
  switch (w) {
    case Wait::kNone:
      return true;
    case Wait::kGrasp:
      return live_.HeldBy(m.part_b, arm.side);
    case Wait::kReleased:
      return !live_.HeldBy(m.part_b, arm.side);
    case Wait::kAssembled:
      return live_.Assembled(m);
    case Wait::kScrewDone:
      return live_.ScrewDone(m);
    case Wait::kInserted:
      return live_.Inserted(m);
  }
  return true;
}

Status Run::Execute(Arm& arm, const Mate& m, const std::vector<Waypoint>& path) {
  for (const auto& wp : path) {
    DEMOCAP_RETURN_IF_ERROR(Step(arm, m, wp));
  }
  return Status::Ok();
}

Status Run::Step(Arm& arm, const Mate& m, const Waypoint& wp) {
  if (wp.phase == Phase::kDepart && arm.released_shift != Eigen::Vector3d::Zero()) {
    // The departure planned from the grip before letting go, moved with it.
    Waypoint shifted = wp;
    shifted.T_world_grip.translation() += arm.released_shift;
    arm.released_shift.setZero();
    return Move(arm, m, shifted);
  }
  arm.released_shift.setZero();
  if (wp.phase != Phase::kRelease || !arm.has_warm) return Move(arm, m, wp);
  arm.fixed_palm = arm.warm.T_world_palm.translation();
  Status st = Move(arm, m, wp);
  arm.grip.translation() += arm.palm_shift;
  arm.released_shift = arm.palm_shift;
  arm.fixed_palm.reset();
  arm.palm_shift.setZero();
  arm.release_flatten = 0;
  return st;
}

Status Run::Move(Arm& arm, const Mate& m, const Waypoint& wp) {
  const Eigen::Isometry3d from = arm.grip;
  const double o0 = arm.opening;
  const bool long_move = IsLongMove(from, wp);
  if (long_move) DEMOCAP_RETURN_IF_ERROR(SetMode(arm, democap::v1::HAND_CONTROL_MODE_VELOCITY));
  const double duration_s = long_move ? LongMoveDuration(from, wp) : wp.duration_s / o_.speed;
  const int n = std::max(1, static_cast<int>(std::lround(duration_s * o_.rate_hz)));
  for (int i = 1; i <= n; ++i) {
    const double tau = static_cast<double>(i) / n;
    arm.grip = MinimumJerkPose(from, wp.T_world_grip, tau);
    arm.opening = o0 + MinimumJerk(tau) * (wp.opening_m - o0);
    Emit();
    if (!ok_stream_) return Unavailable("StreamHands: the server closed the stream");
  }
  if (long_move) DEMOCAP_RETURN_IF_ERROR(Settle(arm, m, wp));
  if (wp.wait == Wait::kNone) return Status::Ok();
  const auto deadline =
      Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o_.step_timeout_s * 1e3));
  auto next_nudge = Clock::now() + std::chrono::seconds(1);
  int next_nudge_count = 0;
  while (!Waited(arm, m, wp.wait)) {
    // A hand that does not come free opens wider and rises a little, as
    // a person's would: every second, 1 cm wider (to 10 cm) and 3 mm up;
    // after the first second the thumb and index straighten, flat in 4 s.
    if (wp.wait == Wait::kReleased && next_nudge_count > 0)
      arm.release_flatten = std::min(arm.release_flatten + 0.25 / o_.rate_hz, 1.0);
    if (wp.wait == Wait::kReleased && Clock::now() > next_nudge) {
      next_nudge = Clock::now() + std::chrono::seconds(1);
      ++next_nudge_count;
      arm.opening = std::min(arm.opening + 0.01, 0.10);
      arm.grip.translation().y() += 0.003;
      if (arm.fixed_palm) arm.fixed_palm->y() += 0.003;
    }
    if (std::string r = live_.TakeRefusal(); !r.empty())
      return FailedPrecondition("mate " + m.name + ", " + PhaseName(wp.phase) +
                                ": the server REFUSED the join (" + r + ")");
    if (Clock::now() > deadline) {
      static const char* kWhat[] = {
          "", "GRASP of ", "ASSEMBLED", "release of ", "SCREW_DONE", "insertion (SCREW_PROGRESS)"};
      std::string what = kWhat[static_cast<int>(wp.wait)];
      if (wp.wait == Wait::kGrasp || wp.wait == Wait::kReleased) what += m.part_b;
      return FailedPrecondition("mate " + m.name + ", " + PhaseName(wp.phase) + ": no " + what +
                                " within " + std::to_string(static_cast<int>(o_.step_timeout_s)) +
                                " s (contacts: " + live_.Contacts() + StuckDetail(arm, m, wp.wait) +
                                "); giving up");
    }
    Emit();
    if (!ok_stream_) return Unavailable("StreamHands: the server closed the stream");
  }
  return Status::Ok();
}

std::string Run::StuckDetail(const Arm& arm, const Mate& m, Wait wait) const {
  if ((wait == Wait::kAssembled || wait == Wait::kInserted) && model_.Part(m.part_a) &&
      model_.Part(m.part_b)) {
    const Eigen::Isometry3d err = GoalOfB(m).inverse() * Observed(m.part_b);
    char buf[160];
    std::snprintf(buf, sizeof buf, "; %s is %.1f mm and %.1f deg from its goal, %s",
                  m.part_b.c_str(), 1e3 * err.translation().norm(),
                  Eigen::AngleAxisd(err.rotation()).angle() * 180 / M_PI,
                  live_.HeldBy(m.part_b, arm.side) ? "held" : "not held");
    return buf;
  }
  if (wait == Wait::kScrewDone && model_.Tool() && model_.Part(m.part_b))
    return "; " + ToolOnHead(arm, m, *model_.Tool());
  return "";
}

std::string Run::ToolOnHead(const Arm& arm, const Mate& m, const PartGeometry& tool) const {
  const Eigen::Isometry3d T_tool = Observed(tool.name), T_bolt = Observed(m.part_b);
  const Eigen::Vector3d tip = T_tool * tool.tool_tip_m;
  const Eigen::Vector3d drive = T_bolt * model_.Part(m.part_b)->drive_m;
  const double off = std::acos(
      std::clamp(std::abs(T_tool.rotation().col(1).dot(T_bolt.rotation().col(1))), 0.0, 1.0));
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "advance %.2f of %.2f mm; the %s's tip is %.1f mm from the head, %.1f deg off "
                "its axis, %s",
                1e3 * live_.Advance(m), 1e3 * m.thread_length_m, tool.name.c_str(),
                1e3 * (tip - drive).norm(), off * 180 / M_PI,
                live_.HeldBy(tool.name, arm.side) ? "held" : "not held");
  return buf;
}

Eigen::Isometry3d Run::Observed(const std::string& part) const {
  Eigen::Isometry3d T = model_.Part(part)->T_world_initial;
  live_.Pose(part, &T);
  return T;
}

Eigen::Isometry3d Run::GoalOfB(const Mate& m) const {
  Eigen::Isometry3d goal = Observed(m.part_a) * m.T_a_b;
  if (m.threaded) goal = goal * Eigen::Translation3d(0, m.thread_length_m, 0);
  return goal;
}

// Both hands: the left takes a part lying left of x = -kMidlineM, the right
// any other. A part on the midline (the airplane's body_upper, the
// cassette's lock_left: kit x = 0) rests either side of it as the server
// settles it (lock_left went to the left hand under `x < 0`), so the band
// keeps its hand the same in every capture.
Arm& Run::ChooseArm(const Eigen::Isometry3d& T_world_b) {
  constexpr double kMidlineM = 0.01;
  if (arms_.size() == 1) return arms_[0];
  const double x = T_world_b.translation().x();
  return x < -kMidlineM ? arms_[1] : arms_[0];
}

}  // namespace internal

Result<DemoReport> RunDemonstration(const std::shared_ptr<grpc::Channel>& channel,
                                    const DemoOptions& options) {
  if (options.speed <= 0 || options.rate_hz <= 0)
    return InvalidArgument("speed and rate must be positive");
  internal::Run run(channel, options);
  return run.Go();
}

}  // namespace democap::synthetic
