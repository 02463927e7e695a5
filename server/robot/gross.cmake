# Included from server/robot/CMakeLists.txt: collision world (FCL) and the
# C-space gross-motion planner (OMPL), issue 13 items 1-2.
democap_library(democap_robot_gross
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/collision_world.cc ${CMAKE_CURRENT_LIST_DIR}/cspace_planner.cc
  DEPS democap_robot fcl ${OMPL_LIBRARIES})
target_include_directories(democap_robot_gross SYSTEM PRIVATE ${OMPL_INCLUDE_DIRS})
