#pragma once
/// The foot-force descriptors over an N-sample sliding window, exactly as Table 1 of the foot-force
/// method writes them:
///   RMS = sqrt(1/N sum_{k=1}^{N} x_k^2)
///   MAV = 1/N sum_{k=1}^{N} |x_k|
///   VAR = 1/(N-1) sum_{k=1}^{N} x_k^2            (no mean subtraction, as published)
///   MA  = sum_{k=1}^{N-1} |x_{k+1} - x_k|        (waveform length)
/// plus the usual mean-centred sample variance 1/(N-1) sum (x_k - mean)^2 under its own name.
/// While the window is still filling (the first N-1 samples of a stream) N is the number of samples
/// seen so far; VAR and the centred variance are 0 until two samples are in.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/sliding_window_stats.hpp"

namespace underfoot::features {

enum class Descriptor : std::uint8_t { kRms = 0, kMav = 1, kVar = 2, kWaveformLength = 3, kCentredVariance = 4 };

inline constexpr std::size_t kNumDescriptors = 5;
/// The four descriptors of the published method, in its order.
inline constexpr std::array<Descriptor, 4> kPublishedDescriptors = {Descriptor::kRms, Descriptor::kMav,
                                                                    Descriptor::kVar, Descriptor::kWaveformLength};

/// Short names used in files, tables and the CLI: rms, mav, var, wl, var_centred.
constexpr std::string_view DescriptorName(Descriptor d) {
  switch (d) {
    case Descriptor::kRms:
      return "rms";
    case Descriptor::kMav:
      return "mav";
    case Descriptor::kVar:
      return "var";
    case Descriptor::kWaveformLength:
      return "wl";
    case Descriptor::kCentredVariance:
      return "var_centred";
  }
  return "?";
}

constexpr std::optional<Descriptor> DescriptorFromName(std::string_view name) {
  for (std::size_t i = 0; i < kNumDescriptors; ++i) {
    const auto d = static_cast<Descriptor>(i);
    if (DescriptorName(d) == name) return d;
  }
  return std::nullopt;
}

/// The descriptor of the current window. O(1): multiplications by the kept reciprocals 1/N and
/// 1/(N-1), one square root for RMS. `s` is a SlidingWindowStats or the sums StepBlock hands out
/// (double), or any type with the same accessors in float (the microcontroller's extractor,
/// features/compact_stride_features.hpp): the result has the accessors' type.
template <class WindowSumsLike>
auto ComputeDescriptor(const WindowSumsLike& s, Descriptor d) -> decltype(s.SumSquares()) {
  using T = decltype(s.SumSquares());
  switch (d) {
    case Descriptor::kRms: {
      // max, not a branch: a compensated floating-point sum may sit a rounding below zero.
      return std::sqrt(std::max(s.SumSquares() * s.InverseCount(), T{0}));
    }
    case Descriptor::kMav:
      return s.SumAbs() * s.InverseCount();
    case Descriptor::kVar:
      return s.SumSquares() * s.InverseCountMinusOne();
    case Descriptor::kWaveformLength:
      return s.SumAbsDiff();
    case Descriptor::kCentredVariance: {
      const T centred = s.SumSquares() - s.Sum() * s.Sum() * s.InverseCount();
      return std::max(centred, T{0}) * s.InverseCountMinusOne();
    }
  }
  return T{0};
}

namespace detail {
/// The sums of one window in T, summed in order, with the accessors ComputeDescriptor reads.
template <class T>
struct PlainWindowSums {
  T sum{}, sum_sq{}, sum_abs{}, sum_abs_diff{};
  std::size_t count = 0;
  [[nodiscard]] T Sum() const { return sum; }
  [[nodiscard]] T SumSquares() const { return sum_sq; }
  [[nodiscard]] T SumAbs() const { return sum_abs; }
  [[nodiscard]] T SumAbsDiff() const { return sum_abs_diff; }
  [[nodiscard]] T InverseCount() const { return count == 0 ? T{0} : T{1} / static_cast<T>(count); }
  [[nodiscard]] T InverseCountMinusOne() const { return count >= 2 ? T{1} / (static_cast<T>(count) - T{1}) : T{0}; }
};
}  // namespace detail

/// A segment's descriptor curve at `out.size()` points (a recipe's `curves` block, docs/recipes.md):
/// the curve of descriptor `d` over an N-sample sliding window (Table 1 of the foot-force method),
/// c_j = d(x[max(j - N + 1, 0) .. j]) for j = 0..L-1, sampled at t_i = i (L - 1) / (d - 1) by linear
/// interpolation between c_lo and c_lo+1, lo = min(floor(t_i), L - 2), exactly as
/// StrideFeatureExtractor::Resample samples a stride's curve ("the descriptor curve sampled at
/// d = 20 points"). Unlike the foot-force extractor, whose window at a stride's first samples
/// reaches back into the previous stride, the window stays inside the segment (fewer than N samples
/// at its start). Only the curve values the interpolation reads are computed: O(points x N), no
/// scratch. Needs x.size() >= 2, N >= 1 and out.size() >= 2; a non-finite value is an error.
template <class T>
core::Expected<bool> DescriptorCurve(std::span<const T> x, Descriptor d, std::size_t window, std::span<T> out) {
  const std::size_t length = x.size(), points = out.size();
  if (length < 2) return core::Error{"a descriptor curve needs a segment of at least 2 samples"};
  if (window < 1 || points < 2) return core::Error{"a descriptor curve needs window >= 1 and points >= 2"};
  const auto curve = [&](std::size_t j) {
    const std::size_t first = j + 1 >= window ? j + 1 - window : 0;
    detail::PlainWindowSums<T> s;
    for (std::size_t k = first; k <= j; ++k) {
      s.sum += x[k];
      s.sum_sq += x[k] * x[k];
      s.sum_abs += std::fabs(x[k]);
      if (k != first) s.sum_abs_diff += std::fabs(x[k] - x[k - 1]);
    }
    s.count = j - first + 1;
    return ComputeDescriptor(s, d);
  };
  for (std::size_t i = 0; i < points; ++i) {
    const T t = static_cast<T>(i) * static_cast<T>(length - 1) / static_cast<T>(points - 1);
    auto lo = static_cast<std::size_t>(t);
    if (lo >= length - 1) lo = length - 2;
    const T frac = t - static_cast<T>(lo);
    const T a = curve(lo), b = curve(lo + 1);
    out[i] = a + frac * (b - a);
    if (!std::isfinite(out[i])) return core::Error{"a descriptor curve value is not finite"};
  }
  return true;
}

/// Full scale of a descriptor for inputs in [0, adc_max] and window length N: the largest value it
/// can take (RMS, MAV: adc_max; VAR: adc_max^2 N/(N-1); centred variance: adc_max^2 N/(4(N-1));
/// waveform length: adc_max (N-1)). T: double, or float on a microcontroller.
template <class T = double>
constexpr T DescriptorFullScale(Descriptor d, std::size_t window_length, std::type_identity_t<T> adc_max) {
  const auto n = static_cast<T>(window_length);
  const T nm1 = n > T{1} ? n - T{1} : T{1};
  switch (d) {
    case Descriptor::kRms:
    case Descriptor::kMav:
      return adc_max;
    case Descriptor::kVar:
      return adc_max * adc_max * n / nm1;
    case Descriptor::kCentredVariance:
      return adc_max * adc_max * n / (T{4} * nm1);
    case Descriptor::kWaveformLength:
      return adc_max * nm1;
  }
  return adc_max;
}

/// 8-bit output as on the microcontroller: round(255 * value / full scale), saturated to 0..255.
template <class T = double>
constexpr std::uint8_t QuantiseDescriptor8(std::type_identity_t<T> value, Descriptor d, std::size_t window_length,
                                           std::type_identity_t<T> adc_max) {
  const T q = T{255} * value / DescriptorFullScale<T>(d, window_length, adc_max);
  if (!(q > T{0})) return 0;  // also maps NaN to 0
  if (q >= T{255}) return 255;
  return static_cast<std::uint8_t>(q + T{0.5});
}

}  // namespace underfoot::features
