# democap_pg_test_server: a real PostgreSQL for the tests (pg_server.h).
find_package(PostgreSQL REQUIRED)
add_library(democap_pg_test_server STATIC pg_server.cc)
target_include_directories(democap_pg_test_server PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(democap_pg_test_server PUBLIC PostgreSQL::PostgreSQL)
