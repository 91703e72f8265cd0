#pragma once
/// Stride segmentation of a walking robot's foot-force stream, heap-free.
///
/// kContactOnset: a stride starts at each contact onset of the reference foot, found by a Schmitt
/// trigger (force rises to >= on_threshold after having fallen to <= off_threshold) with a refractory
/// period of min_stride_samples, so sensor chatter at heel strike cannot split a stride.
/// kFixedCount: a stride is every `fixed_stride_samples` samples, as in the published method
/// (M = 76 samples at the default walking speed).
/// Warm-up: the first `warmup_strides` complete strides are skipped, and then further strides until
/// the gait is steady (a stride's length is within steady_tolerance of the previous stride's).
/// Strides longer than max_stride_samples (the robot stopped, or a foot never landed) are reported as
/// rejected and restart the steadiness check.
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "underfoot/core/expected.hpp"

namespace underfoot::core {

enum class SegmentationMode : std::uint8_t { kContactOnset, kFixedCount };

struct StrideSegmenterConfig {
  SegmentationMode mode = SegmentationMode::kContactOnset;
  /// Force (ADC counts) at or above which the foot is in contact.
  double on_threshold = 150.0;
  /// Force (ADC counts) at or below which the foot has lifted off; must be < on_threshold.
  double off_threshold = 80.0;
  /// Shortest plausible stride in samples (refractory period after an onset).
  std::uint32_t min_stride_samples = 40;
  /// Longest plausible stride in samples; longer ones are rejected.
  std::uint32_t max_stride_samples = 152;
  /// Stride length M for kFixedCount.
  std::uint32_t fixed_stride_samples = 76;
  /// Complete strides always skipped at the start of a walk.
  std::uint32_t warmup_strides = 2;
  /// Relative stride-length change tolerated between consecutive steady strides, in (0, 1];
  /// applied in 32-bit fixed point (round(tolerance x 2^32)), alike on every machine.
  double steady_tolerance = 0.15;
};

/// What the segmenter says about one sample.
enum class StrideEvent : std::uint8_t {
  kNone,            ///< inside a stride (or before the first onset)
  kStrideStart,     ///< this sample opens a stride; no complete stride ends here
  kStrideAccepted,  ///< the stride that just ended is steady and usable; this sample opens the next
  kStrideSkipped,   ///< the stride that just ended was warm-up or not yet steady; this sample opens the next
  kStrideRejected,  ///< the stride that just ended was implausibly long; this sample opens the next
};

class StrideSegmenter {
 public:
  /// constexpr: a configuration can be checked and converted at compile time (the firmware then
  /// runs Step(std::int32_t) without any double arithmetic; docs/mcu.md).
  static constexpr Expected<StrideSegmenter> Make(const StrideSegmenterConfig& c) {
    if (!(c.off_threshold < c.on_threshold)) {
      return Error{"StrideSegmenterConfig.off_threshold must be below on_threshold"};
    }
    if (!(c.off_threshold > -2147483648.0 && c.on_threshold < 2147483647.0)) {
      return Error{"StrideSegmenterConfig thresholds must be within the 32-bit ADC range"};
    }
    if (c.min_stride_samples < 2 || c.max_stride_samples < c.min_stride_samples) {
      return Error{"StrideSegmenterConfig needs 2 <= min_stride_samples <= max_stride_samples"};
    }
    if (c.mode == SegmentationMode::kFixedCount && c.fixed_stride_samples < 2) {
      return Error{"StrideSegmenterConfig.fixed_stride_samples must be >= 2"};
    }
    if (!(c.steady_tolerance > 0.0 && c.steady_tolerance <= 1.0)) {
      return Error{"StrideSegmenterConfig.steady_tolerance must be in (0, 1]"};
    }
    return StrideSegmenter(c);
  }
  StrideSegmenter() = default;

  /// Feeds the reference foot's force for one sample.
  StrideEvent Step(double reference_force) {
    return Advance(reference_force >= config_.on_threshold, reference_force <= config_.off_threshold);
  }
  /// The same for an integer force (ADC counts) in integer arithmetic only: force >= on_threshold
  /// is force >= ceil(on_threshold) and force <= off_threshold is force <= floor(off_threshold),
  /// so Step(n) == Step(double(n)).
  StrideEvent Step(std::int32_t reference_force) {
    return Advance(reference_force >= on_count_, reference_force <= off_count_);
  }

