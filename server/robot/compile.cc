#include "server/robot/compile.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <set>
#include <sstream>

#include "server/analysis/assembly_plan.h"
#include "server/robot/fine_motion.h"
#include "server/robot/gripper.h"
#include "server/robot/gross_motion.h"
#include "server/robot/gross_scene.h"
#include "server/robot/robot_choice.h"
#include "server/robot/screwing.h"

namespace democap::robot {
namespace {

namespace v1 = democap::v1;
using analysis::FromTransform4x4;
constexpr double kTickS = 0.02;  // scene.proto: Frame.time_us = tick · 20 000

// A TCP set point of a fine motion and what it is, for messages.
struct Target {
  Eigen::Isometry3d T_cell_tcp;
  int key = -1;  // index in FineMotion.keys; -1 for a via point
  std::string what;
};

// T without its twist about the line through c along the unit axis a: the
// rotation about a of T's orientation relative to R_ref (swing-twist
// split), undone about that line. After a spindle's screwing the
// demonstration's turning with the bolt is the spindle's, not the arm's;
// the callers undo it about each set point's own position (c = T's), so
// that only the orientation changes: about a line through the screw's
// start, set points far from it (a screwdriver carried back to its place)
// swung up to 0.25 m out of the demonstrated path and out of reach.
Eigen::Isometry3d RemoveTwist(const Eigen::Isometry3d& T, const Eigen::Matrix3d& R_ref,
                              const Eigen::Vector3d& c, const Eigen::Vector3d& a) {
  const Eigen::Quaterniond rel(T.linear() * R_ref.transpose());
  const double proj = rel.vec().dot(a);
  const double twist = 2 * std::atan2(proj, rel.w());
  const Eigen::Isometry3d undo =
      Eigen::Translation3d(c) * Eigen::AngleAxisd(-twist, a) * Eigen::Translation3d(-c);
  return undo * T;
}

class ProgramBuilder {
 public:
  ProgramBuilder(const WorkcellModel& cell, const PartPoseAt& part_pose,
                 const v1::CompileOptions& options, GrossPlanner* planner,
                 v1::RobotProgram* program)
      : cell_(cell), part_pose_(part_pose), program_(program), planner_(planner) {
    const auto pick = [](double o, double c, double d) { return o > 0 ? o : c > 0 ? c : d; };
    fine_.cycle_s = pick(options.control_cycle_s(), cell.spec.control_cycle_s(), 0.004);
    cell_speed_ = pick(options.max_tool_speed_m_s(), cell.spec.max_tool_speed_m_s(), 0.25);
    cell_accel_ = pick(options.max_tool_accel_m_s2(), cell.spec.max_tool_accel_m_s2(), 1.0);
    override_speed_ = options.max_tool_speed_m_s() > 0;
    override_accel_ = options.max_tool_accel_m_s2() > 0;
    if (options.damping() > 0) fine_.damping_max = options.damping();
    for (const RobotKinematics& r : cell.robots) {
      v1::RobotTrack* t = program->add_robots();
      t->set_robot(r.name());
      for (const std::string& j : r.joint_names()) t->add_joint_names(j);
      q_.push_back({r.home()});
      held_.emplace_back();
    }
  }

  double cycle() const { return fine_.cycle_s; }

