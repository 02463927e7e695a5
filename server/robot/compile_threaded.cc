// A threaded step compiled as the robot's own motion (compile_internal.h,
// docs/robot.md "Threaded steps"). The demonstrator may have let the bolt go
// once inserted and driven it with a hand-held tool: the plan's keys after
// the insertion are the tool's hand, 10 cm above the head, and mapped
// through the bolt's grasp they lift the bolt out of its hole (the whole
// airplane's bolt MISSED by 84 mm). A robot with a spindle holds the bolt
// throughout, so its motion is synthesized from the two poses that matter,
// where the bolt lay before the pick (its kit pose) and its entry pose (the
// insertion snap's, the stored pose at the screwing's first tick), and a
// grip of its head: a checked gross move to a pre-grasp pose, a straight
// approach along the gripper's approach axis, close, a straight lift, a
// checked gross move to a pre-entry pose on the screw axis, a straight
// insertion, the spindle's turns while the arm advances pitch × turns, open,
// a straight departure back along the axis. The insertion ends with the
// part at its entry pose, held in the grip it was picked with. The grip
// (turned about the bolt's axis × tilted about the closing line) is
// searched: the first whose poses IK reaches and FCL finds free, and whose
// straight lines track.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "server/robot/compile_internal.h"
#include "server/robot/screwing.h"

namespace democap::robot::internal {
namespace {

constexpr double kStandOffM = 0.05;     // pre-grasp back along the approach; lift; departure
constexpr double kPreEntryM = 0.03;     // pre-entry out along the screw axis (the tip 1 cm clear)
constexpr double kPadRadiusM = 0.004;   // the run's pad capsules (scene_robots.cc)
constexpr double kCoverBelowM = 0.010;  // the pads reach this far below the head
constexpr double kWindowM = 0.0035;     // a pad line this far past the axis still touches

// The grip's six TCP poses, in the order they are solved and checked.
constexpr const char* kGripPose[] = {"pre-grasp", "grasp", "lift",
                                     "pre-entry", "entry", "departure"};

// Why the grips failed, for the error: per cause the count and the first
// grip's detail (an IK residual, what touched what).
class GripFailures {
 public:
  void Add(const std::string& cause, const std::string& detail) {
    for (Cause& c : causes_) {
      if (c.cause != cause) continue;
      ++c.n;
      return;
    }
    causes_.push_back({cause, detail, 1});
  }
  std::string Describe() const {
    std::string s;
    for (const Cause& c : causes_) {
      if (!s.empty()) s += "; ";
      s += c.cause + " " + std::to_string(c.n) + " (the first: " + c.detail + ")";
    }
    return s.empty() ? "none failed" : s;
  }

