#pragma once
/// Running statistics over the last N samples of a stream, updated in O(1) per sample, heap-free:
/// sum x, sum x^2, sum |x| over the N samples and sum |x_{k+1} - x_k| over their N-1 differences.
/// These are the sums behind the foot-force descriptors (Table 1 of the foot-force method) and many
/// others. Sums are drift-free (see DriftFreeWindowSum): streaming equals an exact recompute over the
/// window to 1e-9 relative after 10^7 samples.
#include <cmath>
#include <cstddef>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/expected.hpp"
#include "underfoot/core/ring_buffer.hpp"

namespace underfoot::core {

struct SlidingWindowConfig {
  /// Window length N in samples, 1 <= N <= the capacity of the SlidingWindowStats type.
  std::size_t window_length = 38;
};

template <std::size_t kMaxWindow>
class SlidingWindowStats {
 public:
  static constexpr std::size_t kCapacity = kMaxWindow;

  /// Validates the configuration once; Step() then runs unchecked.
  static Expected<SlidingWindowStats> Make(const SlidingWindowConfig& config) {
    if (config.window_length < 1 || config.window_length > kMaxWindow) {
      return Error{"SlidingWindowConfig.window_length must be in 1..kMaxWindow"};
    }
    return SlidingWindowStats(config.window_length);
  }

  SlidingWindowStats() : SlidingWindowStats(1) {}

  /// Pushes one sample. O(1), no allocation.
  void Step(double x) {
    const bool full = window_.full();
    const double old = full ? window_.Oldest() : 0.0;
    // The difference leaving the window joins its oldest two samples.
    const double old_diff =
        (full && window_.length() >= 2) ? std::fabs(window_.FromOldest(1) - old) : 0.0;
    if (!window_.empty() && window_.length() >= 2) {
      const double new_diff = std::fabs(x - window_.Newest());
      // Window holds min(size, N) samples, hence min(size, N) - 1 differences; one leaves when full.
      sum_abs_diff_.Update(new_diff, old_diff, full);
    }
    sum_.Update(x, old, full);
    sum_sq_.Update(x * x, old * old, full);
    sum_abs_.Update(std::fabs(x), std::fabs(old), full);
    window_.Push(x);
  }

  void Reset() {
    window_.Clear();
    sum_.Reset();
    sum_sq_.Reset();
    sum_abs_.Reset();
    sum_abs_diff_.Reset();
  }

  /// Samples currently in the window: min(samples pushed, N).
  [[nodiscard]] std::size_t count() const { return window_.size(); }
  [[nodiscard]] std::size_t window_length() const { return window_.length(); }
  [[nodiscard]] bool full() const { return window_.full(); }
  [[nodiscard]] double Sum() const { return sum_.Value(); }
  [[nodiscard]] double SumSquares() const { return sum_sq_.Value(); }
  [[nodiscard]] double SumAbs() const { return sum_abs_.Value(); }
  /// Sum of |x_{k+1} - x_k| over consecutive samples in the window (count()-1 terms).
  [[nodiscard]] double SumAbsDiff() const { return sum_abs_diff_.Value(); }
  /// Sample i of the window, 0 = oldest.
  [[nodiscard]] double Sample(std::size_t i) const { return window_.FromOldest(i); }

 private:
  explicit SlidingWindowStats(std::size_t n)
      : window_(n),
        sum_(static_cast<unsigned>(n)),
        sum_sq_(static_cast<unsigned>(n)),
        sum_abs_(static_cast<unsigned>(n)),
        sum_abs_diff_(static_cast<unsigned>(n > 1 ? n - 1 : 1)) {}

  RingBuffer<double, kMaxWindow> window_;
  DriftFreeWindowSum sum_;
  DriftFreeWindowSum sum_sq_;
  DriftFreeWindowSum sum_abs_;
  DriftFreeWindowSum sum_abs_diff_;
};

}  // namespace underfoot::core
