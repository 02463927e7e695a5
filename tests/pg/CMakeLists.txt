# democap_pg_test_server: a real PostgreSQL for the tests (pg_server.h).
find_package(PostgreSQL REQUIRED)
add_library(democap_pg_test_server STATIC pg_server.cc)
target_include_directories(democap_pg_test_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(democap_pg_test_server PUBLIC PostgreSQL::PostgreSQL)
add_executable(democap-test-pg pg_shell.cc)
target_link_libraries(democap-test-pg PRIVATE democap_pg_test_server)
democap_warnings(democap-test-pg)
# `democap session list` over a 10,000-session archive through the server and the CLI (a bench,
# not a test: docs/benchmarks.md "Storage on PostgreSQL").
add_executable(democap-list-archive-bench list_archive_bench.cc)
target_link_libraries(democap-list-archive-bench PRIVATE democap_pg_test_server democap_storage democap_proto)
target_compile_definitions(democap-list-archive-bench PRIVATE DEMOCAP_BINARY_DIR="${PROJECT_BINARY_DIR}")
democap_warnings(democap-list-archive-bench)
add_dependencies(democap-list-archive-bench democap-server democap)
