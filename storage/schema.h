// Internal to storage/: the SQL schema as an ordered list of migrations.
#pragma once

#include <sqlite3.h>

#include <span>
#include <string_view>

#include "server/common/status.h"
#include "storage/database.h"

namespace democap::storage::internal {

// Migration i (0-based) takes the schema from version i to i + 1. Append only: a step, once
// released, never changes.
std::span<const std::string_view> Migrations();

// The version a database has after Open(): Migrations().size().
int SchemaVersion();

// Brings db to version steps.size(), each step in its own IMMEDIATE transaction together with
// the update of schema_version, so a failed or interrupted step leaves the previous version
// intact. Fails with kFailedPrecondition for a database newer than `steps`.
Status Migrate(sqlite3* db, std::span<const std::string_view> steps);

// The version recorded in schema_version; 0 for a database without one.
Result<int> ReadSchemaVersion(sqlite3* db);

// 'live', 'ended', 'interrupted', 'failed': the sessions.status column.
const char* StatusText(SessionStatus status);
bool ParseStatusText(std::string_view text, SessionStatus* status);

}  // namespace democap::storage::internal
