#pragma once
/// Per-stride feature vectors of the foot-force method in the RAM of a small microcontroller
/// (issue 7, docs/mcu.md), heap-free: the same numbers as features::StrideFeatureExtractor
/// (stride_features.hpp) - bit for bit with T = double, a test - from a fraction of its memory.
///
/// StrideFeatureExtractor keeps a sliding window per foot and appends every descriptor's value to
/// a curve per foot and descriptor at each sample (2 x 5 curves of kMaxStride doubles). This one
/// keeps only the raw samples of the current stride and of the window before it, as 16-bit ADC
/// counts (2 x (kMaxStride + kMaxWindow) x 2 bytes), and evaluates a descriptor's curve only where
/// the resampling reads it, when a stride has been accepted:
///   curve(k) = the descriptor (Table 1 of the foot-force method, foot_force_descriptors.hpp) over
///              the window of samples max(e - N + 1, first) .. e, e = the stride's k-th sample,
///   feature_i = curve(lo) + frac (curve(lo + 1) - curve(lo)),  t_i = i (L - 1) / (d - 1),
///              lo = floor(t_i) (at most L - 2), frac = t_i - lo,
/// with the window sums taken exactly in 64-bit integers, as SlidingWindowStats<.., int32_t> does,
/// so the descriptor sees the same sums. Work per stride: O(descriptors x d x N) additions, in
/// Features(), instead of O(descriptors) per sample.
///
/// Samples must be ADC counts in -32768..32767; others are saturated (and counted). Features()
/// may be called after Step() returned kStrideAccepted and before the next Step().
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/stride_segmenter.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/features/stride_features.hpp"

namespace underfoot::features {

namespace detail {
/// The exact integer sums of one window, with the accessors ComputeDescriptor reads, in T.
template <class T>
struct ExactWindowSums {
  std::int64_t sum = 0, sum_sq = 0, sum_abs = 0, sum_abs_diff = 0;
  std::size_t count = 0;
  [[nodiscard]] T Sum() const { return static_cast<T>(sum); }
  [[nodiscard]] T SumSquares() const { return static_cast<T>(sum_sq); }
  [[nodiscard]] T SumAbs() const { return static_cast<T>(sum_abs); }
  [[nodiscard]] T SumAbsDiff() const { return static_cast<T>(sum_abs_diff); }
  // As SlidingWindowStats computes them: 1 / n, and 1 / (n - 1) from two samples on.
  [[nodiscard]] T InverseCount() const { return count == 0 ? T{0} : T{1} / static_cast<T>(count); }
  [[nodiscard]] T InverseCountMinusOne() const { return count >= 2 ? T{1} / (static_cast<T>(count) - T{1}) : T{0}; }
};
}  // namespace detail

/// T: double (the host's numbers exactly) or float (the Cortex-M4F's FPU precision).
/// kMaxStride >= segmenter.max_stride_samples, kMaxWindow >= window_length, kMaxPoints >= points.
template <class T = float, std::size_t kMaxStride = 152, std::size_t kMaxWindow = 38, std::size_t kMaxPoints = 20>
class CompactStrideFeatureExtractor {
 public:
  static constexpr std::size_t kMaxDim = 2 * kMaxPoints;
  static constexpr std::size_t kRing = kMaxStride + kMaxWindow;

  /// The configuration, checked and converted (no double arithmetic is left for Step). constexpr,
  /// so that firmware can do it at compile time: Check in a constant expression, then Start.
  struct Settings {
    core::StrideSegmenter segmenter;
    std::uint16_t window_length = 0, points = 0;
    T adc_max = 0;
    FeetMode feet = FeetMode::kBoth;
    bool quantise_8bit = false;
  };
  static constexpr core::Expected<Settings> Check(const StrideFeatureConfig& c) {
    if (c.window_length < 2 || c.window_length > kMaxWindow)
      return core::Error{"StrideFeatureConfig.window_length must be in 2..kMaxWindow (VAR divides by N-1)"};
    if (c.points < 2 || c.points > kMaxPoints)
      return core::Error{"StrideFeatureConfig.points must be in 2..kMaxPoints"};
    if (c.segmenter.max_stride_samples > kMaxStride)
      return core::Error{"StrideFeatureConfig.segmenter.max_stride_samples exceeds kMaxStride"};
    if (c.segmenter.min_stride_samples < c.points / 2)
      return core::Error{"StrideFeatureConfig.segmenter.min_stride_samples is too short for the points"};
    if (!(c.adc_max > 0.0)) return core::Error{"StrideFeatureConfig.adc_max must be > 0"};
    auto seg = core::StrideSegmenter::Make(c.segmenter);
    if (!seg) return seg.error();
    return Settings{seg.value(),
                    static_cast<std::uint16_t>(c.window_length),
                    static_cast<std::uint16_t>(c.points),
                    static_cast<T>(c.adc_max),
                    c.feet,
                    c.quantise_8bit};
  }

  static core::Expected<CompactStrideFeatureExtractor> Make(const StrideFeatureConfig& c) {
    auto s = Check(c);
    if (!s) return s.error();
    CompactStrideFeatureExtractor e;
    e.Start(*s);
    return e;
  }

  /// Takes a checked configuration and starts afresh (the ring's old contents are never read).
  void Start(const Settings& s) {
    segmenter_ = s.segmenter;
    window_length_ = s.window_length;
    points_ = s.points;
    adc_max_ = s.adc_max;
    feet_ = s.feet;
    quantise_8bit_ = s.quantise_8bit;
    segmenter_.Reset();
    seen_ = 0;
    head_ = 0;
    saturated_ = 0;
  }

