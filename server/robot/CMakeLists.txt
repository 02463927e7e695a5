democap_library(democap_robot
  SOURCES kinematics.cc gripper.cc fine_motion.cc gross_motion.cc screwing.cc compile.cc
  DEPS democap_proto democap_common democap_geometry democap_analysis Eigen3::Eigen
    urdfdom::urdfdom_model ${orocos_kdl_LIBRARIES})
target_include_directories(democap_robot SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
include(${CMAKE_CURRENT_SOURCE_DIR}/gross.cmake)
