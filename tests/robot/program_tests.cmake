# Tests of the workcell spec, loader, emitters and service (issue 12, items
# 1, 8, 9), included from tests/CMakeLists.txt; label robot.
democap_test(workcell_spec_test SOURCES robot/workcell_spec_test.cc
  DEPS democap_workcell_spec LABELS robot)
democap_test(program_emitters_test SOURCES robot/program_emitters_test.cc
  DEPS democap_robot_emit LABELS robot)
democap_test(workcell_loader_test SOURCES robot/workcell_loader_test.cc
  DEPS democap_workcells LABELS robot)
democap_test(robot_program_e2e_test SOURCES robot/robot_program_e2e_test.cc
  DEPS democap_rpc democap_leap democap_synthetic democap_workcell_spec democap_robot_emit
    SQLite::SQLite3
  LABELS robot e2e TIMEOUT 600 SERIAL)
add_dependencies(robot_program_e2e_test democap)
democap_test(robot_run_e2e_test SOURCES robot/robot_run_e2e_test.cc
  DEPS democap_rpc democap_leap democap_synthetic democap_workcell_spec SQLite::SQLite3
  LABELS robot e2e TIMEOUT 900 SERIAL)
add_dependencies(robot_run_e2e_test democap)
# Two robots (kr5-dual) from a two-handed synthetic capture (issue 13).
democap_test(robot_dual_e2e_test SOURCES robot/robot_dual_e2e_test.cc
  DEPS democap_rpc democap_leap democap_synthetic democap_workcell_spec democap_workcells fcl
    SQLite::SQLite3
  LABELS robot e2e TIMEOUT 900 SERIAL)

# Not a test: the reach study that chose kr5-cell's placement (docs/robot.md
# "kr5-cell"); built on demand (cmake --build build --target robot_reach_study).
add_executable(robot_reach_study EXCLUDE_FROM_ALL robot/reach_study.cc)
target_link_libraries(robot_reach_study PRIVATE democap_rpc democap_synthetic democap_workcells
  democap_workcell_spec democap_robot)
target_compile_definitions(robot_reach_study PRIVATE DEMOCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
democap_warnings(robot_reach_study)
# Robot–robot contact found by the run's engine: hand-made kr5-dual programs (issue 13).
democap_test(robot_contact_test SOURCES robot/robot_contact_test.cc
  DEPS democap_rpc democap_workcells fcl LABELS robot TIMEOUT 300)
