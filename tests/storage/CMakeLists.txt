democap_test(storage_test
  SOURCES database_test.cc fault_test.cc query_test.cc schema_test.cc
  DEPS democap_storage
  LABELS storage)
democap_test(storage_audit_test SOURCES audit_test.cc DEPS democap_storage SQLite::SQLite3 LABELS storage)
democap_test(storage_backend_test SOURCES backend_test.cc
  DEPS democap_storage democap_pg_test_server LABELS storage)
democap_test(storage_sync_test SOURCES sync_test.cc
  DEPS democap_storage democap_pg_test_server SQLite::SQLite3 LABELS storage)