  Status Step(const v1::PlanStepRecord& step) {
    r_ = Choose(step);
    if (active_ >= 0 && active_ != r_) DEMOCAP_RETURN_IF_ERROR(Handover(step));
    active_ = r_;
    const v1::RobotSpec& spec = cell_.spec.robots(r_);
    fine_.max_tool_speed_m_s =
        !override_speed_ && spec.max_tool_speed_m_s() > 0 ? spec.max_tool_speed_m_s() : cell_speed_;
    fine_.max_tool_accel_m_s2 = !override_accel_ && spec.max_tool_accel_m_s2() > 0
                                    ? spec.max_tool_accel_m_s2()
                                    : cell_accel_;
    std::ostringstream w;
    w << "step " << step.index() << " (mate " << step.mate() << ")";
    where_ = w.str();
    if (step.fine_size() != 4) {
      return InvalidArgument(where_ + ": fine: 4 fine motions expected, got " +
                             std::to_string(step.fine_size()));
    }
    Result<GripperGrasp> g = GraspToGripper(step.grasp(), spec.gripper(), step.index());
    if (!g.ok()) return g.status();
    T_palm_tcp_ = g->T_palm_tcp;
    twist_axis_.reset();  // a screw's twist removal ends with its step

    // Grasp A: approach point through the keys to the grasp; close.
    DEMOCAP_RETURN_IF_ERROR(Fine(step, 0, &step.approach_a(), nullptr, v1::SEGMENT_KIND_APPROACH));
    Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_CLOSE, step.moving_part(), g->width_m);
    DEMOCAP_RETURN_IF_ERROR(Hold(step));
    DEMOCAP_RETURN_IF_ERROR(Fine(step, 1, nullptr, &step.depart_a(), v1::SEGMENT_KIND_DEPART));
    // Assemble: up to the screwing, the screwing, the rest; open.
    const v1::ScrewOperation* screw = step.screws_size() > 0 ? &step.screws(0) : nullptr;
    if (!screw) {
      DEMOCAP_RETURN_IF_ERROR(Fine(step, 2, &step.approach_b(), nullptr, v1::SEGMENT_KIND_FINE));
    } else {
      const double t0 = screw->start_tick() * kTickS, t1 = screw->end_tick() * kTickS;
      DEMOCAP_RETURN_IF_ERROR(
          Fine(step, 2, &step.approach_b(), nullptr, v1::SEGMENT_KIND_FINE, -1e300, t0));
      DEMOCAP_RETURN_IF_ERROR(Screw(step, *screw, spec.gripper()));
      DEMOCAP_RETURN_IF_ERROR(
          Fine(step, 2, nullptr, nullptr, v1::SEGMENT_KIND_FINE, t1 + 1e-9, 1e300));
    }
    Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_OPEN, step.moving_part(),
             spec.gripper().stroke_m());
    held_[r_].clear();
    DEMOCAP_RETURN_IF_ERROR(
        Fine(step, 3, nullptr, &step.depart_assembly(), v1::SEGMENT_KIND_DEPART));
    last_tick_ = std::max(last_tick_, step.depart_assembly().tick());
    return Status::Ok();
  }

  // Every robot back home.
  Status Finish() {
    for (size_t r = 0; r < cell_.robots.size(); ++r) {
      r_ = static_cast<int>(r);
      where_ = "return home of robot " + robot().name();
      DEMOCAP_RETURN_IF_ERROR(
          Gross(cell_.robots[r].home(), -1, v1::PLAN_STEP_UNSPECIFIED, last_tick_));
    }
    for (size_t r = 0; r < cell_.robots.size(); ++r) {
      v1::RobotTrack* t = program_->mutable_robots(r);
      const auto& q = q_[r];
      for (size_t k = 0; k < q.size(); ++k) {
        v1::TrajectorySample* s = t->add_samples();
        s->set_t_s(k * cycle());
        for (int j = 0; j < q[k].size(); ++j) {
          s->add_position(q[k][j]);
          s->add_velocity(k == 0 ? 0.0 : (q[k][j] - q[k - 1][j]) / cycle());
        }
      }
      r_ = static_cast<int>(r);
      if (!t->segments().empty()) t->mutable_segments(0)->set_first_sample(0);  // home
      if (t->segments().empty())
        Segment(v1::SEGMENT_KIND_WAIT, -1, v1::PLAN_STEP_UNSPECIFIED, "home");
    }
    auto* tr = program_->mutable_tracking();
    tr->set_max_position_error_m(max_pos_);
    tr->set_max_orientation_error_deg(max_rot_ * 180 / M_PI);
    if (n_err_ > 0) {
      tr->set_rms_position_error_m(std::sqrt(sum_pos_ / n_err_));
      tr->set_rms_orientation_error_deg(std::sqrt(sum_rot_ / n_err_) * 180 / M_PI);
    }
    program_->set_control_cycle_s(cycle());
    program_->set_duration_s((q_[0].size() - 1) * cycle());
    return Status::Ok();
  }

