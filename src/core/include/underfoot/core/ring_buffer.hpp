#pragma once
/// Fixed-capacity ring buffer with a run-time length <= kCapacity. Heap-free: the storage is an
/// in-object array, so a RingBuffer can live in static memory on a microcontroller.
#include <array>
#include <cassert>
#include <cstddef>

namespace underfoot::core {

template <class T, std::size_t kCapacity>
class RingBuffer {
  static_assert(kCapacity > 0, "RingBuffer needs a capacity of at least one element");

 public:
  /// A buffer that holds the last `length` pushed values (1 <= length <= kCapacity).
  explicit constexpr RingBuffer(std::size_t length = kCapacity) : length_(length) {
    assert(length >= 1 && length <= kCapacity);
  }

  [[nodiscard]] constexpr std::size_t length() const { return length_; }
  [[nodiscard]] constexpr std::size_t size() const { return size_; }
  [[nodiscard]] constexpr bool full() const { return size_ == length_; }
  [[nodiscard]] constexpr bool empty() const { return size_ == 0; }

  /// Appends `value`; when full, the oldest value is overwritten. O(1).
  constexpr void Push(const T& value) {
    data_[head_] = value;
    head_ = (head_ + 1 == length_) ? 0 : head_ + 1;
    if (size_ < length_) ++size_;
  }

  /// Element i counted from the oldest (0) to the newest (size()-1).
  [[nodiscard]] constexpr const T& FromOldest(std::size_t i) const {
    assert(i < size_);
    // No integer division on the hot path: head_ - size_ + i wraps at most once either way.
    std::size_t idx = head_ + i;
    idx = idx >= size_ ? idx - size_ : idx + length_ - size_;
    if (idx >= length_) idx -= length_;
    return data_[idx];
  }
  /// Element i counted back from the newest (0).
  [[nodiscard]] constexpr const T& FromNewest(std::size_t i) const {
    assert(i < size_);
    return FromOldest(size_ - 1 - i);
  }
  [[nodiscard]] constexpr const T& Oldest() const { return FromOldest(0); }
  [[nodiscard]] constexpr const T& Newest() const { return FromNewest(0); }

  constexpr void Clear() {
    head_ = 0;
    size_ = 0;
  }

 private:
  std::array<T, kCapacity> data_{};
  std::size_t length_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

}  // namespace underfoot::core