  CompactStrideFeatureExtractor() = default;

  /// Feeds one sample of both feet; returns the segmenter's event (the segmenter sees the
  /// unsaturated left count, as StrideFeatureExtractor's does).
  core::StrideEvent Step(std::int32_t left, std::int32_t right) {
    ring_[0][head_] = Saturate(left);
    ring_[1][head_] = Saturate(right);
    head_ = head_ + 1 == kRing ? 0 : head_ + 1;
    ++seen_;
    const core::StrideEvent ev = segmenter_.Step(static_cast<std::int32_t>(left));
    if (ev == core::StrideEvent::kStrideAccepted) {
      stride_length_ = static_cast<std::uint16_t>(segmenter_.last_stride_length());
      stride_end_ = seen_ - 1;
    }
    return ev;
  }

  /// Feature vector of descriptor d for the last accepted stride into out (dim() values).
  void Features(Descriptor d, std::span<T> out) const {
    const std::size_t length = stride_length_ < 2 ? 2 : stride_length_;
    const std::size_t first_foot = feet_ == FeetMode::kRight ? 1 : 0;
    const std::size_t last_foot = feet_ == FeetMode::kLeft ? 0 : 1;
    std::size_t o = 0;
    for (std::size_t foot = first_foot; foot <= last_foot; ++foot) {
      for (std::size_t i = 0; i < points_; ++i) {
        // The same operations as StrideFeatureExtractor::Resample, in T.
        const T t = static_cast<T>(i) * static_cast<T>(length - 1) / static_cast<T>(points_ - 1);
        auto lo = static_cast<std::size_t>(t);
        if (lo >= length - 1) lo = length - 2;
        const T frac = t - static_cast<T>(lo);
        const T a = Curve(foot, d, lo, length);
        const T b = Curve(foot, d, lo + 1, length);
        out[o++] = a + frac * (b - a);
      }
    }
  }

  [[nodiscard]] std::size_t dim() const { return feet_ == FeetMode::kBoth ? 2U * points_ : points_; }
  [[nodiscard]] std::size_t last_stride_length() const { return stride_length_; }
  /// Samples outside -32768..32767 since Make / Reset.
  [[nodiscard]] std::uint32_t saturated_samples() const { return saturated_; }
  void Reset() {
    segmenter_.Reset();
    seen_ = 0;
    head_ = 0;
    saturated_ = 0;
  }

 private:
  std::int16_t Saturate(std::int32_t v) {
    if (v > 32767 || v < -32768) {
      ++saturated_;
      return static_cast<std::int16_t>(v > 0 ? 32767 : -32768);
    }
    return static_cast<std::int16_t>(v);
  }

  // Ring slot of sample number s (0 = the first since Reset); s must still be in the ring.
  [[nodiscard]] std::size_t Slot(std::size_t s) const {
    const std::size_t back = seen_ - 1 - s;  // 0 = the newest, < kRing
    return head_ > back ? head_ - 1 - back : head_ + kRing - 1 - back;
  }

  // The descriptor curve's value at sample k of the accepted stride.
  [[nodiscard]] T Curve(std::size_t foot, Descriptor d, std::size_t k, std::size_t length) const {
    const std::size_t e = stride_end_ - length + k;  // the stride's k-th sample
    const std::size_t first = e + 1 >= window_length_ ? e + 1 - window_length_ : 0;
    detail::ExactWindowSums<T> s;
    std::int64_t prev = 0;
    std::size_t slot = Slot(first);
    for (std::size_t j = first; j <= e; ++j, slot = slot + 1 == kRing ? 0 : slot + 1) {
      const std::int64_t x = ring_[foot][slot];
      s.sum += x;
      s.sum_sq += x * x;
      s.sum_abs += x < 0 ? -x : x;
      if (j != first) s.sum_abs_diff += x > prev ? x - prev : prev - x;
      prev = x;
    }
    s.count = e - first + 1;
    const T v = ComputeDescriptor(s, d);
    if (!quantise_8bit_) return v;
    return static_cast<T>(QuantiseDescriptor8<T>(v, d, window_length_, adc_max_));
  }

  // Fixed-width state: the same layout on the host and the microcontroller (docs/mcu.md); the
  // ring last, so that StateBytes() can give the size for any capacity.
  core::StrideSegmenter segmenter_{};
  std::uint32_t seen_ = 0, stride_end_ = 0;
  std::uint32_t saturated_ = 0;
  std::uint16_t head_ = 0, stride_length_ = 0, window_length_ = 38, points_ = 20;
  T adc_max_ = T{1023};
  FeetMode feet_ = FeetMode::kBoth;
  bool quantise_8bit_ = false;
  std::array<std::array<std::int16_t, kRing>, 2> ring_{};

 public:
  /// sizeof(CompactStrideFeatureExtractor<T, max_stride, max_window, any>) (the points take no
  /// state): what `underfoot export` prints for a model's capacities, checked by a static_assert
  /// in the exported header on the target and by a test on the host.
  static constexpr std::size_t StateBytes(std::size_t max_stride, std::size_t max_window) {
    constexpr std::size_t kAlign = alignof(CompactStrideFeatureExtractor);
    const std::size_t end =
        offsetof(CompactStrideFeatureExtractor, ring_) + 2 * (max_stride + max_window) * sizeof(std::int16_t);
    return (end + kAlign - 1) / kAlign * kAlign;
  }
};

}  // namespace underfoot::features
