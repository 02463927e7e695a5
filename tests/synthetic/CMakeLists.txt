democap_test(synthetic_hand_test SOURCES hand_model_test.cc planner_test.cc
  DEPS democap_synthetic democap_core democap_scene LABELS synthetic)
democap_test(synthetic_e2e_test SOURCES synthetic_e2e_test.cc
  DEPS democap_synthetic democap_rpc democap_leap SQLite::SQLite3 LABELS synthetic TIMEOUT 600 SERIAL)
democap_test(synthetic_orders_test SOURCES synthetic_orders_test.cc
  DEPS democap_synthetic democap_rpc democap_leap SQLite::SQLite3 LABELS synthetic TIMEOUT 600 SERIAL)
democap_test(replay_load_test SOURCES replay_load_test.cc ../bench/replay_load.cc
  DEPS democap_synthetic democap_rpc democap_leap SQLite::SQLite3 LABELS synthetic TIMEOUT 600 SERIAL)
democap_test(reach_e2e_test SOURCES reach_e2e_test.cc
  DEPS democap_synthetic democap_rpc democap_leap SQLite::SQLite3 LABELS synthetic TIMEOUT 300 SERIAL)
