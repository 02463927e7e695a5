// The assembly performed by the synthetic hands (demonstrator_internal.h):
// pick with re-grasping after a slip, carry, re-aim from the observed pose,
// place, insert a bolt, drive it with the screwdriver, the step loop.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "clients/synthetic/demonstrator_internal.h"

namespace democap::synthetic::internal {

// Picks up part_b of `m`: approach, grasp (waits for the GRASP), lift. A
// part that slips out of the hand before the lift ends (the server
// RELEASEs it) is picked up again from where it lies, twice at most, as a
// person would.
Result<Grip> Run::Pick(Arm& arm, const Mate& m, const MotionParams& p) {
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
Status Run::Insert(Arm& arm, const Mate& m, const Eigen::Isometry3d& entry_grip, double opening) {
  Eigen::Isometry3d low = entry_grip;
  low.translation().y() += std::min(0.006, 0.6 * m.radius_m);
  DEMOCAP_RETURN_IF_ERROR(Execute(arm, m, {{Phase::kInsert, low, opening, 0.8, Wait::kInserted}}));
  return Execute(arm, m, PlanRelease(arm.grip, opening));
}

// Capture framework §II-F, Fig. 17: the screwdriver picked up, turned
// upright over the inserted bolt with its tip on the head, the bolt driven
// in ratchet strokes until SCREW_DONE, the screwdriver put back.
Status Run::DriveWithTool(Arm& arm, const Mate& m, const PartGeometry& tool,
                          const MotionParams& p) {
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
      EngagedToolPose(Observed(tool.name), tool.tool_tip_m, drive, axis, p.tip_gap_m) * T_tool_grip;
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
      return FailedPrecondition("mate " + m.name + ", turn: " + m.part_b + " not home after " +
                                std::to_string(extra - 1) + " extra strokes (" +
                                ToolOnHead(arm, m, tool) + "); giving up");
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

Status Run::Perform() {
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
          arm, m, PlanScrew(arm.grip, axis, m.pitch_m, m.thread_length_m, grip.opening_m, params)));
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

}  // namespace democap::synthetic::internal
