# democap_storage: the store (storage/database.h), SQLite or PostgreSQL; no protobuf, records
# are blobs.
find_package(PostgreSQL REQUIRED)
democap_library(democap_storage
  SOURCES database.cc schema.cc sqlite.cc sqlite_database.cc writer.cc audit.cc
          pg.cc pg_schema.cc pg_database.cc pg_writer.cc pg_audit.cc sync.cc
  DEPS democap_common SQLite::SQLite3 PostgreSQL::PostgreSQL spdlog::spdlog Threads::Threads)
