# Included from tests/bench/CMakeLists.txt.
democap_benchmark(bench_point_collider
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_point_collider.cc
  DEPS democap_geometry)
