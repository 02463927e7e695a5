// Database::Open: the backend is chosen by the form of `path`.
#include "storage/database.h"

#include "storage/pg_database.h"
#include "storage/sqlite_database.h"

namespace democap::storage {

bool IsPostgresUrl(const std::string& path) {
  return path.starts_with("postgresql://") || path.starts_with("postgres://");
}

Database::~Database() = default;

Result<std::unique_ptr<Database>> Database::Open(const std::string& path,
                                                 const DatabaseOptions& options) {
  if (IsPostgresUrl(path)) return PgDatabase::Open(path, options);
  if (options.read_only) {
    return InvalidArgument(path +
                           ": read_only: for a postgresql:// archive (a replica or a SELECT-only "
                           "role), not an SQLite file");
  }
  return SqliteDatabase::Open(path, options);
}

}  // namespace democap::storage
