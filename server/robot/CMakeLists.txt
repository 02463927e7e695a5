# The compile plans every gross move in C-space (gross_scene.cc), so the
# collision world (FCL) and the planner (OMPL) are part of democap_robot.
democap_library(democap_robot
  SOURCES kinematics.cc gripper.cc fine_motion.cc gross_motion.cc screwing.cc compile.cc compile_fine.cc compile_threaded.cc
    collision_world.cc cspace_planner.cc gross_scene.cc robot_choice.cc
  DEPS democap_proto democap_common democap_geometry democap_analysis Eigen3::Eigen
    urdfdom::urdfdom_model ${orocos_kdl_LIBRARIES} fcl ${OMPL_LIBRARIES})
target_include_directories(democap_robot SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS}
  ${OMPL_INCLUDE_DIRS})
include(${CMAKE_CURRENT_SOURCE_DIR}/gross.cmake)