 private:
  const RobotKinematics& robot() const { return cell_.robots[r_]; }
  const Eigen::VectorXd& current() const { return q_[r_].back(); }
  int64_t last_sample() const { return static_cast<int64_t>(q_[r_].size()) - 1; }

  Result<Eigen::Isometry3d> World(const std::string& part, int64_t tick, const std::string& what) {
    Result<Eigen::Isometry3d> T = part_pose_(part, tick);
    if (!T.ok()) {
      return Status(T.status().code(), where_ + " " + what + ": pose of part " + part +
                                           " at tick " + std::to_string(tick) + ": " +
                                           T.status().message());
    }
    return cell_.T_cell_fixture * *T;
  }

  Result<Target> Via(const v1::ViaPoint& via, const std::string& what) {
    Result<Eigen::Isometry3d> T = World(via.reference_part(), via.reference_tick(), what);
    if (!T.ok()) return T.status();
    return Target{*T * FromTransform4x4(via.t_part_palm()) * T_palm_tcp_, -1, what};
  }

  // Appends samples (the first equals the current configuration) with a
  // segment; other robots hold still meanwhile (WAIT).
  v1::ProgramSegment* Append(const std::vector<Eigen::VectorXd>& samples, v1::SegmentKind kind,
                             int step, v1::PlanStep plan_step, const std::string& note) {
    const int64_t first = last_sample() + 1;
    for (size_t k = 1; k < samples.size(); ++k) q_[r_].push_back(samples[k]);
    const int64_t n = static_cast<int64_t>(samples.size()) - 1;
    for (size_t o = 0; o < q_.size(); ++o) {
      if (static_cast<int>(o) == r_ || n == 0) continue;
      const int keep = r_;
      r_ = static_cast<int>(o);
      for (int64_t k = 0; k < n; ++k) q_[o].push_back(q_[o].back());
      v1::ProgramSegment* s = Segment(v1::SEGMENT_KIND_WAIT, step, plan_step, "waits");
      s->set_first_sample(first);
      r_ = keep;
    }
    v1::ProgramSegment* s = Segment(kind, step, plan_step, note);
    s->set_first_sample(n == 0 ? last_sample() : first);
    s->set_last_sample(last_sample());
    return s;
  }

  v1::ProgramSegment* Segment(v1::SegmentKind kind, int step, v1::PlanStep plan_step,
                              const std::string& note) {
    v1::ProgramSegment* s = program_->mutable_robots(r_)->add_segments();
    s->set_kind(kind);
    s->set_step(step);
    s->set_plan_step(plan_step);
    s->set_first_sample(last_sample());
    s->set_last_sample(last_sample());
    s->set_collision_checked(kind != v1::SEGMENT_KIND_GROSS);
    s->set_note(note);
    s->set_fine_motion(-1);
    return s;
  }

  void Instruct(const v1::PlanStepRecord& step, v1::InstructionKind kind, const std::string& part,
                double width) {
    v1::Instruction* in = program_->mutable_robots(r_)->add_instructions();
    in->set_kind(kind);
    in->set_sample(last_sample());
    in->set_t_s(last_sample() * cycle());
    in->set_step(step.index());
    in->set_part(part);
    in->set_width_m(width);
  }

  // Of the robots that may do the step, the first whose IK reaches its
  // approach and departure points (the first when none does: its error).
  int Choose(const v1::PlanStepRecord& step) {
    const std::vector<int> c = RobotsFor(cell_, step.hand());
    if (c.size() == 1) return c[0];
    for (int r : c) {
      auto g = GraspToGripper(step.grasp(), cell_.spec.robots(r).gripper(), step.index());
      if (!g.ok()) continue;
      bool all = true;
      for (const v1::ViaPoint* v :
           {&step.approach_a(), &step.depart_a(), &step.approach_b(), &step.depart_assembly()}) {
        Result<Eigen::Isometry3d> T = part_pose_(v->reference_part(), v->reference_tick());
        IkOptions io;
        io.time_budget_s = 0.02;
        all =
            all && T.ok() &&
            cell_.robots[r]
                .Ik(cell_.T_cell_fixture * *T * FromTransform4x4(v->t_part_palm()) * g->T_palm_tcp,
                    q_[r].back(), io)
                .ok();
      }
      if (all) return r;
    }
    return c[0];
  }

