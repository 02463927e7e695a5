democap_test(check_test SOURCES check_test.cc DEPS democap_common LABELS common)
democap_test(input_text_test SOURCES input_text_test.cc DEPS democap_common LABELS common)
democap_test(flags_test SOURCES flags_test.cc DEPS democap_common LABELS common)
