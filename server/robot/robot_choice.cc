#include "server/robot/robot_choice.h"

namespace democap::robot {

std::vector<int> RobotsFor(const WorkcellModel& cell, democap::v1::HandSide hand) {
  const democap::v1::HandRole want =
      hand == democap::v1::HAND_SIDE_LEFT    ? democap::v1::HAND_ROLE_LEFT
      : hand == democap::v1::HAND_SIDE_RIGHT ? democap::v1::HAND_ROLE_RIGHT
                                             : democap::v1::HAND_ROLE_UNSPECIFIED;
  std::vector<int> out;
  for (int i = 0; i < cell.spec.robots_size(); ++i) {
    if (want != democap::v1::HAND_ROLE_UNSPECIFIED && cell.spec.robots(i).hand() == want)
      return {i};
  }
  for (int i = 0; i < cell.spec.robots_size(); ++i) {
    const democap::v1::HandRole r = cell.spec.robots(i).hand();
    if (r == democap::v1::HAND_ROLE_EITHER || r == democap::v1::HAND_ROLE_UNSPECIFIED)
      out.push_back(i);
  }
  if (out.empty()) {
    for (int i = 0; i < cell.spec.robots_size(); ++i) out.push_back(i);
  }
  return out;
}

}  // namespace democap::robot
