# Included from tests/bench/CMakeLists.txt.
democap_benchmark(bench_scene
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_scene.cc
  DEPS democap_scene)
# A stored capture's ticks through a fresh scene (its own main: DB and session as arguments).
if(DEMOCAP_BUILD_BENCHMARKS)
  add_executable(bench_capture_tick ${CMAKE_CURRENT_LIST_DIR}/bench_capture_tick.cc)
  target_link_libraries(bench_capture_tick PRIVATE democap_scene democap_core democap_storage)
  democap_warnings(bench_capture_tick)
endif()
