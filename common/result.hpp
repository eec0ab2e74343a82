#pragma once

#include <optional>
#include <string>
#include <utility>

namespace rgbd {

// A value or the reason why there is none. Libraries return this instead of
// throwing or exiting, so that a caller can count and report a failure; one
// that is dropped unread is a compile error (warnings are errors).
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  static Result failure(std::string reason) {
    Result r;
    r.error_ = std::move(reason);
    return r;
  }

  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T& operator*() const& { return *value_; }
  T& operator*() & { return *value_; }
  const T* operator->() const { return &*value_; }
  T* operator->() { return &*value_; }
  const std::string& error() const { return error_; }

 private:
  Result() = default;
  std::optional<T> value_;
  std::string error_;
};

// Success or the reason of a failure, for operations without a value.
class [[nodiscard]] Status {
 public:
  static Status success() { return Status(); }
  static Status failure(std::string reason) {
    Status s;
    s.ok_ = false;
    s.error_ = std::move(reason);
    return s;
  }
  bool ok() const { return ok_; }
  explicit operator bool() const { return ok_; }
  const std::string& error() const { return error_; }

 private:
  bool ok_ = true;
  std::string error_;
};

}  // namespace rgbd
