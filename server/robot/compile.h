// Compiles an AssemblyPlan (server/analysis/assembly_plan.h) for a workcell
// into a RobotProgram (proto/democap/v1/robot_program.proto; workcell paper
// §5.1, §5.3): per step a gross joint-space move to the approach point, the
// fine motions through the plan's key locations by Jacobian control
// (fine_motion.h), gripper close at the grasp and open at the release, the
// screwing (screwing.h), and back home at the end. docs/robot.md.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>

#include <Eigen/Geometry>

#include "democap/v1/plan.pb.h"
#include "democap/v1/robot_program.pb.h"
#include "server/common/status.h"
#include "server/geometry/mesh.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// T_world_part of `part` as stored in the session's frame at `tick`
// (assembly world frame). ViaPoints and fine motions are relative to a
// reference part at a reference tick:
// T_world_palm = T_world_part(reference_tick) · T_part_palm.
using PartPoseAt = std::function<Result<Eigen::Isometry3d>(const std::string& part, int64_t tick)>;

// Instance name -> its class's mesh in the part frame: what the robot can
// hit of each part during gross motion (every part of the assembly).
using PartMeshes = std::map<std::string, geometry::TriangleMesh>;

// Gross motion (server/robot/gross_scene.h, cspace_planner.h).
struct GrossCompileOptions {
  double time_budget_s = 1.0;  // per gross move (wall): roadmap query, then RRTConnect
  double edge_resolution_rad = 0.02;
  int roadmap_milestones = 300;  // per robot, built once per compile; 0: RRTConnect only
  int roadmap_neighbours = 10;
  uint32_t seed = 2026;
};

// Success: the program with one RobotTrack per robot of `cell` (steps go to
// the robot whose HandRole matches the step's hand, else the first), samples
// every control cycle, instructions and segments in time order, and the
// TrackingReport of the fine motions. Every gross segment (between steps,
// from and to home) is planned in C-space against the workcell's obstacles,
// the table, every part at its stored pose of that moment (the held ones
// attached to the gripper), the other robots and the robot's own links
// (collision_checked, its note says what was checked). Failure:
// - FAILED_PRECONDITION for an unreachable key location (names the step, the
//   key's index, its pose and how far it lies outside the reachable set), a
//   joint limit hit (names the joint), a grasp wider than the stroke (names
//   the step and both widths), tracking error above tolerance (names where),
//   a gross move's start or goal in collision (names the step, the plan
//   step and which link touches what) or no collision-free path within
//   the budget (names the step and the budget);
// - INVALID_ARGUMENT for a malformed plan or bad options (names the field);
// - whatever `part_pose` returns for a part or tick it cannot serve.
// Pure function of its arguments; any thread; `cell` is only read.
Result<democap::v1::RobotProgram> CompileRobotProgram(const democap::v1::AssemblyPlan& plan,
                                                      const WorkcellModel& cell,
                                                      const PartPoseAt& part_pose,
                                                      const PartMeshes& part_meshes,
                                                      const democap::v1::CompileOptions& options,
                                                      const GrossCompileOptions& gross = {});

// The tick of the stored pose a threaded step of `plan` picks its part from
// (its kit pose, compile_threaded.cc): the part's first tick at rest in the
// capture, unless an earlier step moved it (then the step's approach tick).
// The run's insertion references (server/rpc/robot_run.h) use the same.
int64_t ThreadedKitTick(const democap::v1::AssemblyPlan& plan, int step_index,
                        const PartPoseAt& part_pose);

}  // namespace democap::robot
