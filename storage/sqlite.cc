#include "storage/sqlite.h"

#include <fcntl.h>
#include <unistd.h>

namespace democap::storage::internal {
namespace {

// Long enough to ride out a checkpoint or another process's short write transaction.
constexpr int kBusyTimeoutMs = 5000;

}  // namespace

Code CodeFor(int sqlite_code) {
  switch (sqlite_code & 0xff) {
    case SQLITE_OK:
      return Code::kOk;
    case SQLITE_FULL:
    case SQLITE_NOMEM:
      return Code::kResourceExhausted;
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return Code::kUnavailable;
    case SQLITE_CONSTRAINT:
    case SQLITE_MISMATCH:
    case SQLITE_TOOBIG:
      return Code::kInvalidArgument;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_READONLY:
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return Code::kIoError;
    default:
      return Code::kInternal;
  }
}

Status Error(sqlite3* db, std::string_view what) {
  const char* file = sqlite3_db_filename(db, "main");
  std::string message = file && *file ? std::string(file) + ": " : std::string();
  message.append(what).append(": ").append(sqlite3_errmsg(db));
  return Status(CodeFor(sqlite3_extended_errcode(db)), std::move(message));
}

Status BindError(sqlite3* db, int rc, std::string_view what) {
  const char* file = sqlite3_db_filename(db, "main");
  std::string message = file && *file ? std::string(file) + ": " : std::string();
  message.append("bind ").append(what).append(": ").append(sqlite3_errstr(rc));
  return Status(CodeFor(rc), std::move(message));
}

Status Exec(sqlite3* db, const char* sql) {
  if (sqlite3_exec(db, sql, nullptr, nullptr, nullptr) != SQLITE_OK) return Error(db, sql);
  return Status::Ok();
}

Result<Statement> Prepare(sqlite3* db, std::string_view sql) {
  sqlite3_stmt* stmt = nullptr;
  if (sqlite3_prepare_v3(db, sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT,
                         &stmt, nullptr) != SQLITE_OK) {
    return Error(db, "prepare " + std::string(sql));
  }
  return Statement(stmt);
}

Status CreatePrivateFile(const std::string& path) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd >= 0) {
    ::close(fd);
    return Status::Ok();
  }
  // EEXIST: leave it as it is. Anything else (a missing folder): SQLite's
  // open fails the same way and names the cause.
  return Status::Ok();
}

Result<Connection> OpenConnection(const std::string& path, bool create) {
  sqlite3* raw = nullptr;
  // NOMUTEX: each connection is used by one thread at a time (the writer, or one reader).
  const int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX | (create ? SQLITE_OPEN_CREATE : 0);
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  Connection db(raw);
  if (rc != SQLITE_OK) {
    return Status(CodeFor(rc),
                  path + ": cannot open: " + (db ? sqlite3_errmsg(db.get()) : sqlite3_errstr(rc)));
  }
  sqlite3_extended_result_codes(db.get(), 1);
  sqlite3_busy_timeout(db.get(), kBusyTimeoutMs);
  DEMOCAP_RETURN_IF_ERROR(Exec(db.get(), "PRAGMA foreign_keys=ON"));
  return db;
}

}  // namespace democap::storage::internal
