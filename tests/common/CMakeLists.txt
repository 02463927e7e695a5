democap_test(check_test SOURCES check_test.cc DEPS democap_common LABELS common)
