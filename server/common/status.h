// democap::Status and democap::Result<T>: the one way expected failures are
// reported inside democap (bad input, missing file, SQLite errors). They turn
// into a grpc::Status only at the service boundary (server/rpc/).
#pragma once

#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <variant>

// DEMOCAP_CHECK(cond) << values...: an invariant, checked in every build
// type (unlike assert). When `cond` is false it prints
// "file:line: check failed: cond: values" to stderr and aborts. For bugs
// only; expected failures return a Status.
#define DEMOCAP_CHECK(cond)                      \
  (cond) ? (void)0                               \
         : ::democap::internal::CheckVoidify() & \
               ::democap::internal::CheckFailure(__FILE__, __LINE__, #cond).stream()

namespace democap::internal {

class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const char* condition);
  CheckFailure(const CheckFailure&) = delete;
  CheckFailure& operator=(const CheckFailure&) = delete;
  // Prints the message and aborts.
  ~CheckFailure();
  std::ostream& stream() { return message_; }

 private:
  std::ostringstream message_;
};

struct CheckVoidify {
  void operator&(std::ostream&) {}
};

}  // namespace democap::internal

namespace democap {

enum class Code {
  kOk = 0,
  kInvalidArgument,
  kNotFound,
  kAlreadyExists,
  kFailedPrecondition,
  kResourceExhausted,
  kUnavailable,
  kInternal,
  kIoError,
};

const char* CodeName(Code code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Code code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  bool ok() const { return code_ == Code::kOk; }
  Code code() const { return code_; }
  // Names the thing and the cause, e.g. "hands[0].palm_orientation: not a unit quaternion".
  const std::string& message() const { return message_; }
  std::string ToString() const;

 private:
  Code code_ = Code::kOk;
  std::string message_;
};

inline Status InvalidArgument(std::string m) {
  return Status(Code::kInvalidArgument, std::move(m));
}
inline Status NotFound(std::string m) { return Status(Code::kNotFound, std::move(m)); }
inline Status AlreadyExists(std::string m) { return Status(Code::kAlreadyExists, std::move(m)); }
inline Status FailedPrecondition(std::string m) {
  return Status(Code::kFailedPrecondition, std::move(m));
}
inline Status ResourceExhausted(std::string m) {
  return Status(Code::kResourceExhausted, std::move(m));
}
inline Status Unavailable(std::string m) { return Status(Code::kUnavailable, std::move(m)); }
inline Status Internal(std::string m) { return Status(Code::kInternal, std::move(m)); }
inline Status IoError(std::string m) { return Status(Code::kIoError, std::move(m)); }

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT
    DEMOCAP_CHECK(!status_.ok()) << "a Result made from an OK status needs a value";
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }
  // The value; on an error, a failed check that prints the status and aborts.
  T& value() & { return Checked(), *value_; }
  const T& value() const& { return Checked(), *value_; }
  T&& value() && { return Checked(), std::move(*value_); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  void Checked() const { DEMOCAP_CHECK(ok()) << "value() of an error: " << status_.ToString(); }

  std::optional<T> value_;
  Status status_;
};

}  // namespace democap

// Returns early from the enclosing function when `expr` is not OK.
#define DEMOCAP_RETURN_IF_ERROR(expr)                  \
  do {                                                 \
    ::democap::Status democap_status_ = (expr);        \
    if (!democap_status_.ok()) return democap_status_; \
  } while (0)
