democap_library(democap_synthetic
  SOURCES hand_model.cc tremor.cc planner.cc live_state.cc demonstrator.cc demonstrator_mapping.cc demonstrator_tasks.cc
  DEPS democap_proto democap_common democap_client_common Eigen3::Eigen)
