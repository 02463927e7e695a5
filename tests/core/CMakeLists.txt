democap_test(core_test SOURCES core_test.cc DEPS democap_core)
