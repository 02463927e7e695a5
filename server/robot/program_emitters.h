// Writing a RobotProgram (proto/democap/v1/robot_program.proto) in a robot's
// language (workcell paper §5.3: "the robot joint angle trajectories are
// translated into the robot's programming language", the gripper "by a call
// to either the open or close gripper subroutines"). JSON (proto3 JSON), CSV
// (t, q1..qn per robot), KUKA KRL (.src + .dat) and Universal Robots
// URScript. The conventions of each, and the KR5's controller table, are in
// docs/robot-program.md. An emitter that cannot express a program returns
// FAILED_PRECONDITION naming why instead of writing a wrong one.
//
// Pure functions of their arguments; any thread.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "democap/v1/robot_program.pb.h"
#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"

namespace democap::robot {

// One output file: its name (no folder) and its bytes.
struct EmittedFile {
  std::string name;
  std::string contents;
};

struct EmitOptions {
  // KRL and URScript: one motion every `stride` samples, plus always the
  // first and last sample, each segment's first and last and every
  // instruction's sample (MotionSamples). 1: every control cycle.
  int stride = 1;
};

// Every file of `program` in `language` (JSON when unspecified): JSON
// "program.json"; CSV "<robot>.csv" per robot; KRL "<module>.src" and
// "<module>.dat" per robot; URScript "<robot>.script" (one robot only).
// `cell` supplies each robot's controller table (RobotSpec
// controller_offset_rad, controller_sign), found by RobotTrack.robot.
// INVALID_ARGUMENT for a malformed program (names the robot and field) or
// options; FAILED_PRECONDITION when the language cannot express it (names
// the robot and why).
Result<std::vector<EmittedFile>> EmitProgram(const democap::v1::RobotProgram& program,
                                             const democap::v1::WorkcellSpec& cell,
                                             democap::v1::ProgramLanguage language,
                                             const EmitOptions& options = {});

// "json", "csv", "krl", "urscript" (and the enum's names); INVALID_ARGUMENT
// listing them otherwise.
Result<democap::v1::ProgramLanguage> ParseProgramLanguage(const std::string& name);
std::string ProgramLanguageName(democap::v1::ProgramLanguage language);

// The samples KRL and URScript carry as motions, increasing (see EmitOptions).
std::vector<int64_t> MotionSamples(const democap::v1::RobotTrack& track, int stride);

// The controller's axis values of URDF joint values q: sign_i · q_i +
// offset_i (radians; an empty table is the identity). INVALID_ARGUMENT
// naming the field when the table's size is neither 0 nor q's.
Result<std::vector<double>> ControllerAxes(const democap::v1::RobotSpec& robot,
                                           const std::vector<double>& q);

}  // namespace democap::robot
