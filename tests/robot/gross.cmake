# Included from tests/robot/CMakeLists.txt.
democap_test(robot_gross_motion_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/gross_motion_planner_test.cc
  DEPS democap_robot_gross fcl
  LABELS robot)
# The compile's gross segments (airplane, kr5-cell and its variants).
democap_test(robot_gross_compile_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/gross_compile_test.cc
  DEPS democap_robot democap_scene democap_workcells fcl
  LABELS robot TIMEOUT 600)
