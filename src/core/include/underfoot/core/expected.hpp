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
  // constexpr throughout, so that a configuration can be validated at compile time (the
  // microcontroller firmware, docs/mcu.md).
  constexpr Expected(T value) : value_(std::move(value)), ok_(true) {}  // NOLINT(google-explicit-constructor)
  constexpr Expected(Error error) : error_(error), ok_(false) {}        // NOLINT(google-explicit-constructor)

  [[nodiscard]] constexpr bool has_value() const { return ok_; }
  constexpr explicit operator bool() const { return ok_; }
  [[nodiscard]] constexpr const T& value() const& {
    assert(ok_);
    return value_;
  }
  [[nodiscard]] constexpr T& value() & {
    assert(ok_);
    return value_;
  }
  [[nodiscard]] constexpr T&& value() && {
    assert(ok_);
    return std::move(value_);
  }
  [[nodiscard]] constexpr const Error& error() const {
    assert(!ok_);
    return error_;
  }
  constexpr const T& operator*() const& { return value(); }
  constexpr T& operator*() & { return value(); }
  constexpr const T* operator->() const { return &value(); }
  constexpr T* operator->() { return &value(); }

 private:
  T value_{};
  Error error_{""};
  bool ok_;
};

}  // namespace underfoot::core
