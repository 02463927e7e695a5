#include "clients/synthetic/demonstrator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <thread>

#include "clients/common/grpc_client.h"
#include "clients/synthetic/hand_model.h"
#include "clients/synthetic/minimum_jerk.h"
#include "clients/synthetic/planner.h"
#include "clients/synthetic/tremor.h"
#include "democap/v1/session.grpc.pb.h"
#include "democap/v1/tracker.grpc.pb.h"
#include "democap/v1/viewer.grpc.pb.h"
#include "server/core/transforms.h"

namespace democap::synthetic {
namespace {

using Clock = std::chrono::steady_clock;
using democap::v1::HandSide;

std::string RpcError(const std::string& what, const grpc::Status& s) {
  return what + ": " + client::DescribeStatus(s);
}

// What the Subscribe stream tells: the latest part states and the events.
class LiveState {
 public:
  void OnUpdate(const democap::v1::SceneUpdate& u) {
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& p : u.frame().parts()) parts_[p.instance()] = p;
    contacts_.clear();
    for (const auto& h : u.frame().hands())
      for (const auto& c : h.contacts())
        for (const auto& part : c.parts()) {
          static const char* kFinger[] = {"thumb", "index", "middle", "ring", "pinky", "palm"};
          const int f = c.finger();
          contacts_ += (contacts_.empty() ? "" : ", ") +
                       std::string(f >= 0 && f < 6 ? kFinger[f] : "?") + "-" + part;
        }
    for (const auto& e : u.frame().events()) {
      if (e.kind() == democap::v1::EVENT_KIND_ASSEMBLED) assembled_.insert(e.mate());
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_PROGRESS) {
        inserted_.insert(e.mate());
        advance_[e.mate()] = e.value();
      }
      if (e.kind() == democap::v1::EVENT_KIND_SCREW_DONE)
        screw_done_.insert(e.mate().empty() ? e.part() : e.mate());
      if (e.kind() == democap::v1::EVENT_KIND_REFUSED)
        refused_.push_back(e.detail().empty() ? e.part() + " + " + e.other_part() : e.detail());
    }
    updates_++;
  }
  bool Pose(const std::string& part, Eigen::Isometry3d* out) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = parts_.find(part);
    if (it == parts_.end()) return false;
    *out = core::ToEigen(it->second.pose());
    return true;
  }
  bool HeldBy(const std::string& part, HandSide side) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = parts_.find(part);
    if (it == parts_.end()) return false;
    const auto g = it->second.grasped_by();
    const auto mine = side == democap::v1::HAND_SIDE_LEFT ? democap::v1::GRASP_HOLDER_LEFT
                                                          : democap::v1::GRASP_HOLDER_RIGHT;
    return g == mine || g == democap::v1::GRASP_HOLDER_BOTH;
  }
  // ASSEMBLED seen, or the two parts already one body (a dropped update
  // may have carried the event).
  bool Assembled(const Mate& m) const {
    std::lock_guard<std::mutex> lock(mu_);
    if (assembled_.count(m.name)) return true;
    auto a = parts_.find(m.part_a), b = parts_.find(m.part_b);
    return !m.threaded && a != parts_.end() && b != parts_.end() && !a->second.body().empty() &&
           a->second.body() == b->second.body();
  }
  bool Inserted(const Mate& m) const {
    std::lock_guard<std::mutex> lock(mu_);
    return inserted_.count(m.name) > 0;
  }
  // The other parts of `part`'s rigid body (an assembled sub-assembly).
  std::vector<std::string> BodyMates(const std::string& part) const {
    std::lock_guard<std::mutex> lock(mu_);
    std::vector<std::string> out;
    auto it = parts_.find(part);
    if (it == parts_.end() || it->second.body().empty()) return out;
    for (const auto& [name, state] : parts_)
      if (name != part && state.body() == it->second.body()) out.push_back(name);
    return out;
  }
  double Advance(const Mate& m) const {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = advance_.find(m.name);
    return it == advance_.end() ? 0.0 : it->second;
  }
  bool ScrewDone(const Mate& m) const {
    std::lock_guard<std::mutex> lock(mu_);
    return screw_done_.count(m.name) || screw_done_.count(m.part_b);
  }
  std::string TakeRefusal() {
    std::lock_guard<std::mutex> lock(mu_);
    if (refused_.empty()) return "";
    std::string r = refused_.front();
    refused_.clear();
    return r;
  }
  // The fingers touching parts at the last update, "thumb-cube, palm-cube".
  std::string Contacts() const {
    std::lock_guard<std::mutex> lock(mu_);
    return contacts_.empty() ? "none" : contacts_;
  }
  int64_t updates() const {
    std::lock_guard<std::mutex> lock(mu_);
    return updates_;
  }

 private:
  mutable std::mutex mu_;  // guards everything below
  std::map<std::string, democap::v1::PartState> parts_;
  std::set<std::string> assembled_, screw_done_, inserted_;
  std::map<std::string, double> advance_;  // last SCREW_PROGRESS value per mate
  std::vector<std::string> refused_;
  std::string contacts_;
  int64_t updates_ = 0;
};