  /// Length in samples of the stride that ended at the last boundary.
  [[nodiscard]] std::size_t last_stride_length() const { return last_length_; }
  /// Samples seen since the current stride started (0 before the first onset).
  [[nodiscard]] std::size_t samples_in_stride() const { return started_ ? index_ - start_index_ + 1 : 0; }
  [[nodiscard]] const StrideSegmenterConfig& config() const { return config_; }

  /// Starts afresh (the configuration and what was derived from it stay).
  void Reset() {
    index_ = start_index_ = completed_ = previous_length_ = last_length_ = 0;
    in_contact_ = started_ = steady_ = false;
    armed_ = config_.mode == SegmentationMode::kFixedCount;
  }

 private:
  static constexpr std::int32_t Ceil(double t) {
    const auto i = static_cast<std::int32_t>(t);  // toward zero
    return static_cast<double>(i) < t ? i + 1 : i;
  }
  static constexpr std::int32_t Floor(double t) {
    const auto i = static_cast<std::int32_t>(t);
    return static_cast<double>(i) > t ? i - 1 : i;
  }
  constexpr explicit StrideSegmenter(const StrideSegmenterConfig& c)
      : config_(c),
        tolerance_q32_(static_cast<std::uint64_t>(c.steady_tolerance * 4294967296.0 + 0.5)),
        on_count_(Ceil(c.on_threshold)),
        off_count_(Floor(c.off_threshold)),
        armed_(c.mode == SegmentationMode::kFixedCount) {}

  // One sample, given whether the force is at or above the contact threshold and at or below the
  // lift-off threshold.
  StrideEvent Advance(bool at_or_above_on, bool at_or_below_off) {
    ++index_;
    bool boundary = false;
    if (config_.mode == SegmentationMode::kFixedCount) {
      boundary = (index_ - 1) % config_.fixed_stride_samples == 0;
    } else {
      if (!in_contact_ && armed_ && at_or_above_on) {
        in_contact_ = true;
        boundary = !started_ || (index_ - start_index_) >= config_.min_stride_samples;
      } else if (in_contact_ && at_or_below_off) {
        in_contact_ = false;
      }
      // The first onset counts only after the foot has been seen off the ground.
      if (!armed_ && at_or_below_off) armed_ = true;
    }
    if (!boundary) return StrideEvent::kNone;
    if (!started_) {
      started_ = true;
      start_index_ = index_;
      return StrideEvent::kStrideStart;
    }
    const std::uint32_t length = index_ - start_index_;
    last_length_ = length;
    start_index_ = index_;
    if (length > config_.max_stride_samples) {
      previous_length_ = 0;
      steady_ = false;
      return StrideEvent::kStrideRejected;
    }
    ++completed_;
    // |L - L_prev| <= tolerance x L_prev, in 32-bit fixed point (both lengths < 2^32 and the
    // tolerance <= 1, so neither side overflows 64 bits): exact integers on every machine.
    const std::uint64_t change = length > previous_length_ ? length - previous_length_ : previous_length_ - length;
    const bool similar = previous_length_ != 0 && (change << 32U) <= tolerance_q32_ * previous_length_;
    previous_length_ = length;
    if (completed_ <= config_.warmup_strides) return StrideEvent::kStrideSkipped;
    if (!steady_) {
      if (!similar) return StrideEvent::kStrideSkipped;
      steady_ = true;
    }
    return StrideEvent::kStrideAccepted;
  }

  StrideSegmenterConfig config_{};
  std::uint64_t tolerance_q32_ = 0;  // round(steady_tolerance x 2^32)
  std::int32_t on_count_ = 0, off_count_ = 0;
  // Fixed-width state: the same layout on the host and the microcontroller (docs/mcu.md). The
  // counts wrap after 2^32 samples (6.8 years at 20 Hz); differences of them stay exact.
  std::uint32_t index_ = 0;        // samples seen
  std::uint32_t start_index_ = 0;  // sample index (1-based) that opened the current stride
  std::uint32_t completed_ = 0;
  std::uint32_t previous_length_ = 0;
  std::uint32_t last_length_ = 0;
  bool in_contact_ = false;
  bool armed_ = false;
  bool started_ = false;
  bool steady_ = false;
};

}  // namespace underfoot::core
