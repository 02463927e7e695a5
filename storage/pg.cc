#include "storage/pg.h"

#include <endian.h>

#include <utility>

namespace democap::storage::internal {
namespace {

// Type OIDs of pg_type (stable across versions).
constexpr Oid kBoolOid = 16, kByteaOid = 17, kInt8Oid = 20, kInt4Oid = 23, kTextOid = 25;

// libpq's messages end with a newline and may span lines ("...failed: Connection refused\n\tIs
// the server running..."): one line, for a log or a gRPC status.
std::string Trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  for (size_t i = 0; (i = s.find('\n', i)) != std::string::npos;) {
    size_t end = i + 1;
    while (end < s.size() && (s[end] == '\t' || s[end] == ' ')) ++end;
    s.replace(i, end - i, " ");
  }
  return s;
}

}  // namespace

Result<std::string> RedactedUrl(const std::string& url) {
  char* error = nullptr;
  PQconninfoOption* options = PQconninfoParse(url.c_str(), &error);
  if (!options) {
    std::string cause = error ? Trim(error) : "cannot parse";
    PQfreemem(error);
    return InvalidArgument("--db: not a valid postgresql:// URL: " + cause);
  }
  std::string user, host, port, dbname;
  for (PQconninfoOption* o = options; o->keyword; ++o) {
    if (!o->val) continue;
    const std::string_view key = o->keyword;
    if (key == "user") user = o->val;
    if (key == "host") host = o->val;
    if (key == "port") port = o->val;
    if (key == "dbname") dbname = o->val;
  }
  PQconninfoFree(options);
  std::string out = "postgresql://";
  if (!user.empty()) out += user + "@";
  out += host.empty() ? "localhost" : host;
  if (!port.empty()) out += ":" + port;
  return out + "/" + dbname;
}

Result<PgConn> PgConnect(const std::string& url, const std::string& redacted, int connect_timeout) {
  const char* keys[] = {"dbname", "connect_timeout", "application_name", nullptr};
  const std::string timeout = std::to_string(connect_timeout);
  // expand_dbname: the URL's own parameters (connect_timeout included) win over these.
  const char* values[] = {url.c_str(), timeout.c_str(), "democap-server", nullptr};
  PgConn conn(PQconnectdbParams(keys, values, /*expand_dbname=*/1));
  if (!conn) return Status(Code::kResourceExhausted, redacted + ": cannot connect: out of memory");
  if (PQstatus(conn.get()) != CONNECTION_OK) {
    return Status(Code::kUnavailable,
                  redacted + ": cannot connect: " + Trim(PQerrorMessage(conn.get())));
  }
  // Notices ("relation already exists, skipping") are not errors: not for stderr.
  PQsetNoticeProcessor(
      conn.get(), [](void*, const char*) {}, nullptr);
  if (PQserverVersion(conn.get()) < 120000) {
    return FailedPrecondition(redacted + ": PostgreSQL " +
                              std::to_string(PQserverVersion(conn.get())) +
                              " is older than 12, the first with foreign keys on partitions");
  }
  return conn;
}

Code PgCodeFor(const char* sqlstate) {
  if (!sqlstate || !*sqlstate) return Code::kUnavailable;
  const std::string_view s = sqlstate;
  if (s.starts_with("23") || s.starts_with("22")) return Code::kInvalidArgument;
  if (s.starts_with("53")) return Code::kResourceExhausted;
  if (s.starts_with("08") || s.starts_with("57P")) return Code::kUnavailable;
  if (s.starts_with("58")) return Code::kIoError;
  return Code::kInternal;
}

Status PgError(PGconn* conn, const PGresult* result, std::string_view where,
               std::string_view what) {
  const char* state = result ? PQresultErrorField(result, PG_DIAG_SQLSTATE) : nullptr;
  std::string message = result ? PQresultErrorMessage(result) : "";
  if (message.empty()) message = PQerrorMessage(conn);
  std::string text(where);
  text.append(": ").append(what).append(": ").append(Trim(std::move(message)));
  return Status(PgCodeFor(state), std::move(text));
}

PgParams& PgParams::Add(unsigned oid, std::string bytes, bool null) {
  lengths_.push_back(static_cast<int>(bytes.size()));
  storage_.push_back(std::move(bytes));
  values_.push_back(nullptr);
  null_.push_back(null);
  types_.push_back(oid);
  formats_.push_back(1);
  return *this;
}

PgParams& PgParams::Int64(int64_t v) {
  const uint64_t be = htobe64(static_cast<uint64_t>(v));
  return Add(kInt8Oid, std::string(reinterpret_cast<const char*>(&be), 8));
}
PgParams& PgParams::Int32(int32_t v) {
  const uint32_t be = htobe32(static_cast<uint32_t>(v));
  return Add(kInt4Oid, std::string(reinterpret_cast<const char*>(&be), 4));
}
PgParams& PgParams::Bool(bool v) { return Add(kBoolOid, std::string(1, v ? '\1' : '\0')); }
PgParams& PgParams::Bytes(std::string_view v) { return Add(kByteaOid, std::string(v)); }
PgParams& PgParams::Text(std::string_view v) { return Add(kTextOid, std::string(v)); }
PgParams& PgParams::Null(unsigned oid) { return Add(oid, std::string(), /*null=*/true); }

const char* const* PgParams::values() {
  // Pointers taken last: storage_ no longer moves.
  for (size_t i = 0; i < storage_.size(); ++i) values_[i] = null_[i] ? nullptr : storage_[i].data();
  return values_.data();
}

Result<PgResult> PgExec(PGconn* conn, std::string_view where, const std::string& sql,
                        PgParams params) {
  PgResult r(PQexecParams(conn, sql.c_str(), params.size(), params.types(), params.values(),
                          params.lengths(), params.formats(), /*resultFormat=*/1));
  const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) return PgError(conn, r.get(), where, sql);
  return r;
}