struct Arm {
  HandSide side;
  Eigen::Isometry3d grip;  // world
  double opening;
  HandPose warm;
  bool has_warm = false;
  Eigen::Vector3d last_palm = Eigen::Vector3d::Zero();
  Tremor tremor;
  double depth_m = 0.05;  // palm centre above the tips
  // While letting go the palm stays where it is and only the fingers open,
  // as a person's hand does (the pinch solver would otherwise move the palm
  // to keep the tips centred on the grip, dragging the held part with it).
  std::optional<Eigen::Vector3d> fixed_palm;                 // world, while releasing
  Eigen::Vector3d palm_shift = Eigen::Vector3d::Zero();      // fixed_palm - solved palm
  Eigen::Vector3d released_shift = Eigen::Vector3d::Zero();  // the grip's, by the last release
};

class Run {
 public:
  Run(const std::shared_ptr<grpc::Channel>& channel, const DemoOptions& o)
      : channel_(channel), o_(o) {}

  Result<DemoReport> Go() {
    auto sessions = democap::v1::SessionService::NewStub(channel_);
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
      return FailedPrecondition("session " + o_.session_id + " demonstrates '" +
                                session.assembly() + "', not '" + assembly + "'");
    if (session.has_tracker_to_world())
      T_tracker_world_ = core::ToEigen(session.tracker_to_world()).inverse();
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

 private:
  Arm MakeArm(HandSide side, uint64_t salt) {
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
          Eigen::Vector3d::Zero()};
    a.grip.translation() = Home(side);
    return a;
  }
  static Eigen::Vector3d Home(HandSide side) {
    return {side == democap::v1::HAND_SIDE_LEFT ? -0.12 : 0.12, 0.14, 0.12};
  }

  void Log(const std::string& line) {
    if (o_.log) o_.log(line);
  }

