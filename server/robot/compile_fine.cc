// The compile's fine motions (compile_internal.h): the plan's key locations
// tracked by the Jacobian (fine_motion.h), the assembling motion ending at
// the mate's CAD pose, and the screwing (screwing.h).
#include <algorithm>
#include <cmath>
#include <sstream>

#include "server/robot/compile_internal.h"
#include "server/robot/screwing.h"

namespace democap::robot::internal {

// Fine motion `fi` of the step: [via before] + its keys with t_s in
// [t_lo, t_hi) + [via after], reached by IK first (a gross move onto the
// first target when the robot is not there), then tracked.
Status ProgramBuilder::Fine(const v1::PlanStepRecord& step, int fi, const v1::ViaPoint* before,
                            const v1::ViaPoint* after, v1::SegmentKind kind, double t_lo,
                            double t_hi) {
  const v1::FineMotion& fm = step.fine(fi);
  const std::string name = where_ + " " + v1::PlanStep_Name(fm.step());
  std::vector<Target> targets;
  if (before) {
    Result<Target> t = Via(*before, "approach point");
    if (!t.ok()) return t.status();
    targets.push_back(*t);
  }
  for (int k = 0; k < fm.keys_size(); ++k) {
    const v1::KeyLocation& key = fm.keys(k);
    if (key.t_s() < t_lo || key.t_s() >= t_hi) continue;
    const int64_t tick =
        fm.reference_fixed() ? fm.reference_tick() : std::llround(key.t_s() / kTickS);
    Result<Eigen::Isometry3d> T = World(fm.reference_part(), tick, "key " + std::to_string(k));
    if (!T.ok()) return T.status();
    const Eigen::Isometry3d tcp = *T * FromTransform4x4(key.t_ref_palm()) * T_palm_tcp_;
    targets.push_back(
        {tcp, k, "key " + std::to_string(k) + " of " + std::to_string(fm.keys_size())});
  }
  if (after) {
    Result<Target> t = Via(*after, "departure point");
    if (!t.ok()) return t.status();
    targets.push_back(*t);
  }
  if (fi == 2 && step.screws_size() == 0) DEMOCAP_RETURN_IF_ERROR(EndAtMate(step, fm, &targets));
  if (fi == 3 && step.screws_size() == 0) FadeMateCorrection(fm, &targets);
  // Reachability of every target, each seeded from the one before.
  Eigen::VectorXd seed = current();
  Eigen::VectorXd first_q;
  for (size_t i = 0; i < targets.size(); ++i) {
    IkOptions io;
    io.time_budget_s = 0.02;
    Result<Eigen::VectorXd> q = robot().Ik(targets[i].T_cell_tcp, seed, io);
    if (!q.ok()) {
      return FailedPrecondition(name + " " + targets[i].what + ": TCP pose " +
                                DescribePose(targets[i].T_cell_tcp) + " (cell) is out of reach: " +
                                q.status().message() + " (how far outside the reachable set)");
    }
    seed = *q;
    if (i == 0) first_q = *q;
  }
  if (targets.empty()) return Status::Ok();
  const double gap = PoseError(robot().Fk(current()), targets[0].T_cell_tcp).head<3>().norm();
  if (before && gap > 1e-6) {
    DEMOCAP_RETURN_IF_ERROR(
        Gross(first_q, step.index(),
              fi == 0 ? v1::PLAN_STEP_APPROACH_A : v1::PLAN_STEP_APPROACH_A_TO_B, before->tick()));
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
  if ((fi == 2 || fi == 3) && mate_fix_) {
    std::vector<double> weight(fm.keys_size(), 0.0);
    for (const Target& t : targets)
      if (t.key >= 0) weight[t.key] = t.correction;
    for (double w : weight) s->add_key_correction_weight(w);
    v1::Pose* c = s->mutable_mate_correction();
    c->mutable_position_m()->set_x(mate_fix_->dp.x());
    c->mutable_position_m()->set_y(mate_fix_->dp.y());
    c->mutable_position_m()->set_z(mate_fix_->dp.z());
    c->mutable_orientation()->set_w(mate_fix_->dq.w());
    c->mutable_orientation()->set_x(mate_fix_->dq.x());
    c->mutable_orientation()->set_y(mate_fix_->dq.y());
    c->mutable_orientation()->set_z(mate_fix_->dq.z());
  }
  return Status::Ok();
}

namespace {

double Smoothstep(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

// T moved by the fraction w of the correction: w·dp added to its position,
// slerp(I, dq, w) applied about its own position.
Eigen::Isometry3d Corrected(const Eigen::Isometry3d& T, const Eigen::Vector3d& dp,
                            const Eigen::Quaterniond& dq, double w) {
  Eigen::Isometry3d out = T;
  out.translation() += w * dp;
  out.linear() = Eigen::Quaterniond::Identity().slerp(w, dq).toRotationMatrix() * T.linear();
  return out;
}

}  // namespace

// The demonstration's assembling motion ends with the part a few mm off its
// CAD pose (4–7 mm in the synthetic captures): the capture's snap sphere
// closed the rest, and the hand's grip on the part changed with the snap.
// The robot holds the part as it was at the grasp tick (Hold), so its last
// key would leave the part where the hand's was, not where the mate wants
// (workcell paper §5.1: the fine motion brings the part to its mated
// pose). The correction takes the last key's TCP onto the TCP that holds
// the moving part at its mated pose relative to the mating part, as that
// stood the tick before the mate was made. The mated relative pose is the
// stored frame's at the release: the snap set it to MateInfo.b_in_a
// (compile_test checks they agree). It is blended in by a smoothstep in
// time from the motion's start to the assembled tick (1 after it), so the
// path stays smooth; the departure fades it out (FadeMateCorrection).
Status ProgramBuilder::EndAtMate(const v1::PlanStepRecord& step, const v1::FineMotion& fm,
                                 std::vector<Target>* targets) {
  mate_fix_.reset();
  if (targets->empty() || targets->back().key < 0) return Status::Ok();
  const HeldPart* held = nullptr;
  for (const HeldPart& h : held_[r_])
    if (h.name == step.moving_part()) held = &h;
  if (!held) return Status::Ok();
  Result<Eigen::Isometry3d> moving = World(step.moving_part(), step.release_tick(), "mated pose");
  if (!moving.ok()) return moving.status();
  Result<Eigen::Isometry3d> mating = World(step.mating_part(), step.release_tick(), "mated pose");
  if (!mating.ok()) return mating.status();
  Result<Eigen::Isometry3d> before =
      World(step.mating_part(), std::max<int64_t>(0, step.assembled_tick() - 1), "mating part");
  if (!before.ok()) return before.status();
  const Eigen::Isometry3d want =
      *before * (mating->inverse() * *moving) * held->T_tcp_part.inverse();
  const Eigen::Isometry3d& end = targets->back().T_cell_tcp;
  MateCorrection c;
  c.dp = want.translation() - end.translation();
  c.dq = Eigen::Quaterniond(want.linear() * end.linear().transpose()).normalized();
  const double t0 = fm.start_tick() * kTickS, ta = step.assembled_tick() * kTickS;
  for (Target& t : *targets) {
    if (t.key < 0) continue;  // the approach point stays where the plan put it
    const double w = ta > t0 ? Smoothstep((fm.keys(t.key).t_s() - t0) / (ta - t0)) : 1.0;
    t.T_cell_tcp = Corrected(t.T_cell_tcp, c.dp, c.dq, w);
    t.correction = w;
  }
  targets->back().T_cell_tcp = want;
  targets->back().correction = 1;
  mate_fix_ = c;
  return Status::Ok();
}

// The departure from the assembly starts where the corrected assembling
// motion ended: the correction in full at its first key, faded out by a
// smoothstep over its time; the departure point is the plan's.
void ProgramBuilder::FadeMateCorrection(const v1::FineMotion& fm,
                                        std::vector<Target>* targets) const {
  if (!mate_fix_) return;
  const double t0 = fm.start_tick() * kTickS, t1 = fm.end_tick() * kTickS;
  for (Target& t : *targets) {
    if (t.key < 0) continue;
    const double w = t1 > t0 ? 1 - Smoothstep((fm.keys(t.key).t_s() - t0) / (t1 - t0)) : 0.0;
    t.T_cell_tcp = Corrected(t.T_cell_tcp, mate_fix_->dp, mate_fix_->dq, w);
    t.correction = w;
  }
}

Status ProgramBuilder::Screw(const v1::PlanStepRecord& step, const v1::ScrewOperation& screw,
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

}  // namespace democap::robot::internal
