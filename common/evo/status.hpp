// Status and Expected<T>: how errors cross module boundaries (never exceptions).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace evo {

// Error classes, chosen to map one-to-one onto gRPC status codes later.
enum class StatusCode {
  kOk,
  kInvalidArgument,
  kNotFound,
  kFailedPrecondition,
  kResourceExhausted,
  kUnavailable,
  kInternal,
};

// A success, or an error code with a message that says what went wrong and what the limit was.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  // the success value.
  static Status ok() { return {}; }

  bool is_ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Shorthands for the error codes used most.
inline Status invalid_argument(std::string message) { return {StatusCode::kInvalidArgument, std::move(message)}; }
inline Status resource_exhausted(std::string message) { return {StatusCode::kResourceExhausted, std::move(message)}; }
inline Status internal_error(std::string message) { return {StatusCode::kInternal, std::move(message)}; }
inline Status unavailable(std::string message) { return {StatusCode::kUnavailable, std::move(message)}; }
inline Status failed_precondition(std::string message) { return {StatusCode::kFailedPrecondition, std::move(message)}; }

// The name of a status code, for messages and logs.
const char* status_code_name(StatusCode code);

// The first control character of `text`, as a byte offset: a C0 byte (below 0x20), DEL (0x7f) or a
// C1 character (U+0080 to U+009F, in UTF-8); npos when it has none.
std::size_t find_control_character(std::string_view text);

// `text` with each control character (find_control_character) written as an escape, "\n", "\t",
// "\r", "\x1b" or "\u009b", so that printing it cannot move the cursor, recolour or clear a terminal.
std::string escape_control_characters(std::string_view text);

// Longest value that quoted() repeats whole, bytes.
inline constexpr std::size_t kMaxQuotedBytes = 256;

// A value as an error message quotes it: in double quotes with control characters escaped, and cut
// after kMaxQuotedBytes with "..." and its full length, "\"abc...\" (10000 bytes)", so that no input
// makes a message longer than gRPC's metadata allows.
std::string quoted(std::string_view value);

// A value of type T, or the Status that explains why there is none.
template <class T>
class [[nodiscard]] Expected {
 public:
  Expected(T value) : state_(std::move(value)) {}       // NOLINT: implicit by design
  Expected(Status error) : state_(std::move(error)) {}  // NOLINT: implicit by design

  bool has_value() const { return state_.index() == 0; }
  explicit operator bool() const { return has_value(); }

  T& value() & { return std::get<0>(state_); }
  const T& value() const& { return std::get<0>(state_); }
  T&& value() && { return std::get<0>(std::move(state_)); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

  // the error; only valid when has_value() is false.
  const Status& status() const { return std::get<1>(state_); }

 private:
  std::variant<T, Status> state_;
};

}  // namespace evo

// Returns from the enclosing function when a Status-valued expression fails.
#define EVO_RETURN_IF_ERROR(expr)                 \
  do {                                            \
    ::evo::Status evo_status_ = (expr);           \
    if (!evo_status_.is_ok()) return evo_status_; \
  } while (0)
