// The synthetic demonstrator's planner: from the Assembly a server reports
// (SessionService.GetAssembly), a valid order of mates and, per step, the
// hand's motion as waypoints of a grip frame (see hand_model.h SolvePinch):
// approach, grasp, lift, carry, align to the mate pose, release, depart;
// for a threaded mate, insert and turn in strokes. The manipulation steps
// are the workcell paper's (approach, grasp, depart, assemble).
//
// All poses are world-frame (T_world_x), metres, radians. Pure functions:
// any thread.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "democap/v1/session.pb.h"
#include "server/common/status.h"

namespace democap::synthetic {

struct PartGeometry {
  std::string name, part_class;
  Eigen::Vector3d lo_m = Eigen::Vector3d::Zero(),
                  hi_m = Eigen::Vector3d::Zero();  // mesh bounds, class frame
  Eigen::Isometry3d T_world_initial = Eigen::Isometry3d::Identity();
  bool tool = false;
  bool ratchet = false;                                  // a ratchet tool
  Eigen::Vector3d tool_tip_m = Eigen::Vector3d::Zero();  // a tool's tip, class frame
  Eigen::Vector3d drive_m = Eigen::Vector3d::Zero();     // a bolt's drive point, class frame
  std::vector<Eigen::Vector3d> vertices_m;               // the mesh's vertices, class frame
  std::vector<uint32_t> indices;                         // 3 per triangle
};

struct Mate {
  std::string name, part_a, part_b;
  Eigen::Isometry3d T_a_b = Eigen::Isometry3d::Identity();
  bool threaded = false;
  double pitch_m = 0, thread_length_m = 0, radius_m = 0.01;
  std::vector<std::string> after;  // precedence
};

struct PlanModel {
  std::string name;
  std::vector<PartGeometry> parts;
  std::vector<Mate> mates;
  const PartGeometry* Part(const std::string& name) const;  // null if absent
  const Mate* FindMate(const std::string& name) const;      // null if absent
  const PartGeometry* Tool() const;                         // the first tool; null if none
};

// INVALID_ARGUMENT naming the instance or mate when the message is
// inconsistent (unknown class or part, a class without vertices).
Result<PlanModel> FromAssemblyProto(const democap::v1::Assembly& assembly);

// OK when `order` is a valid assembly sequence: each mate known and used
// once, its `after` mates earlier in the order, and its parts in two
// different sub-assemblies when it comes (capture framework §II-C: a join
// connects two current sub-assemblies). Otherwise INVALID_ARGUMENT naming
// the first offending mate and why.
Status CheckOrder(const PlanModel& model, const std::vector<std::string>& order);

struct OrderRequest {
  std::vector<std::string> given;  // non-empty: use this order (checked)
  bool random = false;             // else: a random valid order drawn with `seed`
  uint64_t seed = 1;
  // Test hook: `given` is used as it is, its mates only looked up, not
  // checked against the precedence and the joins, so that a wrong order can
  // be shown to the server (which refuses it).
  bool unchecked = false;
};
// Without `given` or `random`: the first valid order in the spec's mate
// order. Every mate is in the result (a mate whose parts are already joined
// through others is dropped: it holds by construction).
Result<std::vector<std::string>> PlanOrder(const PlanModel& model, const OrderRequest& request);

// A pinch grip on a part: the grip frame in the part's frame and the
// opening (distance between the tip surfaces when closed on it, 1 mm less
// than the part's width so the tips press 0.5 mm in).
struct Grip {
  Eigen::Isometry3d T_part_grip = Eigen::Isometry3d::Identity();
  double opening_m = 0;
  // How far above the tips the palm's centre must be for the palm (24 mm
  // thick) to clear the part's top, with 8 mm to spare; at least 5 cm.
  double palm_depth_m = 0.05;
};
// Pinches across the part's narrower horizontal extent (of its class axes
// that lie horizontal where it rests), low on the part (tapered parts are
// widest there), a threaded part by its head, across its axis, a tool by
// the end of its handle; the hand
// upright (palm above), fingers pointing away from the operator (-z) as far
// as the pinch axis allows.
//
// `obstacles`: boxes in the part's frame (the other parts of its rigid body,
// an assembled sub-assembly). With any, the pinch moves along the part's
// longer horizontal axis to the place nearest its middle where the fingers
// (a 60 mm wide slab through the pinch, from the grip upwards) clear them,
// and the opening is the part's width there, from its mesh.
Grip PlanGrip(const PartGeometry& part, const Eigen::Isometry3d& T_world_part, bool threaded,
              const std::vector<Eigen::AlignedBox3d>& obstacles = {});

// True when the part must turn by more than 90° between where it lies and
// its mate pose (the airplane's bolt standing on its head): one pinch from
// above cannot do that; it needs a regrasp.
bool NeedsRegrasp(const Eigen::Isometry3d& T_world_part, const Eigen::Isometry3d& T_world_goal);

enum class Phase {
  kApproach,
  kPreshape,
  kClose,
  kLift,
  kCarry,
  kAlign,
  kRelease,
  kDepart,
  kInsert,
  kTurn,
  kOpen,
  kTurnBack,
  kHold
};
const char* PhaseName(Phase phase);

// What the driver waits for at the end of a waypoint before going on.
enum class Wait { kNone, kGrasp, kAssembled, kReleased, kScrewDone, kInserted };

struct Waypoint {
  Phase phase;
  Eigen::Isometry3d T_world_grip;  // the grip frame's target
  double opening_m;                // the pinch opening's target
  double duration_s;               // at speed 1
  Wait wait = Wait::kNone;
};

struct MotionParams {
  double clearance_m = 0.07;       // lift/hover height above the grip
  double preshape_extra_m = 0.03;  // the open hand's extra opening
  double set_down_m = 0.004;       // stop this far above the mate pose
  double speed_m_s = 0.35;         // mean speed of gross motion
  double stroke_deg = 60;          // one wrist turn while screwing
  double drive_stroke_deg = 90;    // one wrist turn of a ratchet screwdriver
  double tip_gap_m = 0.0015;       // a screwdriver's tip this far above the bolt's drive
};

// From the hand's current grip pose to the part, closed on it (wait: GRASP),
// then lifted by the clearance.
std::vector<Waypoint> PlanPick(const Eigen::Isometry3d& T_world_grip_now,
                               const Eigen::Isometry3d& T_world_grip, double opening_m,
                               const MotionParams& p = {});

// Goal grip pose for placing part B at T_world_b_goal, given the grip's
// pose in B's frame (as grasped, or as observed while carrying).
inline Eigen::Isometry3d GoalGrip(const Eigen::Isometry3d& T_world_b_goal,
                                  const Eigen::Isometry3d& T_b_grip) {
  return T_world_b_goal * T_b_grip;
}

// Carry to the hover point above the goal grip (same height for both ends
// of the carry so the part clears the others).
std::vector<Waypoint> PlanCarry(const Eigen::Isometry3d& T_world_grip_now,
                                const Eigen::Isometry3d& T_world_grip_goal, double opening_m,
                                const MotionParams& p = {});
// Descend from the hover point to `set_down_m` above the goal (wait:
// ASSEMBLED), open (wait: released) and withdraw upwards. A threaded mate's
// bolt is not let go: `keep_closed` stops after the descent.
std::vector<Waypoint> PlanPlace(const Eigen::Isometry3d& T_world_grip_goal, double opening_m,
                                bool keep_closed, const MotionParams& p = {});
std::vector<Waypoint> PlanRelease(const Eigen::Isometry3d& T_world_grip_now, double opening_m,
                                  const MotionParams& p = {});

// Screwing with the hand that inserted the bolt: strokes of the wrist about
// the bolt's axis (world `axis`, through the grip point) — turn by
// stroke_deg closed, open, turn back, close — each stroke advancing the grip
// by pitch·θ/360 along -axis, until thread_length is turned in (wait:
// SCREW_DONE on the last).
std::vector<Waypoint> PlanScrew(const Eigen::Isometry3d& T_world_grip_inserted,
                                const Eigen::Vector3d& axis, double pitch_m, double thread_length_m,
                                double opening_m, const MotionParams& p = {});

// Driving an inserted bolt with a ratchet screwdriver held at
// `T_world_grip_engaged` (its tip on the bolt's drive): wrist strokes of
// drive_stroke_deg about the vertical line `axis` (world, tip to head, through
// `axis_point`), each turning clockwise seen from the head (a right-hand
// thread) and lowering the grip by the quarter pitch the bolt advances, then
// back (the ratchet slips), until thread_length is turned in (wait:
// SCREW_DONE on the last forward stroke).
std::vector<Waypoint> PlanDrive(const Eigen::Isometry3d& T_world_grip_engaged,
                                const Eigen::Vector3d& axis_point, const Eigen::Vector3d& axis,
                                double pitch_m, double thread_length_m, double opening_m,
                                const MotionParams& p = {});

// The tool's pose with its tip `gap_m` above the bolt's drive point
// (`drive_world`) and its axis (class y, towards the handle) along `axis`,
// turned from T_world_tool_now by the smallest rotation that does it.
Eigen::Isometry3d EngagedToolPose(const Eigen::Isometry3d& T_world_tool_now,
                                  const Eigen::Vector3d& tool_tip_m,
                                  const Eigen::Vector3d& drive_world, const Eigen::Vector3d& axis,
                                  double gap_m);

}  // namespace democap::synthetic
