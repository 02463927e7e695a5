// Reading and checking a workcell spec (proto/democap/v1/workcell.proto;
// workcell paper §5): `<folder>/workcell.textproto` in protobuf text format,
// every field checked and the defaults filled in, without loading the robots'
// kinematics (server/robot/workcell_loader.h does that). docs/robot.md and
// docs/robot-program.md describe the fields.
#pragma once

#include <string>

#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"

namespace democap::robot {

// Defaults for fields left 0. The paper gives no figures for them (§5.1 says
// only that the tool velocity is limited per robot and the joints are sampled
// at the robot's control cycle); 4 ms is a KUKA KR C4 interpolation cycle
// (its RSI runs at 4 ms), the speed and acceleration are cautious teaching
// values well inside a KR5's.
inline constexpr double kDefaultControlCycleS = 0.004;
inline constexpr double kDefaultMaxToolSpeedMS = 0.25;
inline constexpr double kDefaultMaxToolAccelMS2 = 1.0;
inline constexpr char kWorkcellFile[] = "workcell.textproto";

// Parses `folder`/workcell.textproto. NOT_FOUND when it cannot be opened;
// INVALID_ARGUMENT "<folder name>/workcell.textproto: line L, column C: ..."
// when it does not parse. Does not check the fields.
Result<democap::v1::WorkcellSpec> ReadWorkcellSpec(const std::string& folder);

// Checks `spec` and returns it with the defaults filled in: the name (the
// folder's name when empty), control cycle, tool speed and acceleration (the
// cell's, and each robot's 0 from the cell's), the language (JSON), the
// gripper kind (parallel), the orientations of poses given without one
// (identity). INVALID_ARGUMENT naming `file`, the field path and the cause,
// e.g. "kr5-cell/workcell.textproto: robots[0].urdf: file 'x.urdf' not found":
// no robot, a name missing or defined twice, a pose not finite or its
// quaternion not of unit norm, a speed, acceleration or cycle not positive,
// a stroke not positive, a URDF or obstacle mesh missing (or a mesh that
// does not load), an obstacle without a shape or with a box extent not
// positive, a controller sign other than ±1. Counts that need the robot's
// joints (home_rad, the controller table) are checked by the loader.
// Reads only the files the spec names; any thread.
Result<democap::v1::WorkcellSpec> CheckWorkcellSpec(democap::v1::WorkcellSpec spec,
                                                    const std::string& folder,
                                                    const std::string& file);

}  // namespace democap::robot
