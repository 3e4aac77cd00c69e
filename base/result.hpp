#pragma once
// Result<T>: the return type of every setup function. Holds a value or an error message that
// names the cause (config key and line, file path, errno text). Never used on the RT path.
// Namespace `drift` (not drift::base): it is the vocabulary of every folder's setup code.

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>
#include <variant>

namespace drift {

struct Error {
  std::string message;
};

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Result(Error e) : v_(std::move(e)) {}      // NOLINT(google-explicit-constructor)

  bool ok() const { return std::holds_alternative<T>(v_); }
  explicit operator bool() const { return ok(); }
  T& value() & { return std::get<T>(v_); }
  const T& value() const& { return std::get<T>(v_); }
  T&& value() && { return std::get<T>(std::move(v_)); }
  T* operator->() { return &std::get<T>(v_); }
  const T* operator->() const { return &std::get<T>(v_); }
  T& operator*() & { return value(); }
  const std::string& error() const { return std::get<Error>(v_).message; }

 private:
  std::variant<T, Error> v_;
};

template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error e) : err_(std::move(e.message)), failed_(true) {}  // NOLINT
  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  const std::string& error() const { return err_; }

 private:
  std::string err_;
  bool failed_ = false;
};

inline Error makeError(std::string msg) {
  return Error{std::move(msg)};
}

// "what: strerror(errno)" for a failed system call; reads errno at the call.
inline Error errnoError(const std::string& what) {
  const int e = errno;
  return Error{what + ": " + std::strerror(e)};
}

}  // namespace drift
