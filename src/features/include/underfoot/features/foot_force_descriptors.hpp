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
#include <string_view>
#include <type_traits>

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
