// Shared by the emitters (program_emitters.h); not an interface.
#pragma once

#include <string>
#include <vector>

#include "server/robot/program_emitters.h"

namespace democap::robot::internal {

// OK when the track is well formed: joint names, every sample with one
// position per joint, times not decreasing, instructions and segments
// inside the samples. INVALID_ARGUMENT "robot 'kr5': samples[3].position: ...".
Status CheckTrack(const democap::v1::RobotTrack& track);

// The RobotSpec of `track` in `cell`; FAILED_PRECONDITION naming the robot
// and the cell's robots when it has none.
Result<const democap::v1::RobotSpec*> SpecOf(const democap::v1::WorkcellSpec& cell,
                                             const democap::v1::RobotTrack& track);

// Fixed-point with `decimals` digits, "-0.000" written as "0.000".
std::string Fixed(double v, int decimals);

// The instructions issued at each sample, in order.
std::vector<std::vector<const democap::v1::Instruction*>> InstructionsBySample(
    const democap::v1::RobotTrack& track);

// A one-line description of a segment for a comment: "FINE step 2 (...)".
std::string SegmentLabel(const democap::v1::ProgramSegment& segment);

Result<std::vector<EmittedFile>> EmitKrl(const democap::v1::RobotProgram& program,
                                         const democap::v1::WorkcellSpec& cell,
                                         const EmitOptions& options);
Result<std::vector<EmittedFile>> EmitUrScript(const democap::v1::RobotProgram& program,
                                              const democap::v1::WorkcellSpec& cell,
                                              const EmitOptions& options);

}  // namespace democap::robot::internal
