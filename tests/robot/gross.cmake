# Included from tests/robot/CMakeLists.txt.
democap_test(robot_gross_motion_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/gross_motion_planner_test.cc
  DEPS democap_robot_gross fcl
  LABELS robot)
