// Which robots of a workcell may do a step (issue 13 item 3): internal to
// compile.cc.
#pragma once

#include <vector>

#include "democap/v1/hand.pb.h"
#include "server/robot/workcell_model.h"

namespace democap::robot {

// The robot standing for `hand` (HandRole LEFT/RIGHT), else those allowed
// either hand (EITHER or UNSPECIFIED), else all; spec.robots indices.
std::vector<int> RobotsFor(const WorkcellModel& cell, democap::v1::HandSide hand);

}  // namespace democap::robot
