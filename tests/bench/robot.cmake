# Included from tests/bench/CMakeLists.txt. The airplane's plan comes from the
# scripted demonstration helpers of the tests (gtest for their checks).
democap_benchmark(bench_robot
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_robot.cc
  DEPS democap_robot democap_scene GTest::gtest)
