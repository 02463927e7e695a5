// Internal to storage/: RAII handles, binary parameters and rows, binary COPY and Status
// conversion for libpq (PostgreSQL's C client). libpq rather than libpqxx 6.4 (Debian 12's):
// that one sends parameters as text (a bytea parameter ends at its first NUL byte) and has no
// binary COPY, and frames are binary blobs ingested by COPY (docs/storage.md).
#pragma once

#include <libpq-fe.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "server/common/status.h"

namespace democap::storage::internal {

struct PgConnCloser {
  void operator()(PGconn* conn) const { PQfinish(conn); }
};
using PgConn = std::unique_ptr<PGconn, PgConnCloser>;

struct PgResultClearer {
  void operator()(PGresult* result) const { PQclear(result); }
};
using PgResult = std::unique_ptr<PGresult, PgResultClearer>;

// "postgresql://user@host:port/dbname" of a libpq URL: no password, no options, for messages.
// kInvalidArgument naming the cause for a URL libpq cannot parse.
Result<std::string> RedactedUrl(const std::string& url);

// Connects to `url` with connect_timeout (seconds) unless the URL sets one, and checks that the
// session works (server_version >= 12 for partitioned foreign keys). Errors are kUnavailable
// "<redacted>: cannot connect: <libpq's message>", which names host, port and cause.
Result<PgConn> PgConnect(const std::string& url, const std::string& redacted, int connect_timeout);

// SQLSTATE -> Code: class 23 (integrity) kInvalidArgument, 53 (disk full, out of memory)
// kResourceExhausted, 08 and 57P (connection, shutdown) kUnavailable, 58 (I/O) kIoError.
Code PgCodeFor(const char* sqlstate);

// "<where>: <what>: <the server's message>", coded from the result's SQLSTATE (kUnavailable
// when there is none: the connection broke).
Status PgError(PGconn* conn, const PGresult* result, std::string_view where, std::string_view what);

// Parameters of one statement, all sent in binary: int8, int4, bool, bytea, text.
class PgParams {
 public:
  PgParams& Int64(int64_t v);
  PgParams& Int32(int32_t v);
  PgParams& Bool(bool v);
  PgParams& Bytes(std::string_view v);  // bytea
  PgParams& Text(std::string_view v);   // text (valid UTF-8 expected, no NUL)
  PgParams& Null(unsigned oid);         // typed NULL

  int size() const { return static_cast<int>(values_.size()); }
  const Oid* types() const { return types_.data(); }
  const char* const* values();
  const int* lengths() const { return lengths_.data(); }
  const int* formats() const { return formats_.data(); }

 private:
  PgParams& Add(unsigned oid, std::string bytes, bool null = false);

  std::vector<std::string> storage_;
  std::vector<const char*> values_;
  std::vector<bool> null_;
  std::vector<Oid> types_;
  std::vector<int> lengths_, formats_;
};

// Runs `sql` with `params`, results in binary; OK for PGRES_COMMAND_OK and PGRES_TUPLES_OK.
Result<PgResult> PgExec(PGconn* conn, std::string_view where, const std::string& sql,
                        PgParams params = {});
// Runs one or more statements without parameters (text protocol).
Status PgExecScript(PGconn* conn, std::string_view where, const std::string& sql);

// Binary result columns.
int64_t PgInt64(const PGresult* r, int row, int col);
int32_t PgInt32(const PGresult* r, int row, int col);
bool PgBool(const PGresult* r, int row, int col);
std::string_view PgBytes(const PGresult* r, int row, int col);  // bytea or text
inline void PgBytes(const PGresult* r, int row, int col, std::string* out) {
  const std::string_view v = PgBytes(r, row, col);
  out->assign(v.data(), v.size());
}

// Encodes rows for COPY ... FROM STDIN (FORMAT binary): Begin a row with its field count,
// append its fields, Finish once; data() is the whole stream.
class PgCopyBuffer {
 public:
  PgCopyBuffer();
  void Row(int16_t fields);
  void Int64(int64_t v);
  void Int32(int32_t v);
  void Bool(bool v);
  void Bytes(std::string_view v);
  void Finish();
  const std::string& data() const { return data_; }
  int64_t rows() const { return rows_; }
  // Empties data() once it was sent (PgCopyPut): the stream goes on with the next row.
  void Clear() { data_.clear(); }

 private:
  void Raw(const void* bytes, size_t n) { data_.append(static_cast<const char*>(bytes), n); }
  std::string data_;
  int64_t rows_ = 0;
};

// Runs `copy_sql` (a COPY ... FROM STDIN (FORMAT binary)) and sends `rows`.
Status PgCopy(PGconn* conn, std::string_view where, const std::string& copy_sql,
              const PgCopyBuffer& rows);

// A COPY streamed in parts, for more rows than one buffer should hold (storage/sync.cc):
// PgCopyStart, then PgCopyPut of each part of one PgCopyBuffer (Clear() after each), then
// PgCopyEnd. After an error the connection is mid-COPY: close it.
Status PgCopyStart(PGconn* conn, std::string_view where, const std::string& copy_sql);
Status PgCopyPut(PGconn* conn, std::string_view where, const std::string& data);
Status PgCopyEnd(PGconn* conn, std::string_view where, const std::string& copy_sql);

// Streams the rows of `sql` one at a time (libpq single-row mode) to row(result, 0) until it
// returns false; then cancels the rest and sets *cancelled: a cancel request that arrives late
// could cancel the connection's next query, so the caller should close the connection.
template <typename RowFn>
Status PgStream(PGconn* conn, std::string_view where, const std::string& sql, PgParams params,
                RowFn&& row, bool* cancelled);

// Implementation detail of PgStream.
Status PgSendStreaming(PGconn* conn, std::string_view where, const std::string& sql,
                       PgParams& params);
Status PgDrain(PGconn* conn, std::string_view where, bool cancel);

template <typename RowFn>
Status PgStream(PGconn* conn, std::string_view where, const std::string& sql, PgParams params,
                RowFn&& row, bool* cancelled) {
  DEMOCAP_RETURN_IF_ERROR(PgSendStreaming(conn, where, sql, params));
  for (;;) {
    PgResult r(PQgetResult(conn));
    if (!r) return Status::Ok();
    const ExecStatusType st = PQresultStatus(r.get());
    if (st == PGRES_SINGLE_TUPLE) {
      if (!row(r.get(), 0)) {
        r.reset();
        *cancelled = true;
        return PgDrain(conn, where, /*cancel=*/true);
      }
      continue;
    }
    if (st == PGRES_TUPLES_OK) continue;  // the end of the rows
    Status error = PgError(conn, r.get(), where, "read");
    r.reset();
    (void)PgDrain(conn, where, /*cancel=*/false);
    return error;
  }
}

}  // namespace democap::storage::internal
