// Status and StatusOr: the error currency of mocast.
//
// Caller bugs (a precondition the caller controls) are asserts. Bad data from outside (a file, a
// network peer, a command line) is an explicit Status with a specific code and a message that
// names what was wrong and where. The two are never mixed.
#pragma once

#include <cassert>
#include <optional>
#include <string>
#include <utility>

namespace mocast {

enum class ErrorCode {
  kOk = 0,
  kUsage,        // bad command line or option value
  kIo,           // a file or folder could not be opened, read or written
  kParse,        // text or binary input does not follow its format
  kInvalid,      // well-formed input that breaks an invariant (index out of range, ...)
  kUnsupported,  // a valid feature this build does not handle
  kTruncated,    // input ends before a required field (not used for progressive streams)
  kCorrupt,      // checksum mismatch or inconsistent fields in an encoded stream
  kLimit,        // a count or size beyond a hard limit or the bytes available
  kVersion,      // a format or protocol version this build cannot read
  kExists,       // refusing to overwrite something a user had
};

// Short stable name of a code, e.g. "parse"; used in messages and --json output.
const char* error_code_name(ErrorCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok_status() { return {}; }

  bool ok() const { return code_ == ErrorCode::kOk; }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "parse: frame 3.obj line 12: expected 3 indices"
  std::string to_string() const;

  // Prefixes context to the message, e.g. the file name; no-op on ok.
  Status with_context(const std::string& context) const;

 private:
  ErrorCode code_ = ErrorCode::kOk;
  std::string message_;
};

inline Status make_error(ErrorCode code, std::string message) { return {code, std::move(message)}; }

// Either a value or an error Status. Accessing the value of an error is a caller bug (asserts).
template <class T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  StatusOr(Status status) : status_(std::move(status)) { assert(!status_.ok()); }  // NOLINT

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  T& value() & { assert(ok()); return *value_; }
  const T& value() const& { assert(ok()); return *value_; }
  T&& value() && { assert(ok()); return std::move(*value_); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

 private:
  Status status_;
  std::optional<T> value_;
};

}  // namespace mocast

// Returns early from a function returning Status or StatusOr when `expr` is an error.
#define MOCAST_RETURN_IF_ERROR(expr)            \
  do {                                          \
    ::mocast::Status mocast_status_ = (expr);   \
    if (!mocast_status_.ok()) return mocast_status_; \
  } while (0)

#define MOCAST_CONCAT_INNER(a, b) a##b
#define MOCAST_CONCAT(a, b) MOCAST_CONCAT_INNER(a, b)
// MOCAST_ASSIGN_OR_RETURN(auto x, make_x()); returns the error of make_x() if any.
#define MOCAST_ASSIGN_OR_RETURN(lhs, expr) \
  MOCAST_ASSIGN_OR_RETURN_IMPL(MOCAST_CONCAT(mocast_statusor_, __LINE__), lhs, expr)
#define MOCAST_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                 \
  if (!tmp.ok()) return tmp.status();                \
  lhs = std::move(tmp).value()
