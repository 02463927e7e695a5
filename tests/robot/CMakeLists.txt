foreach(test kinematics motion)
  democap_test(robot_${test}_test
    SOURCES ${test}_test.cc
    DEPS democap_robot
    LABELS robot)
endforeach()
# A real plan: the airplane demonstrated in-process on the physical scene.
democap_test(robot_compile_test SOURCES compile_test.cc DEPS democap_robot democap_scene
  LABELS robot TIMEOUT 600)
include(${CMAKE_CURRENT_SOURCE_DIR}/gross.cmake)
