#include "server/robot/compile.h"

#include "server/robot/compile_internal.h"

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
namespace internal {

Status ProgramBuilder::Step(const v1::PlanStepRecord& step) {
  r_ = Choose(step);
  if (active_ >= 0 && active_ != r_) DEMOCAP_RETURN_IF_ERROR(Handover(step));
  active_ = r_;
  const v1::RobotSpec& spec = cell_.spec.robots(r_);
  fine_.max_tool_speed_m_s =
      !override_speed_ && spec.max_tool_speed_m_s() > 0 ? spec.max_tool_speed_m_s() : cell_speed_;
  fine_.max_tool_accel_m_s2 =
      !override_accel_ && spec.max_tool_accel_m_s2() > 0 ? spec.max_tool_accel_m_s2() : cell_accel_;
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
  mate_fix_.reset();
  if (step.screws_size() > 0) {
    const Status st = ThreadedStep(step, *g, spec.gripper());
    moved_.insert(step.moving_part());
    moved_.insert(step.moving_parts().begin(), step.moving_parts().end());
    return st;
  }
  moved_.insert(step.moving_part());
  moved_.insert(step.moving_parts().begin(), step.moving_parts().end());

  // Grasp A: approach point through the keys to the grasp; close.
  DEMOCAP_RETURN_IF_ERROR(Fine(step, 0, &step.approach_a(), nullptr, v1::SEGMENT_KIND_APPROACH));
  Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_CLOSE, step.moving_part(), g->width_m);
  DEMOCAP_RETURN_IF_ERROR(Hold(step));
  DEMOCAP_RETURN_IF_ERROR(Fine(step, 1, nullptr, &step.depart_a(), v1::SEGMENT_KIND_DEPART));
  // Assemble; open.
  DEMOCAP_RETURN_IF_ERROR(Fine(step, 2, &step.approach_b(), nullptr, v1::SEGMENT_KIND_FINE));
  Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_OPEN, step.moving_part(), spec.gripper().stroke_m());
  held_[r_].clear();
  DEMOCAP_RETURN_IF_ERROR(Fine(step, 3, nullptr, &step.depart_assembly(), v1::SEGMENT_KIND_DEPART));
  last_tick_ = std::max(last_tick_, step.depart_assembly().tick());
  return Status::Ok();
}

// Every robot back home.
Status ProgramBuilder::Finish() {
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

// Of the robots that may do the step, the first whose IK reaches its
// approach and departure points (the first when none does: its error).
int ProgramBuilder::Choose(const v1::PlanStepRecord& step) {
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
      all = all && T.ok() &&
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
Status ProgramBuilder::Handover(const v1::PlanStepRecord& step) {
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
Status ProgramBuilder::ClearOfOthers(const std::vector<Eigen::VectorXd>& samples,
                                     const std::string& name) {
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
Status ProgramBuilder::Hold(const v1::PlanStepRecord& step) {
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
Status ProgramBuilder::Gross(const Eigen::VectorXd& goal, int step, v1::PlanStep plan_step,
                             int64_t tick) {
  GrossMotionSettings gs;
  gs.cycle_s = cycle();
  gs.max_tool_speed_m_s = fine_.max_tool_speed_m_s > 0 ? fine_.max_tool_speed_m_s : cell_speed_;
  gs.max_tool_accel_m_s2 = fine_.max_tool_accel_m_s2 > 0 ? fine_.max_tool_accel_m_s2 : cell_accel_;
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

}  // namespace internal

namespace v1 = democap::v1;
using internal::ProgramBuilder;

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
  ProgramBuilder b(cell, part_pose, part_meshes, options, planner->get(), &program);
  for (const v1::PlanStepRecord& step : plan.steps()) DEMOCAP_RETURN_IF_ERROR(b.Step(step));
  DEMOCAP_RETURN_IF_ERROR(b.Finish());
  return program;
}

}  // namespace democap::robot
