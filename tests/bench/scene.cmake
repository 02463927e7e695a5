# Included from tests/bench/CMakeLists.txt.
democap_benchmark(bench_scene
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_scene.cc
  DEPS democap_scene)
