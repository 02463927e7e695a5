# Tests of the workcell spec, loader, emitters and service (issue 12, items
# 1, 8, 9), included from tests/CMakeLists.txt; label robot.
democap_test(workcell_spec_test SOURCES robot/workcell_spec_test.cc
  DEPS democap_workcell_spec LABELS robot)
democap_test(program_emitters_test SOURCES robot/program_emitters_test.cc
  DEPS democap_robot_emit LABELS robot)
