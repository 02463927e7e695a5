// Proof by execution (issue 13 item 4; docs/robot-run.md): a stored
// session's plan compiled for a workcell and the program executed in a new
// stored session of the physics scene (scene_robots.h), whose grasp, mate,
// order and screw rules decide what the robot assembled. Internal to
// server/rpc.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>

#include <Eigen/Geometry>

#include "democap/v1/plan.pb.h"
#include "democap/v1/robot_program.pb.h"
#include "server/common/status.h"
#include "server/core/session_manager.h"
#include "server/robot/workcell_loader.h"

namespace democap::rpc {

// What the compile took from the capture for a step's assembling motion
// (world frame): the mating part where the program's motion into the mate
// aims, and the moving part where the program's grasp took it. A threaded
// step: the mate's part A at the screwing's first tick, the moving part in
// its kit at robot::ThreadedKitTick (compile_threaded.cc); any other: the
// mating part on the tick before the mate was made (compile_fine.cc
// EndAtMate), the moving part at the grasp's tick (compile.cc Hold). A
// run's controller compares the run's parts with them (scene_robots.h
// InsertionModel).
struct InsertionReference {
  std::string mating_part, moving_part;
  Eigen::Isometry3d T_world_mating = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_world_moving_at_grasp = Eigen::Isometry3d::Identity();
};

struct CompiledProgram {
  std::shared_ptr<const robot::WorkcellModel> cell;
  democap::v1::AssemblyPlan plan;
  democap::v1::RobotProgram program;             // session_id, assembly and workcell set
  std::map<int, InsertionReference> insertions;  // by PlanStepRecord.index
};

// The references of every step of `plan` from the stored part
// poses (T_world_part of a part at a tick); the compile's own errors name a
// pose it could not find, so one missing here leaves its step out.
std::map<int, InsertionReference> InsertionReferences(
    const democap::v1::AssemblyPlan& plan,
    const std::function<Result<Eigen::Isometry3d>(const std::string&, int64_t)>& poses);

// WorkcellService.CompileRobotProgram's work (workcell_service.cc): its
// statuses are docs/robot-program.md's.
Result<CompiledProgram> CompileStored(core::SessionManager* m, const robot::WorkcellCatalog& cells,
                                      const democap::v1::CompileRobotProgramRequest& request);

// Bad run settings are INVALID_ARGUMENT naming the field, the compile's
// errors pass through, a test offset IK cannot follow is FAILED_PRECONDITION
// naming the sample. Runs on the caller's thread: offline as fast as it
// goes, or (`realtime`) paced at the tick as a live session viewers can
// subscribe to. The run's session is stored ENDED (FAILED if storage
// failed, with that error returned).
Result<democap::v1::RobotRunReport> RunStoredProgram(
    core::SessionManager* m, const robot::WorkcellCatalog& cells,
    const democap::v1::RunRobotProgramRequest& request);

// The test hook FineSegmentOffset: the TCP of step `offset.step`'s first
// FINE sample through the end of its last DEPART moved by offset_m (cell
// frame), ramped linearly in over the first and out over the last
// min(50, n / 4) samples, each re-solved by IK from the previous; the
// velocities of the changed samples recomputed. INVALID_ARGUMENT for a step
// no track executes or an offset beyond 5 cm; FAILED_PRECONDITION naming
// the sample where IK fails.
Status OffsetFineSegment(const robot::WorkcellModel& cell,
                         const democap::v1::FineSegmentOffset& offset,
                         democap::v1::RobotProgram* program);

}  // namespace democap::rpc
