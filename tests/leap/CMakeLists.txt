democap_test(leap_json_test
  SOURCES leap_json_test.cc
  DEPS democap_leap
  LABELS leap)
