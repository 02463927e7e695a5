democap_library(democap_scene
  SOURCES assembly_loader.cc grasp_classifier.cc physics_scene.cc
  DEPS democap_core democap_geometry democap_assembly democap_proto PkgConfig::BULLET Eigen3::Eigen spdlog::spdlog)