  // Two robots take turns (a wait point): the one that worked goes home,
  // collision-free with the next one as an obstacle, then both tracks
  // carry a SYNC of the same id at the same sample; the next one starts
  // after it while the other holds at home (an obstacle to its planning,
  // and its fine motions are checked against it).
  Status Handover(const v1::PlanStepRecord& step) {
    const int next = r_;
    r_ = active_;
    where_ = "step " + std::to_string(step.index()) + " (mate " + step.mate() + "): robot " +
             robot().name() + " clearing for robot " + cell_.robots[next].name();
    DEMOCAP_RETURN_IF_ERROR(
        Gross(robot().home(), step.index(), v1::PLAN_STEP_UNSPECIFIED, last_tick_));
    ++sync_id_;
    for (size_t o = 0; o < cell_.robots.size(); ++o) {
      v1::Instruction* in = program_->mutable_robots(o)->add_instructions();
      in->set_kind(v1::INSTRUCTION_KIND_SYNC);
      in->set_sample(last_sample());
      in->set_t_s(last_sample() * cycle());
      in->set_step(step.index());
      in->set_sync_id(sync_id_);
    }
    r_ = next;
    return Status::Ok();
  }

  // Fine motion and screwing while the other robots hold still: none of
  // robot r_'s samples may touch them.
  Status ClearOfOthers(const std::vector<Eigen::VectorXd>& samples, const std::string& name) {
    if (cell_.robots.size() < 2) return Status::Ok();
    GrossMoment now;
    for (const auto& q : q_) now.q.push_back(q.back());
    now.held = held_;
    std::string what;
    const int64_t k = planner_->FirstRobotContact(r_, samples, now, &what);
    if (k < 0) return Status::Ok();
    return FailedPrecondition(name + ": robot " + robot().name() + " at sample " +
                              std::to_string(last_sample() + k) + ": " + what +
                              " (the other robot holds still meanwhile)");
  }

  // The gripper closed on the step's moving part: it and its sub-assembly
  // move with the TCP (as stored at the grasp tick) until the open.
  Status Hold(const v1::PlanStepRecord& step) {
    std::vector<std::string> parts(step.moving_parts().begin(), step.moving_parts().end());
    if (parts.empty()) parts.push_back(step.moving_part());
    const Eigen::Isometry3d T_tcp_cell = robot().Fk(current()).inverse();
    held_[r_].clear();
    for (const std::string& p : parts) {
      Result<Eigen::Isometry3d> T = World(p, step.grasp().tick(), "grasp");
      if (!T.ok()) return T.status();
      held_[r_].push_back({p, T_tcp_cell * *T});
    }
    return Status::Ok();
  }

  // A collision-free move of robot r_ onto `goal` (gross_scene.h), parts as
  // stored at `tick`, the other robots holding where they are.
  Status Gross(const Eigen::VectorXd& goal, int step, v1::PlanStep plan_step, int64_t tick) {
    GrossMotionSettings gs;
    gs.cycle_s = cycle();
    gs.max_tool_speed_m_s = fine_.max_tool_speed_m_s > 0 ? fine_.max_tool_speed_m_s : cell_speed_;
    gs.max_tool_accel_m_s2 =
        fine_.max_tool_accel_m_s2 > 0 ? fine_.max_tool_accel_m_s2 : cell_accel_;
    GrossMoment now;
    now.tick = tick;
    for (const auto& q : q_) now.q.push_back(q.back());
    now.held = held_;
    std::string note;
    Result<std::vector<Eigen::VectorXd>> m = planner_->Move(r_, current(), goal, gs, now, &note);
    if (!m.ok()) {
      return Status(m.status().code(), where_ +
                                           (plan_step == v1::PLAN_STEP_UNSPECIFIED
                                                ? std::string()
                                                : " " + v1::PlanStep_Name(plan_step)) +
                                           ": " + m.status().message());
    }
    Append(*m, v1::SEGMENT_KIND_GROSS, step, plan_step, note)->set_collision_checked(true);
    return Status::Ok();
  }

