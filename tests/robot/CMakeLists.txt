foreach(test kinematics motion)
  democap_test(robot_${test}_test
    SOURCES ${test}_test.cc
    DEPS democap_robot
    LABELS robot)
endforeach()
include(${CMAKE_CURRENT_SOURCE_DIR}/gross.cmake)