  // One tracker sample of every arm at its current grip, on the rate's clock.
  void Emit() {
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

  bool Waited(const Arm& arm, const Mate& m, Wait w) const {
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

  Status Execute(Arm& arm, const Mate& m, const std::vector<Waypoint>& path) {
    for (const auto& wp : path) {
      DEMOCAP_RETURN_IF_ERROR(Step(arm, m, wp));
    }
    return Status::Ok();
  }

  // One waypoint; a release keeps the palm still while the fingers open,
  // and hands the grip on where the fingers ended up.
  Status Step(Arm& arm, const Mate& m, const Waypoint& wp) {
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
    return st;
  }

  Status Move(Arm& arm, const Mate& m, const Waypoint& wp) {
    const Eigen::Isometry3d from = arm.grip;
    const double o0 = arm.opening;
    const int n = std::max(1, static_cast<int>(std::lround(wp.duration_s / o_.speed * o_.rate_hz)));
    for (int i = 1; i <= n; ++i) {
      const double tau = static_cast<double>(i) / n;
      arm.grip = MinimumJerkPose(from, wp.T_world_grip, tau);
      arm.opening = o0 + MinimumJerk(tau) * (wp.opening_m - o0);
      Emit();
      if (!ok_stream_) return Unavailable("StreamHands: the server closed the stream");
    }
    if (wp.wait == Wait::kNone) return Status::Ok();
    const auto deadline =
        Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(o_.step_timeout_s * 1e3));
    auto next_nudge = Clock::now() + std::chrono::seconds(1);
    while (!Waited(arm, m, wp.wait)) {
      // A hand that does not come free opens wider and rises a little, as
      // a person's would: every second, 1 cm wider (to 10 cm) and 3 mm up.
      if (wp.wait == Wait::kReleased && Clock::now() > next_nudge) {
        next_nudge = Clock::now() + std::chrono::seconds(1);
        arm.opening = std::min(arm.opening + 0.01, 0.10);
        arm.grip.translation().y() += 0.003;
        if (arm.fixed_palm) arm.fixed_palm->y() += 0.003;
      }
      if (std::string r = live_.TakeRefusal(); !r.empty())
        return FailedPrecondition("mate " + m.name + ", " + PhaseName(wp.phase) +
                                  ": the server REFUSED the join (" + r + ")");
      if (Clock::now() > deadline) {
        static const char* kWhat[] = {"",           "GRASP of ",
                                      "ASSEMBLED",  "release of ",
                                      "SCREW_DONE", "insertion (SCREW_PROGRESS)"};
        std::string what = kWhat[static_cast<int>(wp.wait)];
        if (wp.wait == Wait::kGrasp || wp.wait == Wait::kReleased) what += m.part_b;
        std::string where;
        if ((wp.wait == Wait::kAssembled || wp.wait == Wait::kInserted) && model_.Part(m.part_a) &&
            model_.Part(m.part_b)) {
          // How far the part is from where the mate wants it.
          const Eigen::Isometry3d err = GoalOfB(m).inverse() * Observed(m.part_b);
          char buf[160];
          std::snprintf(buf, sizeof buf, "; %s is %.1f mm and %.1f deg from its goal, %s",
                        m.part_b.c_str(), 1e3 * err.translation().norm(),
                        Eigen::AngleAxisd(err.rotation()).angle() * 180 / M_PI,
                        live_.HeldBy(m.part_b, arm.side) ? "held" : "not held");
          where = buf;
        }
        if (wp.wait == Wait::kScrewDone && model_.Tool() && model_.Part(m.part_b)) {
          // How the screwdriver sits on the bolt's head.
          const PartGeometry& tool = *model_.Tool();
          const Eigen::Isometry3d T_tool = Observed(tool.name), T_bolt = Observed(m.part_b);
          const Eigen::Vector3d tip = T_tool * tool.tool_tip_m;
          const Eigen::Vector3d drive = T_bolt * model_.Part(m.part_b)->drive_m;
          const double off = std::acos(std::clamp(
              std::abs(T_tool.rotation().col(1).dot(T_bolt.rotation().col(1))), 0.0, 1.0));
          char buf[200];
          std::snprintf(buf, sizeof buf,
                        "; advance %.2f of %.2f mm; the %s's tip is %.1f mm from the head, "
                        "%.1f deg off its axis, %s",
                        1e3 * live_.Advance(m), 1e3 * m.thread_length_m, tool.name.c_str(),
                        1e3 * (tip - drive).norm(), off * 180 / M_PI,
                        live_.HeldBy(tool.name, arm.side) ? "held" : "not held");
          where = buf;
        }
        return FailedPrecondition("mate " + m.name + ", " + PhaseName(wp.phase) + ": no " + what +
                                  " within " + std::to_string(static_cast<int>(o_.step_timeout_s)) +
                                  " s (contacts: " + live_.Contacts() + where + "); giving up");
      }
      Emit();
      if (!ok_stream_) return Unavailable("StreamHands: the server closed the stream");
    }
    return Status::Ok();
  }

  Eigen::Isometry3d Observed(const std::string& part) const {
    Eigen::Isometry3d T = model_.Part(part)->T_world_initial;
    live_.Pose(part, &T);
    return T;
  }

  Eigen::Isometry3d GoalOfB(const Mate& m) const {
    Eigen::Isometry3d goal = Observed(m.part_a) * m.T_a_b;
    if (m.threaded) goal = goal * Eigen::Translation3d(0, m.thread_length_m, 0);
    return goal;
  }

  Arm& ChooseArm(const Eigen::Isometry3d& T_world_b) {
    if (arms_.size() == 1) return arms_[0];
    const double x = T_world_b.translation().x();
    return x < 0 ? arms_[1] : arms_[0];
  }

  // Picks up part_b of `m`: approach, grasp (waits for the GRASP), lift. A
  // part that slips out of the hand before the lift ends (the server
  // RELEASEs it) is picked up again from where it lies, twice at most, as a
  // person would.
  Result<Grip> Pick(Arm& arm, const Mate& m, const MotionParams& p) {
    const PartGeometry& part = *model_.Part(m.part_b);
    for (int attempt = 1;; ++attempt) {
      const Eigen::Isometry3d T_world_b = Observed(m.part_b);
      // Keep the fingers off the rest of its sub-assembly.
      std::vector<Eigen::AlignedBox3d> obstacles;
      for (const auto& other : live_.BodyMates(m.part_b)) {
        const PartGeometry* o = model_.Part(other);
        if (!o) continue;
        const Eigen::Isometry3d T_b_o = T_world_b.inverse() * Observed(other);
        Eigen::AlignedBox3d box;
        for (int k = 0; k < 8; ++k)
          box.extend(T_b_o * Eigen::Vector3d((k & 1) ? o->hi_m.x() : o->lo_m.x(),
                                             (k & 2) ? o->hi_m.y() : o->lo_m.y(),
                                             (k & 4) ? o->hi_m.z() : o->lo_m.z()));
        obstacles.push_back(box);
      }
      const Grip grip = PlanGrip(part, T_world_b, m.threaded, obstacles);
      arm.depth_m = grip.palm_depth_m;
      DEMOCAP_RETURN_IF_ERROR(
          Execute(arm, m, PlanPick(arm.grip, T_world_b * grip.T_part_grip, grip.opening_m, p)));
      // Let the live state catch up with the lift's last sample.
      for (int i = 0; i < static_cast<int>(0.06 * o_.rate_hz); ++i) Emit();
      if (live_.HeldBy(m.part_b, arm.side)) return grip;
      if (attempt == 3)
        return FailedPrecondition("mate " + m.name + ", lift: " + m.part_b +
                                  " slipped out of the hand three times; giving up");
      Log("  " + m.part_b + " slipped out of the hand; picking it up again");
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, PlanRelease(arm.grip, grip.opening_m, p)));
    }
  }

  // A bolt into its hole: down towards the entry pose until the server
  // reports it inserted (its conditions hold within the mate's radius, so it
  // is let go 6 mm above the entry pose, with the fingertips clear of the
  // part it goes into), then let go; the server holds it on the hole axis.
  Status Insert(Arm& arm, const Mate& m, const Eigen::Isometry3d& entry_grip, double opening) {
    Eigen::Isometry3d low = entry_grip;
    low.translation().y() += std::min(0.006, 0.6 * m.radius_m);
    DEMOCAP_RETURN_IF_ERROR(
        Execute(arm, m, {{Phase::kInsert, low, opening, 0.8, Wait::kInserted}}));
    return Execute(arm, m, PlanRelease(arm.grip, opening));
  }

  // Capture framework §II-F, Fig. 17: the screwdriver picked up, turned
  // upright over the inserted bolt with its tip on the head, the bolt driven
  // in ratchet strokes until SCREW_DONE, the screwdriver put back.
  Status DriveWithTool(Arm& arm, const Mate& m, const PartGeometry& tool, const MotionParams& p) {
    Mate use;  // the waits refer to the tool
    use.name = m.name;
    use.part_a = m.part_a;
    use.part_b = tool.name;
    Log("  " + m.part_b + " inserted; driving it with the " + tool.name);
    auto picked = Pick(arm, use, p);
    if (!picked.ok()) return picked.status();
    const Grip grip = *picked;
    const Eigen::Isometry3d T_tool_grip = Observed(tool.name).inverse() * arm.grip;
    // Where the bolt's drive is now, and its axis (tip to head).
    const Eigen::Isometry3d T_world_bolt = Observed(m.part_b);
    const Eigen::Vector3d axis = T_world_bolt.rotation().col(1);
    const Eigen::Vector3d drive = T_world_bolt * model_.Part(m.part_b)->drive_m;
    const Eigen::Isometry3d engaged =
        EngagedToolPose(Observed(tool.name), tool.tool_tip_m, drive, axis, p.tip_gap_m) *
        T_tool_grip;
    DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, PlanCarry(arm.grip, engaged, grip.opening_m, p)));
    DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, {{Phase::kAlign, engaged, grip.opening_m, 0.8}}));
    {
      // Re-aim from what the server shows: the tip where it should be, on
      // the head (the tool may have shifted in the hand when grasped).
      for (int i = 0; i < static_cast<int>(0.1 * o_.rate_hz); ++i) Emit();
      const Eigen::Vector3d tip = Observed(tool.name) * tool.tool_tip_m;
      Eigen::Isometry3d aimed = arm.grip;
      aimed.translation() += drive + p.tip_gap_m * axis - tip;
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, {{Phase::kAlign, aimed, grip.opening_m, 0.3}}));
    }
    Mate screw = m;  // SCREW_DONE is the bolt mate's
    std::vector<Waypoint> strokes =
        PlanDrive(arm.grip, drive, axis, m.pitch_m, m.thread_length_m, grip.opening_m, p);
    if (!strokes.empty()) strokes.back().wait = Wait::kNone;
    DEMOCAP_RETURN_IF_ERROR(Execute(arm, screw, strokes));
    // Closed loop: the tool lags the wrist a little at each reversal, so the
    // planned turns can leave the bolt short; stroke on until SCREW_DONE.
    for (int extra = 1; !live_.ScrewDone(m); ++extra) {
      // Let the last stroke's SCREW_PROGRESS / SCREW_DONE arrive first.
      for (int i = 0; i < static_cast<int>(0.06 * o_.rate_hz); ++i) Emit();
      if (live_.ScrewDone(m)) break;
      if (extra > 16) {
        const Eigen::Vector3d tip_now = Observed(tool.name) * tool.tool_tip_m;
        const Eigen::Vector3d drive_now = Observed(m.part_b) * model_.Part(m.part_b)->drive_m;
        char buf[160];
        std::snprintf(buf, sizeof buf,
                      "advance %.2f of %.2f mm; the %s's tip is %.1f mm from the head, %s",
                      1e3 * live_.Advance(m), 1e3 * m.thread_length_m, tool.name.c_str(),
                      1e3 * (tip_now - drive_now).norm(),
                      live_.HeldBy(tool.name, arm.side) ? "held" : "not held");
        return FailedPrecondition("mate " + m.name + ", turn: " + m.part_b + " not home after " +
                                  std::to_string(extra - 1) + " extra strokes (" + buf +
                                  "); giving up");
      }
      if (extra == 1) Log("  " + m.part_b + " not home yet; more strokes");
      // Back to the stroke's start at the depth reached, then one more stroke
      // about the bolt's axis line.
      const Eigen::Isometry3d zero =
          strokes.size() >= 2 ? strokes[strokes.size() - 2].T_world_grip : arm.grip;
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(p.drive_stroke_deg * M_PI / 180, -axis).toRotationMatrix();
      Eigen::Isometry3d turned = zero;
      turned.linear() = R * zero.rotation();
      turned.translation() = drive + R * (zero.translation() - drive);
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, screw,
                                      {{Phase::kTurnBack, zero, grip.opening_m, 0.3},
                                       {Phase::kTurn, turned, grip.opening_m, 0.35}}));
    }
    if (!live_.Assembled(m)) {
      // ASSEMBLED follows SCREW_DONE in the same tick; wait for it briefly.
      DEMOCAP_RETURN_IF_ERROR(
          Execute(arm, screw, {{Phase::kHold, arm.grip, grip.opening_m, 0.1, Wait::kAssembled}}));
    }
    // Out of the head first, straight up along the axis, as a person pulls
    // a screwdriver out (carried off sideways, its tip would drag the
    // assembly, free again now, along with it).
    {
      Eigen::Isometry3d out = arm.grip;
      out.translation() += 0.03 * axis;
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, {{Phase::kDepart, out, grip.opening_m, 0.5}}));
    }
    // Back where it was found, set down from 4 mm, let go.
    Eigen::Isometry3d back = tool.T_world_initial * (Observed(tool.name).inverse() * arm.grip);
    DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, PlanCarry(arm.grip, back, grip.opening_m, p)));
    back.translation().y() += p.set_down_m;
    DEMOCAP_RETURN_IF_ERROR(Execute(arm, use, {{Phase::kAlign, back, grip.opening_m, 0.8}}));
    return Execute(arm, use, PlanRelease(arm.grip, grip.opening_m, p));
  }

  Status Perform() {
    // Let the server find the hands before the first step.
    for (int i = 0; i < static_cast<int>(0.3 * o_.rate_hz); ++i) Emit();
    const std::set<std::string> skip(o_.skip.begin(), o_.skip.end());
    MotionParams params;
    for (size_t step = 0; step < report_.order.size(); ++step) {
      const Mate& m = *model_.FindMate(report_.order[step]);
      if (skip.count(m.name)) {
        report_.skipped.push_back(m.name + ": skipped on request");
        continue;
      }
      const Eigen::Isometry3d T_world_b = Observed(m.part_b);
      if (NeedsRegrasp(T_world_b, GoalOfB(m))) {
        report_.skipped.push_back(
            m.name + ": " + m.part_b +
            " must be turned over first (a regrasp), which the demonstrator cannot do yet");
        Log("step " + std::to_string(step + 1) + " " + m.name + ": skipped (" + m.part_b +
            " needs a regrasp)");
        continue;
      }
      Arm& arm = ChooseArm(T_world_b);
      Log("step " + std::to_string(step + 1) + "/" + std::to_string(report_.order.size()) + " " +
          m.name + ": " + m.part_b + " onto " + m.part_a +
          (arm.side == democap::v1::HAND_SIDE_LEFT ? " (left hand)" : " (right hand)"));
      auto picked = Pick(arm, m, params);
      if (!picked.ok()) return picked.status();
      const Grip grip = *picked;
      // The grip as it turned out (the part may have slid when grasped).
      Eigen::Isometry3d T_b_grip = Observed(m.part_b).inverse() * arm.grip;
      DEMOCAP_RETURN_IF_ERROR(Execute(
          arm, m, PlanCarry(arm.grip, GoalGrip(GoalOfB(m), T_b_grip), grip.opening_m, params)));
      // Re-aim from what the server shows now, then set it down.
      T_b_grip = Observed(m.part_b).inverse() * arm.grip;
      Eigen::Isometry3d hover = GoalGrip(GoalOfB(m), T_b_grip);
      hover.translation().y() = arm.grip.translation().y();
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, {{Phase::kAlign, hover, grip.opening_m, 0.3}}));
      T_b_grip = Observed(m.part_b).inverse() * arm.grip;
      const PartGeometry* tool = model_.Tool();
      if (m.threaded && tool) {
        DEMOCAP_RETURN_IF_ERROR(Insert(arm, m, GoalGrip(GoalOfB(m), T_b_grip), grip.opening_m));
        DEMOCAP_RETURN_IF_ERROR(DriveWithTool(arm, m, *tool, params));
        report_.assembled.push_back(m.name);
        Log("step " + std::to_string(step + 1) + " " + m.name + ": screwed home, ASSEMBLED");
        continue;
      }
      DEMOCAP_RETURN_IF_ERROR(Execute(
          arm, m, PlanPlace(GoalGrip(GoalOfB(m), T_b_grip), grip.opening_m, m.threaded, params)));
      if (m.threaded) {
        const Eigen::Vector3d axis = Observed(m.part_a).rotation() * m.T_a_b.rotation().col(1);
        DEMOCAP_RETURN_IF_ERROR(Execute(
            arm, m,
            PlanScrew(arm.grip, axis, m.pitch_m, m.thread_length_m, grip.opening_m, params)));
        DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, PlanRelease(arm.grip, grip.opening_m, params)));
      }
      report_.assembled.push_back(m.name);
      Log("step " + std::to_string(step + 1) + " " + m.name + ": ASSEMBLED");
    }
    // No mates (the cube): pick each part up, show it, put it back.
    if (model_.mates.empty())
      for (const auto& part : model_.parts) {
        if (part.tool) continue;
        Mate m;
        m.name = "lift " + part.name;
        m.part_b = part.name;
        const Eigen::Isometry3d T_world_b = Observed(part.name);
        Arm& arm = ChooseArm(T_world_b);
        Log("lift " + part.name);
        const Grip grip = PlanGrip(part, T_world_b, false);
        arm.depth_m = grip.palm_depth_m;
        const Eigen::Isometry3d down = T_world_b * grip.T_part_grip;
        DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, PlanPick(arm.grip, down, grip.opening_m, params)));
        DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, {{Phase::kHold, arm.grip, grip.opening_m, 0.5}}));
        // Set down where it was found, with the grip as it turned out (the
        // part may have slid in the fingers when grasped).
        Eigen::Isometry3d set_down = T_world_b * (Observed(part.name).inverse() * arm.grip);
        set_down.translation().y() += params.set_down_m;
        DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, {{Phase::kAlign, set_down, grip.opening_m, 0.6}}));
        DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, PlanRelease(arm.grip, grip.opening_m, params)));
        report_.lifted.push_back(part.name);
      }
    for (auto& arm : arms_) {
      Eigen::Isometry3d home = Eigen::Isometry3d::Identity();
      home.translation() = Home(arm.side);
      Mate none;
      DEMOCAP_RETURN_IF_ERROR(Execute(arm, none, {{Phase::kDepart, home, 0.04, 0.6}}));
    }
    return Status::Ok();
  }

  std::shared_ptr<grpc::Channel> channel_;
  DemoOptions o_;
  PlanModel model_;
  DemoReport report_;
  LiveState live_;
  std::vector<Arm> arms_;
  Eigen::Isometry3d T_tracker_world_ = Eigen::Isometry3d::Identity();
  std::unique_ptr<grpc::ClientReaderWriter<democap::v1::HandFrame, democap::v1::HandAck>> stream_;
  std::mutex ack_mu_;  // guards report_.rejected and first_rejection while streaming
  Clock::time_point start_;
  uint64_t frame_ = 0;
  bool ok_stream_ = true;
};

}  // namespace

Result<DemoReport> RunDemonstration(const std::shared_ptr<grpc::Channel>& channel,
                                    const DemoOptions& options) {
  if (options.speed <= 0 || options.rate_hz <= 0)
    return InvalidArgument("speed and rate must be positive");
  Run run(channel, options);
  return run.Go();
}

}  // namespace democap::synthetic
