// Internal to storage/: RAII handles and Status conversion for the SQLite C API.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <initializer_list>
#include <memory>
#include <string>
#include <string_view>

#include "server/common/status.h"

namespace democap::storage::internal {

struct ConnectionCloser {
  void operator()(sqlite3* db) const { sqlite3_close_v2(db); }
};
using Connection = std::unique_ptr<sqlite3, ConnectionCloser>;

struct StatementFinalizer {
  void operator()(sqlite3_stmt* stmt) const { sqlite3_finalize(stmt); }
};
using Statement = std::unique_ptr<sqlite3_stmt, StatementFinalizer>;

// Maps an SQLite result code: FULL -> kResourceExhausted, BUSY/LOCKED -> kUnavailable,
// CONSTRAINT -> kInvalidArgument, I/O, permission and file-format errors -> kIoError.
Code CodeFor(int sqlite_code);

// "<path>: <what>: <SQLite's message for the last call on db>".
Status Error(sqlite3* db, std::string_view what);

// "<path>: bind <what>: <SQLite's text for rc>", for a failed sqlite3_bind_* (SQLITE_RANGE,
// SQLITE_TOOBIG: kInvalidArgument; SQLITE_NOMEM: kResourceExhausted).
Status BindError(sqlite3* db, int rc, std::string_view what);

// The first of a statement's bind results that is not SQLITE_OK; SQLITE_OK if all succeeded.
// (A braced list is evaluated left to right, so the binds run in order.)
inline int Binds(std::initializer_list<int> results) {
  for (int rc : results)
    if (rc != SQLITE_OK) return rc;
  return SQLITE_OK;
}

// Runs one or more statements that return no rows of interest.
Status Exec(sqlite3* db, const char* sql);

// A statement meant to be reset and reused for the connection's lifetime.
Result<Statement> Prepare(sqlite3* db, std::string_view sql);

// Opens `path` read-write (creating it if `create`), with extended result codes, a busy
// timeout and foreign keys on. Errors name the path.
Result<Connection> OpenConnection(const std::string& path, bool create);

// Creates an empty file mode 600 at `path` if there is none; leaves an
// existing file alone. Always OK: a failure is SQLite's open's to report.
Status CreatePrivateFile(const std::string& path);

// Resets and clears bindings of a reused statement when it goes out of scope, so that a
// statement never holds a read snapshot or a dangling SQLITE_STATIC binding afterwards.
class ScopedReset {
 public:
  explicit ScopedReset(sqlite3_stmt* stmt) : stmt_(stmt) {}
  ~ScopedReset() {
    sqlite3_reset(stmt_);
    sqlite3_clear_bindings(stmt_);
  }
  ScopedReset(const ScopedReset&) = delete;
  ScopedReset& operator=(const ScopedReset&) = delete;

 private:
  sqlite3_stmt* stmt_;
};

// Binds a blob or text without copying: the bytes must outlive the step.
inline int BindBlob(sqlite3_stmt* stmt, int index, std::string_view bytes) {
  // A non-null pointer so that an empty blob is stored as x'' rather than NULL.
  return sqlite3_bind_blob64(stmt, index, bytes.empty() ? "" : bytes.data(), bytes.size(),
                             SQLITE_STATIC);
}
inline int BindText(sqlite3_stmt* stmt, int index, std::string_view text) {
  return sqlite3_bind_text64(stmt, index, text.data(), text.size(), SQLITE_STATIC, SQLITE_UTF8);
}

// Copies column `index` (blob or text) of the current row into `out`, reusing its capacity.
inline void ColumnBytes(sqlite3_stmt* stmt, int index, std::string* out) {
  const void* bytes = sqlite3_column_blob(stmt, index);
  out->assign(static_cast<const char*>(bytes), bytes ? sqlite3_column_bytes(stmt, index) : 0);
}
inline std::string ColumnBytes(sqlite3_stmt* stmt, int index) {
  std::string out;
  ColumnBytes(stmt, index, &out);
  return out;
}

}  // namespace democap::storage::internal