  // Fine motion `fi` of the step: [via before] + its keys with t_s in
  // [t_lo, t_hi) + [via after], reached by IK first (a gross move onto the
  // first target when the robot is not there), then tracked.
  Status Fine(const v1::PlanStepRecord& step, int fi, const v1::ViaPoint* before,
              const v1::ViaPoint* after, v1::SegmentKind kind, double t_lo = -1e300,
              double t_hi = 1e300) {
    const v1::FineMotion& fm = step.fine(fi);
    const std::string name = where_ + " " + v1::PlanStep_Name(fm.step());
    std::vector<Target> targets;
    if (before) {
      Result<Target> t = Via(*before, "approach point");
      if (!t.ok()) return t.status();
      targets.push_back(*t);
      if (fi == 2 && step.screws_size() > 0) DEMOCAP_RETURN_IF_ERROR(BackOut(step, &targets));
    }
    for (int k = 0; k < fm.keys_size(); ++k) {
      const v1::KeyLocation& key = fm.keys(k);
      if (key.t_s() < t_lo || key.t_s() >= t_hi) continue;
      const int64_t tick =
          fm.reference_fixed() ? fm.reference_tick() : std::llround(key.t_s() / kTickS);
      Result<Eigen::Isometry3d> T = World(fm.reference_part(), tick, "key " + std::to_string(k));
      if (!T.ok()) return T.status();
      Eigen::Isometry3d tcp = *T * FromTransform4x4(key.t_ref_palm()) * T_palm_tcp_;
      if (twist_axis_) tcp = RemoveTwist(tcp, twist_R_, tcp.translation(), *twist_axis_);
      targets.push_back(
          {tcp, k, "key " + std::to_string(k) + " of " + std::to_string(fm.keys_size())});
    }
    if (after) {
      Result<Target> t = Via(*after, "departure point");
      if (!t.ok()) return t.status();
      if (twist_axis_)
        t->T_cell_tcp =
            RemoveTwist(t->T_cell_tcp, twist_R_, t->T_cell_tcp.translation(), *twist_axis_);
      targets.push_back(*t);
    }
    // Reachability of every target, each seeded from the one before.
    Eigen::VectorXd seed = current();
    Eigen::VectorXd first_q;
    for (size_t i = 0; i < targets.size(); ++i) {
      IkOptions io;
      io.time_budget_s = 0.02;
      Result<Eigen::VectorXd> q = robot().Ik(targets[i].T_cell_tcp, seed, io);
      if (!q.ok()) {
        return FailedPrecondition(name + " " + targets[i].what + ": TCP pose " +
                                  DescribePose(targets[i].T_cell_tcp) +
                                  " (cell) is out of reach: " + q.status().message() +
                                  " (how far outside the reachable set)");
      }
      seed = *q;
      if (i == 0) first_q = *q;
    }
    if (targets.empty()) return Status::Ok();
    const double gap = PoseError(robot().Fk(current()), targets[0].T_cell_tcp).head<3>().norm();
    if (before && gap > 1e-6) {
      DEMOCAP_RETURN_IF_ERROR(Gross(
          first_q, step.index(), fi == 0 ? v1::PLAN_STEP_APPROACH_A : v1::PLAN_STEP_APPROACH_A_TO_B,
          before->tick()));
    }
    std::vector<Eigen::Isometry3d> way;
    for (const Target& t : targets) way.push_back(t.T_cell_tcp);
    Result<JointTrajectory> tr = TrackToolPath(robot(), current(), way, fine_, name);
    if (!tr.ok()) return tr.status();
    DEMOCAP_RETURN_IF_ERROR(ClearOfOthers(tr->q, name));
    Accumulate(*tr);
    v1::ProgramSegment* s = Append(tr->q, kind, step.index(), fm.step(), "");
    s->set_fine_motion(fi);
    const int64_t base = s->first_sample() - 1;
    std::vector<int64_t> key_sample(fm.keys_size(), -1);
    for (size_t i = 0; i < targets.size(); ++i) {
      if (targets[i].key >= 0) key_sample[targets[i].key] = base + tr->waypoint_sample[i];
    }
    for (int64_t k : key_sample) s->add_key_samples(k);
    return Status::Ok();
  }

