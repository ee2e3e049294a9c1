#pragma once
/// Errors at module and file boundaries: a code and a message that names the file, field and value.
/// Library code returns Status / StatusOr<T>; it never throws across modules and never exits.

#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "hybridmap/core/check.h"

namespace hybridmap {

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // a value is out of range or malformed (config, command line, file field)
  kNotFound,         // a file, key or resource is missing
  kDataLoss,         // a file is truncated or corrupt
  kIoError,          // the operating system refused a read or write
  kFailedPrecondition,
  kUnimplemented,
  kInternal,
  kResourceExhausted,  // a budget (memory, connections) would be exceeded
};

std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status Ok() { return Status(); }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  /// "NotFound: cannot open 'x.png'".
  std::string ToString() const;
  /// Returns a copy with `context + ": "` put before the message (for errors passed upward).
  Status WithContext(std::string_view context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status InvalidArgumentError(std::string m) {
  return {StatusCode::kInvalidArgument, std::move(m)};
}
inline Status NotFoundError(std::string m) { return {StatusCode::kNotFound, std::move(m)}; }
inline Status DataLossError(std::string m) { return {StatusCode::kDataLoss, std::move(m)}; }
inline Status IoError(std::string m) { return {StatusCode::kIoError, std::move(m)}; }
inline Status FailedPreconditionError(std::string m) {
  return {StatusCode::kFailedPrecondition, std::move(m)};
}
inline Status UnimplementedError(std::string m) {
  return {StatusCode::kUnimplemented, std::move(m)};
}
inline Status InternalError(std::string m) { return {StatusCode::kInternal, std::move(m)}; }
inline Status ResourceExhaustedError(std::string m) {
  return {StatusCode::kResourceExhausted, std::move(m)};
}

/// A value or the error that prevented it.
template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(Status status) : data_(std::move(status)) {  // NOLINT: implicit by design
    HM_CHECK(!std::get<Status>(data_).ok()) << "StatusOr built from an OK status";
  }
  StatusOr(T value) : data_(std::move(value)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(data_); }
  Status status() const { return ok() ? Status::Ok() : std::get<Status>(data_); }
  const T& value() const& {
    HM_CHECK(ok()) << status().ToString();
    return std::get<T>(data_);
  }
  T& value() & {
    HM_CHECK(ok()) << status().ToString();
    return std::get<T>(data_);
  }
  T&& value() && {
    HM_CHECK(ok()) << status().ToString();
    return std::get<T>(std::move(data_));
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::variant<Status, T> data_;
};

}  // namespace hybridmap

#define HM_STATUS_CONCAT_INNER(a, b) a##b
#define HM_STATUS_CONCAT(a, b) HM_STATUS_CONCAT_INNER(a, b)

/// Returns the status from the enclosing function when `expr` is not OK.
#define HM_RETURN_IF_ERROR(expr)             \
  do {                                       \
    ::hybridmap::Status hm_status_ = (expr); \
    if (!hm_status_.ok()) return hm_status_; \
  } while (false)

/// `HM_ASSIGN_OR_RETURN(auto x, MakeX());` declares x from the value or returns the error.
#define HM_ASSIGN_OR_RETURN(lhs, expr) \
  HM_ASSIGN_OR_RETURN_IMPL(HM_STATUS_CONCAT(hm_statusor_, __LINE__), lhs, expr)
#define HM_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                             \
  if (!tmp.ok()) return tmp.status();            \
  lhs = std::move(tmp).value()
