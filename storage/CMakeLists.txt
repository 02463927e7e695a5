# democap_storage: the SQLite store (storage/database.h); no protobuf, records are blobs.
democap_library(democap_storage
  SOURCES database.cc schema.cc sqlite.cc writer.cc audit.cc
  DEPS democap_common SQLite::SQLite3 spdlog::spdlog Threads::Threads)
