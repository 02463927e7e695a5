# Included from tests/bench/CMakeLists.txt.
democap_benchmark(bench_gross_motion
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_gross_motion.cc
  DEPS democap_robot_gross)
