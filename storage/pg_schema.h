// Internal to storage/: the PostgreSQL schema (docs/storage.md, "PostgreSQL"), its migrations
// and the frames partitions.
#pragma once

#include <libpq-fe.h>

#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "server/common/status.h"

namespace democap::storage::internal {

// Sessions per frames partition: frames is partitioned by range of session id.
inline constexpr int64_t kSessionsPerPartition = 1000;

// Migration i takes the PostgreSQL schema from version i to i + 1 (its own numbering: the
// SQLite file's schema_version is a different sequence). Append only.
std::span<const std::string_view> PgMigrations();

// Brings the database at `where` to PgMigrations().size() under an advisory lock (two servers
// opening one new database do not both run a step), each step in one transaction with its
// schema_version update. kFailedPrecondition for a newer schema.
Status PgMigrate(PGconn* conn, const std::string& where);

// For a read-only open: OK if the database's schema is exactly PgMigrations().size(), which it
// checks without writing; kFailedPrecondition naming both versions (or the missing schema)
// otherwise.
Status PgCheckSchema(PGconn* conn, const std::string& where);

// Creates the frames partition holding `session` if it does not exist yet (idempotent, safe
// against another server doing the same).
Status PgEnsurePartition(PGconn* conn, const std::string& where, int64_t session);

}  // namespace democap::storage::internal
