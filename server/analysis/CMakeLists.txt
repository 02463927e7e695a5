democap_library(democap_analysis
  SOURCES lowpass_filter.cc arc_length.cc key_locations.cc segmentation.cc contact_points.cc
    assembly_plan.cc
  DEPS democap_proto democap_common democap_proto_json democap_assembly Eigen3::Eigen)
