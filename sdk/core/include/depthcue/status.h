// depthcue: error codes and the Status/Error types used across the project.
//
// Thread-safety: value types, reentrant.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>

namespace depthcue {

/// Error codes. Zero is success; the C ABI and the protocol map these one to one.
enum class StatusCode : int {
  kOk = 0,
  kInvalidArgument = 1,   ///< a value out of its range; the message names the field
  kNotFound = 2,          ///< a file, device or key that does not exist
  kUnavailable = 3,       ///< a backend or device that cannot be used here (no GPU, ...)
  kIoError = 4,           ///< reading or writing a file or socket failed
  kBadFormat = 5,         ///< a file or message whose content cannot be parsed
  kFailedPrecondition = 6,///< a call made in the wrong state
  kInternal = 7,          ///< a bug or an unexpected library failure (CUDA, OpenCV)
  kTimeout = 8,
  kAborted = 9,           ///< e.g. a conditional update whose generation no longer matches
  kPermissionDenied = 10, ///< credentials refused, or a request the connection's role may not make
};

const char* to_string(StatusCode code);

/// The result of an operation that may fail: a code and a human-readable message.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return {}; }

  bool is_ok() const { return code_ == StatusCode::kOk; }
  explicit operator bool() const { return is_ok(); }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  /// "invalid argument: levels = 0 is out of range [1, 8]"
  std::string to_string() const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

/// The exception thrown where a Status cannot be returned (constructors, deep I/O).
class Error : public std::runtime_error {
 public:
  Error(StatusCode code, const std::string& message)
      : std::runtime_error(message), code_(code) {}
  explicit Error(const Status& status) : Error(status.code(), status.message()) {}
  StatusCode code() const { return code_; }
  Status status() const { return {code_, what()}; }

 private:
  StatusCode code_;
};

/// Throws Error if `status` is not ok.
inline void throw_if_error(const Status& status) {
  if (!status.is_ok()) throw Error(status);
}

}  // namespace depthcue
