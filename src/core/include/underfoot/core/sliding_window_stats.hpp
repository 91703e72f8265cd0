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
#include <span>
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

/// The running part of a SlidingWindowStats: the four window sums, the reciprocals and the ring
/// position. Small enough for the compiler to keep in registers over a block of samples.
template <class WindowSum, class Acc>
struct WindowSums {
  WindowSum sum, sum_sq, sum_abs, sum_abs_diff;
  Acc last = 0;
  std::size_t head = 0;
  std::size_t size = 0;
  double inv_count = 0.0;
  double inv_count_minus_one = 0.0;

  [[nodiscard]] std::size_t count() const { return size; }
  [[nodiscard]] double Sum() const { return sum.Value(); }
  [[nodiscard]] double SumSquares() const { return sum_sq.Value(); }
  [[nodiscard]] double SumAbs() const { return sum_abs.Value(); }
  [[nodiscard]] double SumAbsDiff() const { return sum_abs_diff.Value(); }
  [[nodiscard]] double InverseCount() const { return inv_count; }
  [[nodiscard]] double InverseCountMinusOne() const { return inv_count_minus_one; }
};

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
  /// What StepBlock hands to its callback after each sample (same accessors as this class).
  using Sums = WindowSums<WindowSum, Acc>;

  /// Validates the configuration once; Step() then runs unchecked.
  static Expected<SlidingWindowStats> Make(const SlidingWindowConfig& config) {
    if (config.window_length < 1 || config.window_length > kMaxWindow) {
      return Error{"SlidingWindowConfig.window_length must be in 1..kMaxWindow"};
    }
    return SlidingWindowStats(config.window_length);
  }

  SlidingWindowStats() : SlidingWindowStats(1) {}

  /// Pushes one sample. O(1), no allocation, no division once the window is full.
  void Step(T x) { Advance(s_, x); }

  /// Pushes a block of samples in order (e.g. an ADC DMA buffer), calling on_sample(sums) after
  /// each one. Exactly Step() per sample - the same code on the same numbers - but the running
  /// state stays in registers for the whole block instead of a round trip through memory per sample.
  template <class OnSample>
  void StepBlock(std::span<const T> xs, OnSample&& on_sample) {
    Sums local = s_;
    for (const T x : xs) {
      Advance(local, x);
      on_sample(static_cast<const Sums&>(local));
    }
    s_ = local;
  }

  void Reset() { s_ = MakeSums(length_); }

  /// Samples currently in the window: min(samples pushed, N).
  [[nodiscard]] std::size_t count() const { return s_.size; }
  [[nodiscard]] std::size_t window_length() const { return length_; }
  [[nodiscard]] bool full() const { return s_.size == length_; }
  [[nodiscard]] double Sum() const { return s_.Sum(); }
  [[nodiscard]] double SumSquares() const { return s_.SumSquares(); }
  [[nodiscard]] double SumAbs() const { return s_.SumAbs(); }
  /// Sum of |x_{k+1} - x_k| over consecutive samples in the window (count()-1 terms).
  [[nodiscard]] double SumAbsDiff() const { return s_.SumAbsDiff(); }
  /// 1 / count() (0 when empty) and 1 / (count() - 1) (0 below two samples), kept up to date.
  [[nodiscard]] double InverseCount() const { return s_.inv_count; }
  [[nodiscard]] double InverseCountMinusOne() const { return s_.inv_count_minus_one; }
  /// Sample i of the window, 0 = oldest.
  [[nodiscard]] double Sample(std::size_t i) const {
    std::size_t idx = s_.head + length_ - s_.size + i;  // oldest is size slots behind head
    while (idx >= length_) idx -= length_;
    return static_cast<double>(buf_[idx]);
  }

 private:
  static constexpr Acc Abs(Acc v) { return v < 0 ? -v : v; }

  static Sums MakeSums(std::size_t n) {
    Sums z;
    z.sum = WindowSum(static_cast<unsigned>(n));
    z.sum_sq = WindowSum(static_cast<unsigned>(n));
    z.sum_abs = WindowSum(static_cast<unsigned>(n));
    z.sum_abs_diff = WindowSum(static_cast<unsigned>(n > 1 ? n - 1 : 1));
    return z;
  }

  // One sample. Window full (the steady state): one sample leaves; s.head holds it and the next
  // slot the second oldest. Still filling: nothing leaves, the kept reciprocals follow the count.
  void Advance(Sums& s, T x) {
    const Acc xa = static_cast<Acc>(x);
    const std::size_t next = s.head + 1 == length_ ? 0 : s.head + 1;
    if (s.size == length_) {
      const Acc old = static_cast<Acc>(buf_[s.head]);
      if (length_ >= 2) s.sum_abs_diff.Update(Abs(xa - s.last), Abs(static_cast<Acc>(buf_[next]) - old), true);
      s.sum.Update(xa, old, true);
      s.sum_sq.Update(xa * xa, old * old, true);
      s.sum_abs.Update(Abs(xa), Abs(old), true);
    } else {
      if (s.size != 0) s.sum_abs_diff.Update(Abs(xa - s.last), Acc{0}, false);
      s.sum.Update(xa, Acc{0}, false);
      s.sum_sq.Update(xa * xa, Acc{0}, false);
      s.sum_abs.Update(Abs(xa), Acc{0}, false);
      ++s.size;
      const auto n = static_cast<double>(s.size);
      s.inv_count = 1.0 / n;
      s.inv_count_minus_one = s.size >= 2 ? 1.0 / (n - 1.0) : 0.0;
    }
    buf_[s.head] = x;
    s.head = next;
    s.last = xa;
  }

  explicit SlidingWindowStats(std::size_t n) : length_(n), s_(MakeSums(n)) {}

  // The window as a circular array (a RingBuffer specialised for this hot path).
  std::array<T, kMaxWindow> buf_{};
  std::size_t length_;
  Sums s_;
};

}  // namespace underfoot::core
