democap_library(democap_leap
  SOURCES leap_json.cc hand_conversion.cc json_fields.cc
  DEPS democap_proto democap_common nlohmann_json::nlohmann_json Eigen3::Eigen)
