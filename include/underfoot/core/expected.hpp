#pragma once
/// A minimal expected-like result for the heap-free core: either a value or an Error whose text is
/// a static string naming the offending field. No exceptions, no allocation (std::expected is C++23).
#include <cassert>
#include <utility>

namespace underfoot::core {

/// What went wrong, as a static string such as "window_length must be in 1..kMaxWindow".
struct Error {
  const char* message;
};

template <class T>
class Expected {
 public:
  Expected(T value) : value_(std::move(value)), ok_(true) {}  // NOLINT(google-explicit-constructor)
  Expected(Error error) : error_(error), ok_(false) {}        // NOLINT(google-explicit-constructor)

  [[nodiscard]] bool has_value() const { return ok_; }
  explicit operator bool() const { return ok_; }
  [[nodiscard]] const T& value() const& {
    assert(ok_);
    return value_;
  }
  [[nodiscard]] T& value() & {
    assert(ok_);
    return value_;
  }
  [[nodiscard]] T&& value() && {
    assert(ok_);
    return std::move(value_);
  }
  [[nodiscard]] const Error& error() const {
    assert(!ok_);
    return error_;
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  T value_{};
  Error error_{""};
  bool ok_;
};

}  // namespace underfoot::core