Status PgExecScript(PGconn* conn, std::string_view where, const std::string& sql) {
  PgResult r(PQexec(conn, sql.c_str()));
  const ExecStatusType st = r ? PQresultStatus(r.get()) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) {
    return PgError(conn, r.get(), where, sql.size() > 80 ? sql.substr(0, 80) + "..." : sql);
  }
  return Status::Ok();
}

int64_t PgInt64(const PGresult* r, int row, int col) {
  uint64_t be;
  std::memcpy(&be, PQgetvalue(r, row, col), 8);
  return static_cast<int64_t>(be64toh(be));
}
int32_t PgInt32(const PGresult* r, int row, int col) {
  uint32_t be;
  std::memcpy(&be, PQgetvalue(r, row, col), 4);
  return static_cast<int32_t>(be32toh(be));
}
bool PgBool(const PGresult* r, int row, int col) { return PQgetvalue(r, row, col)[0] != 0; }
std::string_view PgBytes(const PGresult* r, int row, int col) {
  return std::string_view(PQgetvalue(r, row, col), PQgetlength(r, row, col));
}

PgCopyBuffer::PgCopyBuffer() {
  static const char kHeader[] = "PGCOPY\n\377\r\n";  // 11 bytes with its NUL
  Raw(kHeader, 11);
  const uint32_t zero = 0;
  Raw(&zero, 4);  // flags
  Raw(&zero, 4);  // header extension length
}
void PgCopyBuffer::Row(int16_t fields) {
  const uint16_t be = htobe16(static_cast<uint16_t>(fields));
  Raw(&be, 2);
  ++rows_;
}
void PgCopyBuffer::Int64(int64_t v) {
  const uint32_t len = htobe32(8);
  const uint64_t be = htobe64(static_cast<uint64_t>(v));
  Raw(&len, 4);
  Raw(&be, 8);
}
void PgCopyBuffer::Int32(int32_t v) {
  const uint32_t len = htobe32(4);
  const uint32_t be = htobe32(static_cast<uint32_t>(v));
  Raw(&len, 4);
  Raw(&be, 4);
}
void PgCopyBuffer::Bool(bool v) {
  const uint32_t len = htobe32(1);
  const char b = v ? 1 : 0;
  Raw(&len, 4);
  Raw(&b, 1);
}
void PgCopyBuffer::Bytes(std::string_view v) {
  const uint32_t len = htobe32(static_cast<uint32_t>(v.size()));
  Raw(&len, 4);
  Raw(v.data(), v.size());
}
void PgCopyBuffer::Finish() {
  const uint16_t trailer = 0xffff;
  Raw(&trailer, 2);
}

Status PgCopy(PGconn* conn, std::string_view where, const std::string& copy_sql,
              const PgCopyBuffer& rows) {
  {
    PgResult r(PQexec(conn, copy_sql.c_str()));
    if (!r || PQresultStatus(r.get()) != PGRES_COPY_IN)
      return PgError(conn, r.get(), where, copy_sql);
  }
  const std::string& data = rows.data();
  if (PQputCopyData(conn, data.data(), static_cast<int>(data.size())) != 1 ||
      PQputCopyEnd(conn, nullptr) != 1) {
    return PgError(conn, nullptr, where, copy_sql);
  }
  Status status;
  while (PgResult r{PQgetResult(conn)}) {
    if (PQresultStatus(r.get()) != PGRES_COMMAND_OK && status.ok())
      status = PgError(conn, r.get(), where, copy_sql);
  }
  return status;
}

Status PgCopyStart(PGconn* conn, std::string_view where, const std::string& copy_sql) {
  PgResult r(PQexec(conn, copy_sql.c_str()));
  if (!r || PQresultStatus(r.get()) != PGRES_COPY_IN)
    return PgError(conn, r.get(), where, copy_sql);
  return Status::Ok();
}

Status PgCopyPut(PGconn* conn, std::string_view where, const std::string& data) {
  if (!data.empty() && PQputCopyData(conn, data.data(), static_cast<int>(data.size())) != 1)
    return PgError(conn, nullptr, where, "COPY data");
  return Status::Ok();
}

Status PgCopyEnd(PGconn* conn, std::string_view where, const std::string& copy_sql) {
  if (PQputCopyEnd(conn, nullptr) != 1) return PgError(conn, nullptr, where, copy_sql);
  Status status;
  while (PgResult r{PQgetResult(conn)}) {
    if (PQresultStatus(r.get()) != PGRES_COMMAND_OK && status.ok())
      status = PgError(conn, r.get(), where, copy_sql);
  }
  return status;
}

Status PgSendStreaming(PGconn* conn, std::string_view where, const std::string& sql,
                       PgParams& params) {
  if (!PQsendQueryParams(conn, sql.c_str(), params.size(), params.types(), params.values(),
                         params.lengths(), params.formats(), /*resultFormat=*/1)) {
    return PgError(conn, nullptr, where, sql);
  }
  if (!PQsetSingleRowMode(conn)) {
    (void)PgDrain(conn, where, /*cancel=*/false);
    return PgError(conn, nullptr, where, "single-row mode");
  }
  return Status::Ok();
}

Status PgDrain(PGconn* conn, std::string_view where, bool cancel) {
  if (cancel) {
    if (PGcancel* c = PQgetCancel(conn)) {
      char error[256];
      (void)PQcancel(c, error, sizeof(error));
      PQfreeCancel(c);
    }
  }
  while (PgResult r{PQgetResult(conn)}) {
  }
  (void)where;
  return Status::Ok();
}

}  // namespace democap::storage::internal
