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
