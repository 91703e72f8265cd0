#pragma once
/// Running statistics over the last N samples of a stream, updated in O(1) per sample, heap-free:
/// sum x, sum x^2, sum |x| over the N samples and sum |x_{k+1} - x_k| over their N-1 differences.
/// These are the sums behind the foot-force descriptors (Table 1 of the foot-force method) and many
/// others.
///
/// No drift over long streams, by sample type:
/// - integer samples (ADC counts: T = std::int32_t): the sums are exact 64-bit integers, so
///   streaming equals a recompute bit for bit, for ever (|x| < 2^31, N * x^2 < 2^63);
/// - floating-point samples (T = double): drift-free compensated sums (DriftFreeWindowSum); the
///   error never carries over more than 2N additions, so streaming equals an exact recompute to
///   1e-9 relative after 10^7 samples (a test).
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/expected.hpp"

namespace underfoot::core {

struct SlidingWindowConfig {
  /// Window length N in samples, 1 <= N <= the capacity of the SlidingWindowStats type.
  std::size_t window_length = 38;
};

namespace detail {

/// Exact window sum of integers.
class IntegerWindowSum {
 public:
  explicit constexpr IntegerWindowSum(unsigned /*span*/ = 1) {}
  constexpr void Update(std::int64_t incoming, std::int64_t outgoing, bool has_outgoing) {
    sum_ += incoming - (has_outgoing ? outgoing : 0);
  }
  [[nodiscard]] constexpr double Value() const { return static_cast<double>(sum_); }
  constexpr void Reset() { sum_ = 0; }

 private:
  std::int64_t sum_ = 0;
};

}  // namespace detail

template <std::size_t kMaxWindow, class T = double>
class SlidingWindowStats {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, std::int32_t>,
                "SlidingWindowStats samples are double or std::int32_t (ADC counts)");
  static constexpr bool kExact = std::is_integral_v<T>;
  using Acc = std::conditional_t<kExact, std::int64_t, double>;
  using WindowSum = std::conditional_t<kExact, detail::IntegerWindowSum, DriftFreeWindowSum>;

 public:
  static constexpr std::size_t kCapacity = kMaxWindow;
  using SampleType = T;

  /// Validates the configuration once; Step() then runs unchecked.
  static Expected<SlidingWindowStats> Make(const SlidingWindowConfig& config) {
    if (config.window_length < 1 || config.window_length > kMaxWindow) {
      return Error{"SlidingWindowConfig.window_length must be in 1..kMaxWindow"};
    }
    return SlidingWindowStats(config.window_length);
  }

  SlidingWindowStats() : SlidingWindowStats(1) {}

  /// Pushes one sample. O(1), no allocation, no division once the window is full.
  void Step(T x) {
    if (size_ == length_) {
      SteadyStep(x);
    } else {
      FillStep(x);
    }
  }

  void Reset() {
    head_ = 0;
    size_ = 0;
    sum_.Reset();
    sum_sq_.Reset();
    sum_abs_.Reset();
    sum_abs_diff_.Reset();
    last_ = 0;
    inv_count_ = 0.0;
    inv_count_minus_one_ = 0.0;
  }

  /// Samples currently in the window: min(samples pushed, N).
  [[nodiscard]] std::size_t count() const { return size_; }
  [[nodiscard]] std::size_t window_length() const { return length_; }
  [[nodiscard]] bool full() const { return size_ == length_; }
  [[nodiscard]] double Sum() const { return sum_.Value(); }
  [[nodiscard]] double SumSquares() const { return sum_sq_.Value(); }
  [[nodiscard]] double SumAbs() const { return sum_abs_.Value(); }
  /// Sum of |x_{k+1} - x_k| over consecutive samples in the window (count()-1 terms).
  [[nodiscard]] double SumAbsDiff() const { return sum_abs_diff_.Value(); }
  /// 1 / count() (0 when empty) and 1 / (count() - 1) (0 below two samples), kept up to date.
  [[nodiscard]] double InverseCount() const { return inv_count_; }
  [[nodiscard]] double InverseCountMinusOne() const { return inv_count_minus_one_; }
  /// Sample i of the window, 0 = oldest.
  [[nodiscard]] double Sample(std::size_t i) const {
    std::size_t idx = head_ + length_ - size_ + i;  // oldest is size_ slots behind head_
    while (idx >= length_) idx -= length_;
    return static_cast<double>(buf_[idx]);
  }

 private:
  static constexpr Acc Abs(Acc v) { return v < 0 ? -v : v; }

  // Window full (the steady state): one sample leaves, head_ holds it and next the second oldest.
  void SteadyStep(T x) {
    const Acc xa = static_cast<Acc>(x);
    const std::size_t next = head_ + 1 == length_ ? 0 : head_ + 1;
    const Acc old = static_cast<Acc>(buf_[head_]);
    if (length_ >= 2) sum_abs_diff_.Update(Abs(xa - last_), Abs(static_cast<Acc>(buf_[next]) - old), true);
    sum_.Update(xa, old, true);
    sum_sq_.Update(xa * xa, old * old, true);
    sum_abs_.Update(Abs(xa), Abs(old), true);
    buf_[head_] = x;
    head_ = next;
    last_ = xa;
  }

  // Window still filling: nothing leaves; the kept reciprocals follow the count.
  void FillStep(T x) {
    const Acc xa = static_cast<Acc>(x);
    if (size_ != 0) sum_abs_diff_.Update(Abs(xa - last_), Acc{0}, false);
    sum_.Update(xa, Acc{0}, false);
    sum_sq_.Update(xa * xa, Acc{0}, false);
    sum_abs_.Update(Abs(xa), Acc{0}, false);
    buf_[head_] = x;
    head_ = head_ + 1 == length_ ? 0 : head_ + 1;
    last_ = xa;
    ++size_;
    const auto n = static_cast<double>(size_);
    inv_count_ = 1.0 / n;
    inv_count_minus_one_ = size_ >= 2 ? 1.0 / (n - 1.0) : 0.0;
  }

  explicit SlidingWindowStats(std::size_t n)
      : length_(n),
        sum_(static_cast<unsigned>(n)),
        sum_sq_(static_cast<unsigned>(n)),
        sum_abs_(static_cast<unsigned>(n)),
        sum_abs_diff_(static_cast<unsigned>(n > 1 ? n - 1 : 1)) {}

  // The window as a circular array (a RingBuffer specialised for this hot path).
  std::array<T, kMaxWindow> buf_{};
  std::size_t length_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
  WindowSum sum_;
  WindowSum sum_sq_;
  WindowSum sum_abs_;
  WindowSum sum_abs_diff_;
  Acc last_ = 0;
  double inv_count_ = 0.0;
  double inv_count_minus_one_ = 0.0;
};

}  // namespace underfoot::core
