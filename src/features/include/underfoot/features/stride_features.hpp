#pragma once
/// Per-stride feature vectors of the foot-force method, streaming and heap-free.
///
/// Each sample of both feet updates one N-sample sliding window per foot (default N = M/2, an
/// overlapped half-stride window) and appends every descriptor's value to that stride's descriptor
/// curve. When the segmenter closes a steady stride, each curve (length L = the stride's length in
/// samples) is sampled at d points t_i = i (L-1)/(d-1), i = 0..d-1, by linear interpolation, giving
/// the feature vector of the method ("the descriptor curve sampled at d = 20 points"). With
/// FeetMode::kBoth the left foot's d points are followed by the right foot's.
/// Training (batch) runs this very code over a recording, so features match the robot's exactly.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/core/stride_segmenter.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"

namespace underfoot::features {

enum class FeetMode : std::uint8_t { kLeft = 0, kRight = 1, kBoth = 2 };

constexpr std::string_view FeetModeName(FeetMode f) {
  return f == FeetMode::kLeft ? "left" : (f == FeetMode::kRight ? "right" : "both");
}

struct StrideFeatureConfig {
  /// Sliding window length N in samples (default M/2 = 38 at the default walking speed).
  std::size_t window_length = 38;
  /// Points d sampled from each descriptor curve per stride and foot.
  std::size_t points = 20;
  /// Which feet contribute to the feature vector.
  FeetMode feet = FeetMode::kBoth;
  /// Emit descriptor values quantised to 8 bits (0..255 of full scale) as on the microcontroller.
  bool quantise_8bit = false;
  /// Largest ADC count (10-bit ADC: 1023); sets the 8-bit full scale.
  double adc_max = 1023.0;
  /// Stride segmentation on the left foot's force.
  core::StrideSegmenterConfig segmenter{};
};

/// kMaxWindow: capacity for N; kMaxStride: capacity for a stride's curve (>= max_stride_samples);
/// kMaxPoints: capacity for d.
template <std::size_t kMaxWindow = 256, std::size_t kMaxStride = 512, std::size_t kMaxPoints = 64>
class StrideFeatureExtractor {
 public:
  static constexpr std::size_t kMaxDim = 2 * kMaxPoints;

  static core::Expected<StrideFeatureExtractor> Make(const StrideFeatureConfig& c) {
    if (c.window_length < 2 || c.window_length > kMaxWindow) {
      return core::Error{"StrideFeatureConfig.window_length must be in 2..kMaxWindow (VAR divides by N-1)"};
    }
    if (c.points < 2 || c.points > kMaxPoints) {
      return core::Error{"StrideFeatureConfig.points must be in 2..kMaxPoints"};
    }
    if (c.segmenter.max_stride_samples > kMaxStride) {
      return core::Error{"StrideFeatureConfig.segmenter.max_stride_samples exceeds kMaxStride"};
    }
    if (c.segmenter.min_stride_samples < c.points / 2) {
      return core::Error{"StrideFeatureConfig.segmenter.min_stride_samples is too short for the points"};
    }
    if (!(c.adc_max > 0.0)) return core::Error{"StrideFeatureConfig.adc_max must be > 0"};
    auto seg = core::StrideSegmenter::Make(c.segmenter);
    if (!seg) return seg.error();
    auto win = core::SlidingWindowStats<kMaxWindow, std::int32_t>::Make({.window_length = c.window_length});
    if (!win) return win.error();
    StrideFeatureExtractor e;
    e.config_ = c;
    e.segmenter_ = seg.value();
    e.window_[0] = win.value();
    e.window_[1] = win.value();
    return e;
  }

  StrideFeatureExtractor() = default;

  /// Feeds one sample of both feet (integer ADC counts, so the window sums are exact). Returns the
  /// segmenter's event; after kStrideAccepted, Features(d) holds the feature vector of the stride
  /// that just ended. O(kNumDescriptors) per sample, plus O(kNumDescriptors * dim) at a stride's end.
  core::StrideEvent Step(std::int32_t left, std::int32_t right) {
    window_[0].Step(left);
    window_[1].Step(right);
    const core::StrideEvent ev = segmenter_.Step(left);
    if (ev == core::StrideEvent::kStrideAccepted) {
      Resample();
    }
    if (ev != core::StrideEvent::kNone) curve_length_ = 0;
    if (curve_length_ < kMaxStride) {
      for (std::size_t foot = 0; foot < 2; ++foot) {
        for (std::size_t d = 0; d < kNumDescriptors; ++d) {
          curves_[foot][d][curve_length_] = DescriptorOutput(foot, static_cast<Descriptor>(d));
        }
      }
      ++curve_length_;
    }
    return ev;
  }

  /// The current descriptor value of one foot (0 = left, 1 = right), quantised if configured.
  [[nodiscard]] double DescriptorOutput(std::size_t foot, Descriptor d) const {
    const double v = ComputeDescriptor(window_[foot], d);
    if (!config_.quantise_8bit) return v;
    return QuantiseDescriptor8(v, d, config_.window_length, config_.adc_max);
  }

  /// Feature vector of descriptor d for the last accepted stride (dim() values).
  [[nodiscard]] std::span<const double> Features(Descriptor d) const {
    return std::span<const double>(features_[static_cast<std::size_t>(d)].data(), dim());
  }
  [[nodiscard]] std::size_t dim() const {
    return config_.feet == FeetMode::kBoth ? 2 * config_.points : config_.points;
  }
  [[nodiscard]] std::size_t last_stride_length() const { return segmenter_.last_stride_length(); }
  [[nodiscard]] const StrideFeatureConfig& config() const { return config_; }

  void Reset() {
    segmenter_.Reset();
    window_[0].Reset();
    window_[1].Reset();
    curve_length_ = 0;
  }

 private:
  void Resample() {
    const std::size_t length = curve_length_ < 2 ? 2 : curve_length_;
    const std::size_t d_points = config_.points;
    const std::size_t first_foot = config_.feet == FeetMode::kRight ? 1 : 0;
    const std::size_t last_foot = config_.feet == FeetMode::kLeft ? 0 : 1;
    for (std::size_t d = 0; d < kNumDescriptors; ++d) {
      std::size_t out = 0;
      for (std::size_t foot = first_foot; foot <= last_foot; ++foot) {
        const auto& curve = curves_[foot][d];
        for (std::size_t i = 0; i < d_points; ++i) {
          const double t = static_cast<double>(i) * static_cast<double>(length - 1) / static_cast<double>(d_points - 1);
          auto lo = static_cast<std::size_t>(t);
          if (lo >= length - 1) lo = length - 2;
          const double frac = t - static_cast<double>(lo);
          features_[d][out++] = curve[lo] + frac * (curve[lo + 1] - curve[lo]);
        }
      }
    }
  }

  StrideFeatureConfig config_{};
  core::StrideSegmenter segmenter_{};
  std::array<core::SlidingWindowStats<kMaxWindow, std::int32_t>, 2> window_{};
  std::array<std::array<std::array<double, kMaxStride>, kNumDescriptors>, 2> curves_{};
  std::size_t curve_length_ = 0;
  std::array<std::array<double, kMaxDim>, kNumDescriptors> features_{};
};

}  // namespace underfoot::features