  // A threaded mate's approach point can lie with the part already in its
  // hole (the plan's approach point comes after the turning when the hand
  // turned it close to the mate). The gross move then ends short of it, on
  // the screw axis backed out by the screw's advance + 2 cm, and the fine
  // motion goes in along the axis (not collision-checked, as fine motion).
  Status BackOut(const v1::PlanStepRecord& step, std::vector<Target>* targets) {
    const v1::ScrewOperation& screw = step.screws(0);
    Result<Eigen::Isometry3d> T_a = World(step.part_a(), screw.start_tick(), "screw axis");
    if (!T_a.ok()) return T_a.status();
    const Eigen::Vector3d axis =
        (T_a->linear() * Eigen::Vector3d(screw.axis_x(), screw.axis_y(), screw.axis_z()))
            .normalized();
    Target pre = targets->front();
    const double d = std::abs(screw.advance_m()) + 0.02;
    pre.T_cell_tcp.translation() -= d * axis;
    pre.what = "approach point backed out " + std::to_string(std::lround(d * 1e3)) +
               " mm along the screw axis";
    targets->insert(targets->begin(), pre);
    return Status::Ok();
  }

  Status Screw(const v1::PlanStepRecord& step, const v1::ScrewOperation& screw,
               const v1::GripperSpec& gripper) {
    Result<Eigen::Isometry3d> T_a = World(step.part_a(), screw.start_tick(), "screw axis");
    if (!T_a.ok()) return T_a.status();
    const Eigen::Vector3d axis =
        (T_a->linear() * Eigen::Vector3d(screw.axis_x(), screw.axis_y(), screw.axis_z()))
            .normalized();
    Result<ScrewMotion> sm =
        PlanScrew(robot(), current(), axis, screw.turns(), screw.pitch_m(), gripper, step.index());
    if (!sm.ok()) return sm.status();
    FineMotionSettings fs = fine_;
    if (!sm->by_last_joint) {
      const double advance = std::abs(screw.turns()) * screw.pitch_m();
      fs.max_tool_speed_m_s = std::max(advance / std::max(sm->duration_s, cycle()), 1e-6);
      fs.max_tool_accel_m_s2 = fs.max_tool_speed_m_s / 0.05;
      const Eigen::Isometry3d T0 = robot().Fk(current());
      twist_axis_ = axis;
      twist_R_ = T0.linear();
    }
    const int64_t at = last_sample() + 1;
    Result<JointTrajectory> tr =
        TrackToolPath(robot(), current(), sm->waypoints, fs, where_ + " screw");
    if (!tr.ok()) return tr.status();
    DEMOCAP_RETURN_IF_ERROR(ClearOfOthers(tr->q, where_ + " screw"));
    Accumulate(*tr);
    v1::ProgramSegment* s =
        Append(tr->q, v1::SEGMENT_KIND_SCREW, step.index(), v1::PLAN_STEP_ASSEMBLE, sm->reason);
    s->set_screw_turns(screw.turns());
    s->set_screw_pitch_m(screw.pitch_m());
    s->set_screw_joint(sm->joint);
    if (!sm->by_last_joint) {
      v1::Instruction* in = program_->mutable_robots(r_)->add_instructions();
      in->set_kind(v1::INSTRUCTION_KIND_SCREW);
      in->set_sample(std::min(at, last_sample()));
      in->set_t_s(in->sample() * cycle());
      in->set_step(step.index());
      in->set_part(step.part_b());
      in->set_turns(screw.turns());
      in->set_pitch_m(screw.pitch_m());
    }
    return Status::Ok();
  }

  void Accumulate(const JointTrajectory& tr) {
    max_pos_ = std::max(max_pos_, tr.max_position_error_m);
    max_rot_ = std::max(max_rot_, tr.max_orientation_error_rad);
    sum_pos_ += tr.sum_sq_position_error;
    sum_rot_ += tr.sum_sq_orientation_error;
    n_err_ += tr.error_samples;
  }

