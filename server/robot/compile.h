// Compiles an AssemblyPlan (server/analysis/assembly_plan.h) for a workcell
// into a RobotProgram (proto/democap/v1/robot_program.proto; workcell paper
// §5.1, §5.3): per step a gross joint-space move to the approach point, the
// fine motions through the plan's key locations by Jacobian control
// (fine_motion.h), gripper close at the grasp and open at the release, the
// screwing (screwing.h), and back home at the end. docs/robot.md.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include <Eigen/Geometry>

#include "democap/v1/plan.pb.h"
#include "democap/v1/robot_program.pb.h"
#include "server/common/status.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// T_world_part of `part` as stored in the session's frame at `tick`
// (assembly world frame). ViaPoints and fine motions are relative to a
// reference part at a reference tick:
// T_world_palm = T_world_part(reference_tick) · T_part_palm.
using PartPoseAt = std::function<Result<Eigen::Isometry3d>(const std::string& part, int64_t tick)>;

// Success: the program with one RobotTrack per robot of `cell` (steps go to
// the robot whose HandRole matches the step's hand, else the first), samples
// every control cycle, instructions and segments in time order, and the
// TrackingReport of the fine motions. Failure:
// - FAILED_PRECONDITION for an unreachable key location (names the step, the
//   key's index, its pose and how far it lies outside the reachable set), a
//   joint limit hit (names the joint), a grasp wider than the stroke (names
//   the step and both widths), tracking error above tolerance (names where);
// - INVALID_ARGUMENT for a malformed plan or bad options (names the field);
// - whatever `part_pose` returns for a part or tick it cannot serve.
// Pure function of its arguments; any thread; `cell` is only read.
Result<democap::v1::RobotProgram> CompileRobotProgram(const democap::v1::AssemblyPlan& plan,
                                                      const WorkcellModel& cell,
                                                      const PartPoseAt& part_pose,
                                                      const democap::v1::CompileOptions& options);

}  // namespace democap::robot
