// A loaded workcell (workcell paper §5): the spec as written, the folder its
// paths are relative to, one RobotKinematics per robot and where the
// assembly's world frame (the fixture) sits in the cell. Immutable once
// built (server/robot/workcell_loader.h builds it); shared by every compile,
// any thread.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "democap/v1/workcell.pb.h"
#include "server/robot/kinematics.h"

namespace democap::robot {

struct WorkcellModel {
  democap::v1::WorkcellSpec spec;
  std::string folder;                   // the workcell's folder (spec paths are relative to it)
  std::vector<RobotKinematics> robots;  // spec.robots order
  Eigen::Isometry3d T_cell_fixture = Eigen::Isometry3d::Identity();  // spec.fixture_pose
};

}  // namespace democap::robot
