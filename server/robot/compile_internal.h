// The compile's builder (compile.h), shared by its two files: compile.cc
// (steps, robots taking turns, gross moves, home) and compile_fine.cc (fine
// motions, the mate's CAD pose at their end, screwing). Internal to
// server/robot.
#pragma once

#include <cmath>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "server/analysis/assembly_plan.h"
#include "server/robot/compile.h"
#include "server/robot/fine_motion.h"
#include "server/robot/gripper.h"
#include "server/robot/gross_scene.h"

namespace democap::robot::internal {

namespace v1 = democap::v1;
using analysis::FromTransform4x4;
constexpr double kTickS = 0.02;  // scene.proto: Frame.time_us = tick · 20 000

// A TCP set point of a fine motion and what it is, for messages.
struct Target {
  Eigen::Isometry3d T_cell_tcp;
  int key = -1;  // index in FineMotion.keys; -1 for a via point
  std::string what;
  double correction = 0;  // the fraction of the mate correction applied (compile_fine.cc)
};

class ProgramBuilder {
 public:
  ProgramBuilder(const WorkcellModel& cell, const PartPoseAt& part_pose, const PartMeshes& meshes,
                 const v1::CompileOptions& options, GrossPlanner* planner,
                 v1::RobotProgram* program)
      : cell_(cell), part_pose_(part_pose), meshes_(meshes), program_(program), planner_(planner) {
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

  Status Step(const v1::PlanStepRecord& step);

  // Every robot back home.
  Status Finish();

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
  int Choose(const v1::PlanStepRecord& step);

  // Two robots take turns (a wait point): the one that worked goes home,
  // collision-free with the next one as an obstacle, then both tracks
  // carry a SYNC of the same id at the same sample; the next one starts
  // after it while the other holds at home (an obstacle to its planning,
  // and its fine motions are checked against it).
  Status Handover(const v1::PlanStepRecord& step);

  // Fine motion and screwing while the other robots hold still: none of
  // robot r_'s samples may touch them.
  Status ClearOfOthers(const std::vector<Eigen::VectorXd>& samples, const std::string& name);

  // The gripper closed on the step's moving part: it and its sub-assembly
  // move with the TCP (as stored at the grasp tick) until the open.
  Status Hold(const v1::PlanStepRecord& step);

  // A collision-free move of robot r_ onto `goal` (gross_scene.h), parts as
  // stored at `tick`, the other robots holding where they are.
  Status Gross(const Eigen::VectorXd& goal, int step, v1::PlanStep plan_step, int64_t tick);

  // Fine motion `fi` of the step: [via before] + its keys with t_s in
  // [t_lo, t_hi) + [via after], reached by IK first (a gross move onto the
  // first target when the robot is not there), then tracked.
  Status Fine(const v1::PlanStepRecord& step, int fi, const v1::ViaPoint* before,
              const v1::ViaPoint* after, v1::SegmentKind kind, double t_lo = -1e300,
              double t_hi = 1e300);

  // The assembling motion ends at the mate's CAD pose; the departure fades
  // the correction out again (compile_fine.cc).
  Status EndAtMate(const v1::PlanStepRecord& step, const v1::FineMotion& fm,
                   std::vector<Target>* targets);
  void FadeMateCorrection(const v1::FineMotion& fm, std::vector<Target>* targets) const;

  Status Screw(const v1::PlanStepRecord& step, const v1::ScrewOperation& screw,
               const v1::GripperSpec& gripper);

  // A threaded step is the robot's own motion, not the hand's (the hand may
  // have driven the part with a tool): a grip of the part's head, straight
  // lines and checked gross moves between kit and entry pose, the spindle
  // (compile_threaded.cc, docs/robot.md "Threaded steps").
  Status ThreadedStep(const v1::PlanStepRecord& step, const GripperGrasp& g,
                      const v1::GripperSpec& gripper);
  struct Grip;
  // The tick of a threaded part's kit pose (compile_threaded.cc).
  int64_t KitTick(const v1::PlanStepRecord& step) const;
  Status RunGrip(const v1::PlanStepRecord& step, const Grip& grip, const GripperGrasp& g,
                 const v1::GripperSpec& gripper);
  // A straight TCP path from the current pose through `way` as segment
  // `kind` of fine motion `fi` (its keys not followed: key_samples -1).
  Status Straight(const v1::PlanStepRecord& step, int fi, v1::SegmentKind kind,
                  const std::vector<Eigen::Isometry3d>& way, const std::string& note);
  // The builder's state, to undo a grip that failed half way.
  struct Saved {
    std::vector<size_t> q, segments, instructions;
    std::vector<std::vector<HeldPart>> held;
    double max_pos, max_rot, sum_pos, sum_rot;
    int64_t n_err;
  };
  Saved Save() const;
  void Restore(const Saved& s);

  void Accumulate(const JointTrajectory& tr) {
    max_pos_ = std::max(max_pos_, tr.max_position_error_m);
    max_rot_ = std::max(max_rot_, tr.max_orientation_error_rad);
    sum_pos_ += tr.sum_sq_position_error;
    sum_rot_ += tr.sum_sq_orientation_error;
    n_err_ += tr.error_samples;
  }

  const WorkcellModel& cell_;
  const PartPoseAt& part_pose_;
  const PartMeshes& meshes_;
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
  // The assembling motion's correction onto the mate's CAD pose (cell frame):
  // added to the TCP's position, its rotation applied about the TCP.
  struct MateCorrection {
    Eigen::Vector3d dp = Eigen::Vector3d::Zero();
    Eigen::Quaterniond dq = Eigen::Quaterniond::Identity();
  };
  std::optional<MateCorrection> mate_fix_;  // from the assembling motion to its departure
  std::set<std::string> moved_;             // the parts the steps so far have moved
  double max_pos_ = 0, max_rot_ = 0, sum_pos_ = 0, sum_rot_ = 0;
  int64_t n_err_ = 0;
};

}  // namespace democap::robot::internal