  const WorkcellModel& cell_;
  const PartPoseAt& part_pose_;
  v1::RobotProgram* program_;
  GrossPlanner* planner_;
  std::vector<std::vector<HeldPart>> held_;  // per robot, between close and open
  int64_t last_tick_ = 0;                    // the last step's departure
  int active_ = -1;                          // the robot of the last step
  int32_t sync_id_ = 0;
  FineMotionSettings fine_;
  double cell_speed_ = 0, cell_accel_ = 0;
  bool override_speed_ = false, override_accel_ = false;
  std::vector<std::vector<Eigen::VectorXd>> q_;  // per robot, per sample
  int r_ = 0;                                    // the robot of the current step
  std::string where_;
  Eigen::Isometry3d T_palm_tcp_ = Eigen::Isometry3d::Identity();
  std::optional<Eigen::Vector3d> twist_axis_;  // after a spindle's screwing: its axis
  Eigen::Matrix3d twist_R_ = Eigen::Matrix3d::Identity();
  double max_pos_ = 0, max_rot_ = 0, sum_pos_ = 0, sum_rot_ = 0;
  int64_t n_err_ = 0;
};

}  // namespace

Result<v1::RobotProgram> CompileRobotProgram(const v1::AssemblyPlan& plan,
                                             const WorkcellModel& cell, const PartPoseAt& part_pose,
                                             const PartMeshes& part_meshes,
                                             const v1::CompileOptions& options,
                                             const GrossCompileOptions& gross) {
  if (cell.robots.empty() || cell.robots.size() != static_cast<size_t>(cell.spec.robots_size())) {
    return InvalidArgument("workcell " + cell.spec.name() +
                           ": robots: one model per robot spec needed");
  }
  if (options.control_cycle_s() < 0 || options.max_tool_speed_m_s() < 0 ||
      options.max_tool_accel_m_s2() < 0 || options.damping() < 0) {
    return InvalidArgument(
        "options: control_cycle_s, max_tool_speed_m_s, max_tool_accel_m_s2 and "
        "damping must be >= 0");
  }
  v1::RobotProgram program;
  program.set_session_id(plan.session_id());
  program.set_assembly(plan.assembly());
  program.set_workcell(cell.spec.name());
  // Gross motion must see every part: each the plan names needs its mesh.
  for (const v1::PlanStepRecord& step : plan.steps()) {
    std::vector<std::string> names{step.part_a(), step.part_b(), step.moving_part(),
                                   step.mating_part()};
    names.insert(names.end(), step.moving_parts().begin(), step.moving_parts().end());
    names.insert(names.end(), step.fixed_parts().begin(), step.fixed_parts().end());
    for (const std::string& n : names) {
      if (!n.empty() && !part_meshes.count(n)) {
        return InvalidArgument("part_meshes: no mesh for part " + n + " (step " +
                               std::to_string(step.index()) + ")");
      }
    }
  }
  // The planner's world is the program's: a part no step moves (a tool, e.g. the
  // screwdriver: the spindle turns instead) stays at its tick-0 pose.
  std::set<std::string> moved;
  for (const v1::PlanStepRecord& step : plan.steps())
    for (const std::string& n : step.moving_parts()) moved.insert(n);
  for (const v1::PlanStepRecord& step : plan.steps()) moved.insert(step.moving_part());
  const PartPoseAt gross_poses = [&](const std::string& part, int64_t tick) {
    return part_pose(part, moved.count(part) ? tick : 0);
  };
  auto planner = GrossPlanner::Create(cell, part_meshes, gross_poses, gross);
  if (!planner.ok()) return planner.status();
  ProgramBuilder b(cell, part_pose, options, planner->get(), &program);
  for (const v1::PlanStepRecord& step : plan.steps()) DEMOCAP_RETURN_IF_ERROR(b.Step(step));
  DEMOCAP_RETURN_IF_ERROR(b.Finish());
  return program;
}

}  // namespace democap::robot
