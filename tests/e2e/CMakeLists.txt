set(e2e_deps democap_rpc democap_leap SQLite::SQLite3)
democap_test(capture_path_test SOURCES capture_path_test.cc DEPS ${e2e_deps} LABELS e2e SERIAL)
democap_test(bad_input_test SOURCES bad_input_test.cc DEPS ${e2e_deps} LABELS e2e)
democap_test(crash_test SOURCES crash_test.cc DEPS ${e2e_deps} LABELS e2e)
add_dependencies(crash_test democap-server)
democap_test(scene_e2e_test SOURCES scene_e2e_test.cc DEPS ${e2e_deps} LABELS e2e)
democap_test(airplane_e2e_test SOURCES airplane_e2e_test.cc DEPS ${e2e_deps} democap_scene LABELS e2e)
democap_test(plan_e2e_test SOURCES plan_e2e_test.cc
  DEPS ${e2e_deps} democap_synthetic nlohmann_json::nlohmann_json LABELS e2e TIMEOUT 600 SERIAL)
