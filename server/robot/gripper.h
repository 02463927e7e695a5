// The plan's grasp (palm pose and finger contacts in the part frame) as the
// TCP pose of a parallel gripper (issue 12 item 4; docs/robot.md "Grasp ->
// gripper"): the fingers close along the TCP's y axis, on the line through
// the thumb's contact and the opposing finger's; the TCP's approach (z) is
// the palm normal made perpendicular to that line; the TCP sits midway
// between the two contacts.
#pragma once

#include <Eigen/Geometry>

#include "democap/v1/plan.pb.h"
#include "democap/v1/workcell.pb.h"
#include "server/common/status.h"

namespace democap::robot {

struct GripperGrasp {
  Eigen::Isometry3d T_part_tcp = Eigen::Isometry3d::Identity();
  // The palm -> TCP offset this grasp implies: every palm pose of the step's
  // plan becomes a TCP pose by T_world_tcp = T_world_palm · T_palm_tcp.
  Eigen::Isometry3d T_palm_tcp = Eigen::Isometry3d::Identity();
  double width_m = 0;  // between the two contacts: the closing width
};

// `step` names the step in errors. The opposing finger is the non-thumb
// finger whose contact lies farthest from the thumb's. FailedPrecondition
// when the grasp has no thumb contact or no other finger's (naming the step
// and the fingers it has), or when the width exceeds the gripper's stroke
// (naming the step and both widths in mm); InvalidArgument for a gripper
// other than parallel or a stroke <= 0. Pure; any thread.
Result<GripperGrasp> GraspToGripper(const democap::v1::Grasp& grasp,
                                    const democap::v1::GripperSpec& gripper, int step);

}  // namespace democap::robot