 private:
  struct Cause {
    std::string cause, detail;
    int n;
  };
  std::vector<Cause> causes_;
};

Eigen::Isometry3d Shifted(const Eigen::Isometry3d& T, const Eigen::Vector3d& d) {
  Eigen::Isometry3d out = T;
  out.translation() += d;
  return out;
}

}  // namespace

struct ProgramBuilder::Grip {
  double phi_deg = 0, psi_deg = 0;
  int64_t kit_tick = 0;
  Eigen::Isometry3d T_part_tcp = Eigen::Isometry3d::Identity();  // the grip, pick to open
  Eigen::Isometry3d pre, grasp, lift, pre_entry, entry, depart;  // TCP, cell frame
  Eigen::VectorXd q_pre, q_pre_entry;
};

ProgramBuilder::Saved ProgramBuilder::Save() const {
  Saved s;
  for (size_t o = 0; o < q_.size(); ++o) {
    s.q.push_back(q_[o].size());
    s.segments.push_back(program_->robots(static_cast<int>(o)).segments_size());
    s.instructions.push_back(program_->robots(static_cast<int>(o)).instructions_size());
  }
  s.held = held_;
  s.max_pos = max_pos_;
  s.max_rot = max_rot_;
  s.sum_pos = sum_pos_;
  s.sum_rot = sum_rot_;
  s.n_err = n_err_;
  return s;
}

void ProgramBuilder::Restore(const Saved& s) {
  for (size_t o = 0; o < q_.size(); ++o) {
    q_[o].resize(s.q[o]);
    v1::RobotTrack* t = program_->mutable_robots(static_cast<int>(o));
    t->mutable_segments()->DeleteSubrange(static_cast<int>(s.segments[o]),
                                          t->segments_size() - static_cast<int>(s.segments[o]));
    t->mutable_instructions()->DeleteSubrange(
        static_cast<int>(s.instructions[o]),
        t->instructions_size() - static_cast<int>(s.instructions[o]));
  }
  held_ = s.held;
  max_pos_ = s.max_pos;
  max_rot_ = s.max_rot;
  sum_pos_ = s.sum_pos;
  sum_rot_ = s.sum_rot;
  n_err_ = s.n_err;
  mate_fix_.reset();
}

Status ProgramBuilder::Straight(const v1::PlanStepRecord& step, int fi, v1::SegmentKind kind,
                                const std::vector<Eigen::Isometry3d>& way,
                                const std::string& note) {
  const v1::FineMotion& fm = step.fine(fi);
  const std::string name = where_ + " " + v1::PlanStep_Name(fm.step()) + " (" + note + ")";
  Result<JointTrajectory> tr = TrackToolPath(robot(), current(), way, fine_, name);
  if (!tr.ok()) return tr.status();
  DEMOCAP_RETURN_IF_ERROR(ClearOfOthers(tr->q, name));
  Accumulate(*tr);
  v1::ProgramSegment* s = Append(tr->q, kind, step.index(), fm.step(), note);
  s->set_fine_motion(fi);
  for (int k = 0; k < fm.keys_size(); ++k) s->add_key_samples(-1);
  return Status::Ok();
}

// Where the part lies in the kit when the robot comes for it. A part no
// step before this one moved lies where the kit put it, at rest: its stored
// pose at the first tick of the capture at which it moved less than
// kRestM / kRestDeg in a tick (the kit's parts settle within a few ticks of
// the start). Not the pose at the step's approach tick: by then the
// demonstrator's hands may have pushed it (in the synthetic cassette's
// captures screw_2 lay 14 mm from its rest pose at its approach tick, and a
// run, with no hand to push it, found it there: NOT_GRASPED). A part an
// earlier step moved: its pose at the approach tick.
namespace {

int64_t RestTick(const v1::PlanStepRecord& step, bool moved_before, const PartPoseAt& part_pose) {
  constexpr double kRestM = 5e-5, kRestDeg = 0.05;
  constexpr int64_t kScanTicks = 500;  // the capture's first ticks looked at
  const int64_t approach = step.approach_a().tick();
  const std::string& part = step.moving_part();
  if (moved_before) return approach;
  std::optional<Eigen::Isometry3d> before;
  for (int64_t t = 0; t < std::min(approach, kScanTicks); ++t) {
    Result<Eigen::Isometry3d> T = part_pose(part, t);
    if (!T.ok()) {
      before.reset();
      continue;
    }
    if (before && (T->translation() - before->translation()).norm() < kRestM &&
        Eigen::AngleAxisd(before->linear().transpose() * T->linear()).angle() <
            kRestDeg * M_PI / 180)
      return t;
    before = *T;
  }
  return approach;
}

}  // namespace

int64_t ProgramBuilder::KitTick(const v1::PlanStepRecord& step) const {
  return RestTick(step, moved_.count(step.moving_part()) > 0, part_pose_);
}

Status ProgramBuilder::ThreadedStep(const v1::PlanStepRecord& step, const GripperGrasp& g,
                                    const v1::GripperSpec& gripper) {
  const v1::ScrewOperation& screw = step.screws(0);
  const std::string& part = step.moving_part();
  // The head: the part's mesh above its frame's y = 0 (a bolt's frame is on
  // its axis at the head's underside, y from the tip to the head; the
  // screw stage's convention).
  const auto mesh = meshes_.find(part);
  if (mesh == meshes_.end()) return InvalidArgument("part_meshes: no mesh for part " + part);
  double top = 0;
  for (const Eigen::Vector3d& v : mesh->second.vertices_m) {
    if (v.y() <= 1e-9) continue;
    top = std::max(top, v.y());
  }
  if (top <= 0) {
    return FailedPrecondition(where_ + ": threaded part " + part +
                              " has no head above its frame's y = 0 to grip");
  }
  const int64_t kit_tick = KitTick(step);
  Result<Eigen::Isometry3d> kit = World(part, kit_tick, "kit pose");
  if (!kit.ok()) return kit.status();
  Result<Eigen::Isometry3d> entry = World(part, screw.start_tick(), "entry pose");
  if (!entry.ok()) return entry.status();
  Result<Eigen::Isometry3d> T_a = World(step.part_a(), screw.start_tick(), "screw axis");
  if (!T_a.ok()) return T_a.status();
  const Eigen::Vector3d axis =
      (T_a->linear() * Eigen::Vector3d(screw.axis_x(), screw.axis_y(), screw.axis_z()))
          .normalized();
  const double advance = std::abs(screw.turns()) * screw.pitch_m();
  // Where the fingers hold the head. The scene's snap (the capture's 1 cm
  // sphere) moves an inserted bolt up to 1 cm along its axis towards its
  // hole at once; the 5-tick grasp rule lets go of it unless the pads still
  // touch it. So the pads are placed to cover the head and the shank below
  // it by that much (below, per grip). The snap comes ahead of the
  // gripper (at up to 1 cm from the entry, when the decelerating insertion
  // still needs 7 ticks to get there); the run's closed gripper keeps its
  // hold across it until the arm reaches the entry (docs/robot-run.md "The
  // gripper: a snap of the held part"), so the insertion ends at the entry
  // pose with the part in the grip it was picked with, and a mate stricter
  // than the snap's radius is met too. `inset`: the pad line's inset from
  // the finger's edge (the run's pad capsules, docs/robot-run.md "The
  // gripper").
  const double inset = std::max(0.0, gripper.finger_width_m() / 2 - kPadRadiusM);
  GrossMoment at_kit, at_entry;
  at_kit.tick = step.approach_a().tick();
  at_entry.tick = screw.start_tick();
  for (const auto& q : q_) at_kit.q.push_back(q.back());
  at_kit.held = held_;
  at_entry.q = at_kit.q;
  at_entry.held = held_;
  int tried = 0, free = 0;
  GripFailures why;
  for (const double psi : {45.0, 60.0, 75.0}) {
    for (int i = 0; i < 8; ++i) {
      Grip grip;
      grip.phi_deg = 45.0 * i;
      grip.psi_deg = psi;
      grip.kit_tick = kit_tick;
      const double phi = grip.phi_deg * M_PI / 180, ps = psi * M_PI / 180;
      const Eigen::Vector3d radial(std::cos(phi), 0, std::sin(phi));
      const Eigen::Vector3d z = (std::cos(ps) * radial - std::sin(ps) * Eigen::Vector3d::UnitY());
      const Eigen::Vector3d y = Eigen::Vector3d::UnitY().cross(radial).normalized();
      const Eigen::Vector3d x = y.cross(z);
      grip.T_part_tcp.linear().col(0) = x;
      grip.T_part_tcp.linear().col(1) = y;
      grip.T_part_tcp.linear().col(2) = z;
      // The pad's fingertip end (x = -inset) kWindowM past the axis: its
      // line, slanted by psi, touches the axis over `band`, centred on the
      // stretch from kCoverBelowM below the head's underside to its top.
      const double band = 2 * kWindowM * std::tan(ps);  // the axis length one pad line touches
      const double bottom = 0.5 * (top - kCoverBelowM) - 0.5 * band;
      grip.T_part_tcp.translation() =
          bottom * Eigen::Vector3d::UnitY() + kWindowM * radial + inset * x;
      grip.grasp = *kit * grip.T_part_tcp;
      grip.pre = Shifted(grip.grasp, -kStandOffM * grip.grasp.linear().col(2));
      grip.lift = Shifted(grip.grasp, kStandOffM * Eigen::Vector3d::UnitY());
      grip.entry = *entry * grip.T_part_tcp;
      grip.pre_entry = Shifted(grip.entry, -kPreEntryM * axis);
      grip.depart = Shifted(grip.entry, (advance - kStandOffM) * axis);
      ++tried;
      // Reached by IK, each seeded by the one before; free in the scene of
      // its moment (the bolt carried at the lift and pre-entry).
      std::vector<Eigen::VectorXd> qs;
      Eigen::VectorXd seed = current();
      const Eigen::Isometry3d* poses[] = {&grip.pre,       &grip.grasp, &grip.lift,
                                          &grip.pre_entry, &grip.entry, &grip.depart};
      for (int p = 0; p < 6; ++p) {
        IkOptions io;
        io.time_budget_s = 0.005;
        Result<Eigen::VectorXd> q = robot().Ik(*poses[p], seed, io);
        if (!q.ok()) {
          why.Add(std::string(kGripPose[p]) + " out of reach", q.status().message());
          break;
        }
        seed = *q;
        qs.push_back(*q);
      }
      if (qs.size() < 6) continue;
      // Free in the scene of its moment: the kit, carrying the part, the
      // assembly at the screwing.
      GrossMoment carrying = at_entry;
      carrying.held[r_] = {{part, grip.T_part_tcp.inverse()}};
      const GrossMoment* moment[] = {&at_kit, &carrying, &at_entry};
      bool clear = true;
      for (int m = 0; m < 3 && clear; ++m) {
        std::string what;
        Result<int64_t> k =
            planner_->FirstContact(r_, {qs[2 * m], qs[2 * m + 1]}, *moment[m], &what);
        if (!k.ok()) return k.status();
        if (*k < 0) continue;
        why.Add(std::string(kGripPose[2 * m + *k]) + " in collision", what);
        clear = false;
      }
      if (!clear) continue;
      ++free;
      grip.q_pre = qs[0];
      grip.q_pre_entry = qs[3];
      const Saved saved = Save();
      const Status st = RunGrip(step, grip, g, gripper);
      if (st.ok()) return st;
      why.Add("their motion failed", st.message());
      Restore(saved);
    }
  }
  return FailedPrecondition(
      where_ + ": threaded step: no grip of " + part + "'s head works: " + std::to_string(tried) +
      " tried, " + std::to_string(free) + " reached and free at their poses; " + why.Describe());
}

Status ProgramBuilder::RunGrip(const v1::PlanStepRecord& step, const Grip& grip,
                               const GripperGrasp& g, const v1::GripperSpec& gripper) {
  const v1::ScrewOperation& screw = step.screws(0);
  char note[200];
  std::snprintf(note, sizeof note,
                "threaded step, the robot's own motion: grip turned %.0f deg "
                "about the part's axis, tilted %.0f deg, kit pose of tick %lld",
                grip.phi_deg, grip.psi_deg, static_cast<long long>(grip.kit_tick));
  DEMOCAP_RETURN_IF_ERROR(
      Gross(grip.q_pre, step.index(), v1::PLAN_STEP_APPROACH_A, step.approach_a().tick()));
  DEMOCAP_RETURN_IF_ERROR(Straight(step, 0, v1::SEGMENT_KIND_APPROACH, {grip.grasp},
                                   std::string(note) + ": straight approach"));
  Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_CLOSE, step.moving_part(), g.width_m);
  held_[r_] = {{step.moving_part(), grip.T_part_tcp.inverse()}};
  DEMOCAP_RETURN_IF_ERROR(Straight(step, 1, v1::SEGMENT_KIND_DEPART, {grip.lift}, "straight lift"));
  DEMOCAP_RETURN_IF_ERROR(
      Gross(grip.q_pre_entry, step.index(), v1::PLAN_STEP_APPROACH_A_TO_B, screw.start_tick()));
  DEMOCAP_RETURN_IF_ERROR(Straight(step, 2, v1::SEGMENT_KIND_FINE, {grip.entry},
                                   "straight insertion along the screw axis"));
  DEMOCAP_RETURN_IF_ERROR(Screw(step, screw, gripper));
  Instruct(step, v1::INSTRUCTION_KIND_GRIPPER_OPEN, step.moving_part(), gripper.stroke_m());
  held_[r_].clear();
  DEMOCAP_RETURN_IF_ERROR(Straight(step, 3, v1::SEGMENT_KIND_DEPART, {grip.depart},
                                   "straight departure back along the screw axis"));
  last_tick_ = std::max(last_tick_, step.depart_assembly().tick());
  return Status::Ok();
}

}  // namespace democap::robot::internal

namespace democap::robot {

int64_t ThreadedKitTick(const democap::v1::AssemblyPlan& plan, int step_index,
                        const PartPoseAt& part_pose) {
  std::set<std::string> moved;  // as ProgramBuilder::moved_ (compile.cc)
  for (const democap::v1::PlanStepRecord& step : plan.steps()) {
    if (step.index() == step_index)
      return internal::RestTick(step, moved.count(step.moving_part()) > 0, part_pose);
    moved.insert(step.moving_part());
    moved.insert(step.moving_parts().begin(), step.moving_parts().end());
  }
  return 0;
}

}  // namespace democap::robot
