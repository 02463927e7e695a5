// Proof by execution (issue 13 item 4; docs/robot-run.md): a stored
// session's plan compiled for a workcell and the program executed in a new
// stored session of the physics scene (scene_robots.h), whose grasp, mate,
// order and screw rules decide what the robot assembled. Internal to
// server/rpc.
#pragma once

#include <memory>

#include "democap/v1/plan.pb.h"
#include "democap/v1/robot_program.pb.h"
#include "server/common/status.h"
#include "server/core/session_manager.h"
#include "server/robot/workcell_loader.h"

namespace democap::rpc {

struct CompiledProgram {
  std::shared_ptr<const robot::WorkcellModel> cell;
  democap::v1::AssemblyPlan plan;
  democap::v1::RobotProgram program;  // session_id, assembly and workcell set
};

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
