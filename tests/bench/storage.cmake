# Included from tests/bench/CMakeLists.txt.
democap_benchmark(bench_storage
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/bench_storage.cc
  DEPS democap_storage democap_pg_test_server)
