democap_test(core_test SOURCES core_test.cc hand_mapping_test.cc tick_scheduler_test.cc DEPS democap_core LABELS core)
