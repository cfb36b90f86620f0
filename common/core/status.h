// Errors at boundaries are values: every loader, parser and validator returns a Status or a
// Result<T> whose message names the file, entry and problem, and whose code says what kind of
// failure it is (so that a main can choose its exit code and a caller can retry what is
// retryable). Nothing below a boundary throws.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>
#include <variant>

namespace atena {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,     // the caller's input (a flag, a config field, an option) is wrong
  kNotFound,            // a file, split, scan or key that should exist does not
  kAlreadyExists,       // refusing to overwrite
  kCorruption,          // data exists but is malformed, truncated or fails its checksum
  kIoError,             // the OS refused a read, write, fsync or rename
  kUnavailable,         // a peer or transport is not there (yet): retrying may help
  kDeadlineExceeded,    // waited long enough
  kFailedPrecondition,  // the system is not in a state where this can be done
  kInternal,            // a broken invariant of ours
  kUnknown,             // not classified (Status::Error)
};
const char* StatusCodeName(StatusCode c);

class [[nodiscard]] Status {
 public:
  Status() = default;  // OK
  static Status Ok() { return Status(); }
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {
    assert(code != StatusCode::kOk);
  }
  static Status Error(std::string message) { return Status(StatusCode::kUnknown, std::move(message)); }
  static Status InvalidArgument(std::string m) { return Status(StatusCode::kInvalidArgument, std::move(m)); }
  static Status NotFound(std::string m) { return Status(StatusCode::kNotFound, std::move(m)); }
  static Status AlreadyExists(std::string m) { return Status(StatusCode::kAlreadyExists, std::move(m)); }
  static Status Corruption(std::string m) { return Status(StatusCode::kCorruption, std::move(m)); }
  static Status IoError(std::string m) { return Status(StatusCode::kIoError, std::move(m)); }
  static Status Unavailable(std::string m) { return Status(StatusCode::kUnavailable, std::move(m)); }
  static Status DeadlineExceeded(std::string m) {
    return Status(StatusCode::kDeadlineExceeded, std::move(m));
  }
  static Status FailedPrecondition(std::string m) {
    return Status(StatusCode::kFailedPrecondition, std::move(m));
  }
  static Status Internal(std::string m) { return Status(StatusCode::kInternal, std::move(m)); }

  bool ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return ok(); }
  StatusCode code() const { return code_; }
  // REQUIRES: !ok()
  const std::string& message() const { return message_; }
  // Prefixes context ("while reading X: ") onto an error, keeping its code; no-op on OK.
  Status WithContext(const std::string& context) const {
    return ok() ? *this : Status(code_, context + ": " + message_);
  }
  // "<code name>: <message>" (or "ok"), for logs.
  std::string ToString() const { return ok() ? "ok" : std::string(StatusCodeName(code_)) + ": " + message_; }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline const char* StatusCodeName(StatusCode c) {
  switch (c) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidArgument:
      return "invalid argument";
    case StatusCode::kNotFound:
      return "not found";
    case StatusCode::kAlreadyExists:
      return "already exists";
    case StatusCode::kCorruption:
      return "corruption";
    case StatusCode::kIoError:
      return "I/O error";
    case StatusCode::kUnavailable:
      return "unavailable";
    case StatusCode::kDeadlineExceeded:
      return "deadline exceeded";
    case StatusCode::kFailedPrecondition:
      return "failed precondition";
    case StatusCode::kInternal:
      return "internal";
    case StatusCode::kUnknown:
      return "unknown";
  }
  return "unknown";
}

// A value or an error (an expected-style result).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Status error) : v_(std::move(error)) {  // NOLINT
    // An OK status carries no value: turn the caller's bug into an error rather than a Result
    // that claims to hold a T (assert alone vanishes in Release).
    if (std::get<Status>(v_).ok()) v_ = Status::Internal("Result built from an OK status without a value");
  }

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  // REQUIRES: ok()
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  // OK status when holding a value.
  Status status() const { return ok() ? Status::Ok() : std::get<Status>(v_); }
  StatusCode code() const { return ok() ? StatusCode::kOk : std::get<Status>(v_).code(); }
  const std::string& message() const { return std::get<Status>(v_).message(); }

 private:
  std::variant<T, Status> v_;
};

}  // namespace atena

#define ATENA_RETURN_IF_ERROR(expr) \
  do {                              \
    ::atena::Status _st = (expr);   \
    if (!_st.ok()) return _st;      \
  } while (0)

// ATENA_ASSIGN_OR_RETURN(auto x, LoadX(path));  declares x as the value of a Result, or returns
// its error from the enclosing function (which returns a Status or any Result<U>). The _WITH form
// prefixes context onto the error, as Status::WithContext does. The value is moved out of the
// Result, so x is the T itself (not a Result): use x, not *x.
#define ATENA_ASSIGN_OR_RETURN(lhs, expr) ATENA_ASSIGN_OR_RETURN_IMPL_(ATENA_STATUS_CONCAT_(_res_, __LINE__), lhs, expr, )
#define ATENA_ASSIGN_OR_RETURN_WITH(lhs, expr, context) \
  ATENA_ASSIGN_OR_RETURN_IMPL_(ATENA_STATUS_CONCAT_(_res_, __LINE__), lhs, expr, .WithContext(context))
#define ATENA_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr, ctx) \
  auto tmp = (expr);                                      \
  if (!tmp.ok()) return tmp.status() ctx;                 \
  lhs = std::move(tmp).value()
#define ATENA_STATUS_CONCAT_(a, b) ATENA_STATUS_CONCAT_INNER_(a, b)
#define ATENA_STATUS_CONCAT_INNER_(a, b) a##b
