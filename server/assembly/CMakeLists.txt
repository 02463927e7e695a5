democap_library(democap_assembly
  SOURCES mate_condition.cc and_or_graph.cc and_or_graph_build.cc and_or_graph_export.cc order_state.cc guidance.cc screw_joint.cc
  DEPS democap_proto democap_common Eigen3::Eigen)
