#pragma once
/// The segmenter block (docs/recipes.md, [segments]): where a stream of clock samples is cut into the
/// segments whose descriptors a model classifies, heap-free, one sample at a time. Three kinds:
///
/// - kWindows: fixed windows of `length` samples every `hop` samples, the first ending at sample
///   length - 1 after a Reset (the window grid of every recipe so far).
/// - kStrides: a walking robot's strides, from one foot-contact onset of a key channel to the next,
///   by core::StrideSegmenter (its Schmitt trigger, refractory period, warm-up and steadiness rule);
///   only steady strides become segments.
/// - kContacts: impacts, each contact of a key channel with `margin` samples of signal before and
///   after it: the contact starts at the first sample >= on_threshold (once the key has been seen
///   <= off_threshold) and ends at the last sample before one <= off_threshold that is followed by
///   `margin` samples without a new onset; an onset inside those samples continues the same contact
///   (heel-strike chatter does not split an impact). Contacts shorter than min_contact_samples or
///   longer than max_contact_samples, and contacts without `margin` samples before them since the
///   Reset, are dropped (counted). This is the joint segmentation of the impact pad (Table I of the
///   impact-pad paper: the contact phase with half a second of signal either side) on one score;
///   a recipe's derived channel (docs/recipes.md) makes the score, e.g. abs(az - 1).
///
/// Every segment ends at or just before the sample that completes it: Step returns its length and
/// its lag, the samples between its last sample and the current one (0 for windows and contacts
/// with a margin, 1 for strides, which end when the next stride's onset arrives). A consumer
/// keeping the last max_length() + max_lag() samples therefore holds every segment when it is
/// emitted; batch code reads the same samples from the whole run. State is fixed-width (the same on
/// the host and the microcontroller, docs/mcu.md); counts wrap after 2^32 samples and only their
/// differences are used.
#include <cstdint>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/stride_segmenter.hpp"

namespace underfoot::core {

enum class SegmentType : std::uint8_t { kWindows, kStrides, kContacts };

struct WindowSegmentConfig {
  std::uint32_t length = 100;  ///< samples of a window, >= 2
  std::uint32_t hop = 50;      ///< samples from one window's start to the next, >= 1
};

struct ContactSegmentConfig {
  double on_threshold = 1.0;   ///< the key at or above it starts a contact
  double off_threshold = 0.5;  ///< the key at or below it ends one; below on_threshold
  std::uint32_t min_contact_samples = 2;
  std::uint32_t max_contact_samples = 1000;
  std::uint32_t margin_samples = 0;  ///< signal kept before and after the contact
};

struct SegmenterConfig {
  SegmentType type = SegmentType::kWindows;
  WindowSegmentConfig windows{};
  StrideSegmenterConfig strides{};  ///< kStrides (mode kContactOnset or kFixedCount)
  ContactSegmentConfig contacts{};
};

/// What Step says: the segment made of the `length` samples that end `lag` samples before the
/// current one (its last sample is the current one when lag = 0); length 0 when none ends here.
struct Segment {
  std::uint32_t length = 0;
  std::uint32_t lag = 0;
  [[nodiscard]] constexpr explicit operator bool() const { return length != 0; }
};

/// What the segmenter dropped, since it was made.
struct SegmenterCounters {
  std::uint32_t segments = 0;
  std::uint32_t warmup = 0;     ///< strides skipped as warm-up or not yet steady
  std::uint32_t too_short = 0;  ///< contacts shorter than min_contact_samples
  std::uint32_t too_long = 0;   ///< strides longer than max_stride_samples, contacts longer than max_contact_samples
  std::uint32_t truncated = 0;  ///< contacts without their leading margin since the Reset
};

/// Whether a segment holds only valid samples (no gap, no invalid derived value), for a stream of
/// samples: it keeps the sample after the last invalid one, so a segment of any length and lag is
/// judged in O(1). Batch code gets the same answer from a prefix count of invalid samples.
class SegmentValidity {
 public:
  /// Sample k (counted as the segmenter's, from 0 after a Reset of both) is `valid` or not; returns
  /// whether `segment`, what the segmenter's Step returned for sample k, holds no invalid sample
  /// (false when it is empty). The current sample belongs to the segment only when its lag is 0;
  /// the lag is 0 or 1, as the Segmenter emits (with a larger lag an invalid sample after the
  /// segment would count).
  bool Step(std::uint64_t k, Segment segment, bool valid) {
    const bool clean = segment && next_valid_ + segment.lag + segment.length <= k + 1 && (valid || segment.lag > 0);
    if (!valid) next_valid_ = k + 1;
    return clean;
  }
  void Reset() { next_valid_ = 0; }

 private:
  std::uint64_t next_valid_ = 0;
};

class Segmenter {
 public:
  static constexpr Expected<Segmenter> Make(const SegmenterConfig& c) {
    switch (c.type) {
      case SegmentType::kWindows:
        if (c.windows.length < 2 || c.windows.hop < 1) {
          return Error{"SegmenterConfig.windows needs length >= 2 and hop >= 1"};
        }
        return Segmenter(c, StrideSegmenter{});
      case SegmentType::kStrides: {
        const auto strides = StrideSegmenter::Make(c.strides);
        if (!strides) return strides.error();
        return Segmenter(c, *strides);
      }
      case SegmentType::kContacts: {
        const auto& k = c.contacts;
        if (!(k.off_threshold < k.on_threshold)) {
          return Error{"SegmenterConfig.contacts.off_threshold must be below on_threshold"};
        }
        if (k.min_contact_samples < 1 || k.max_contact_samples < k.min_contact_samples) {
          return Error{"SegmenterConfig.contacts needs 1 <= min_contact_samples <= max_contact_samples"};
        }
        if (k.max_contact_samples > 0x3FFFFFFFU || k.margin_samples > 0x3FFFFFFFU ||
            k.max_contact_samples + 2U * k.margin_samples < 2U) {
          return Error{"SegmenterConfig.contacts: a segment must hold 2 to 2^31 samples"};
        }
        return Segmenter(c, StrideSegmenter{});
      }
    }
    return Error{"SegmenterConfig.type is not a segment type"};
  }
  Segmenter() = default;

  /// The next sample's key value (the key channel; windows ignore it).
  Segment Step(double key) {
    const std::uint32_t i = index_++;
    switch (config_.type) {
      case SegmentType::kWindows: {
        const auto& w = config_.windows;
        if (i + 1U < w.length || (i + 1U - w.length) % w.hop != 0) return {};
        return Emit(w.length, 0);
      }
      case SegmentType::kStrides:
        switch (strides_.Step(key)) {
          case StrideEvent::kStrideAccepted:
            return Emit(static_cast<std::uint32_t>(strides_.last_stride_length()), 1);
          case StrideEvent::kStrideSkipped:
            ++counters_.warmup;
            return {};
          case StrideEvent::kStrideRejected:
            ++counters_.too_long;
            return {};
          default:
            return {};
        }
      case SegmentType::kContacts:
        return StepContact(i, key);
    }
    return {};
  }

  /// Starts afresh: the window grid restarts, a stride or contact in progress is forgotten (the
  /// configuration and the counters stay).
  void Reset() {
    index_ = 0;
    strides_.Reset();
    state_ = ContactState::kIdle;
    armed_ = false;
  }

  /// The longest segment, and the largest lag, it can emit.
  [[nodiscard]] constexpr std::uint32_t max_length() const {
    switch (config_.type) {
      case SegmentType::kWindows:
        return config_.windows.length;
      case SegmentType::kStrides:
        return config_.strides.mode == SegmentationMode::kFixedCount ? config_.strides.fixed_stride_samples
                                                                     : config_.strides.max_stride_samples;
      case SegmentType::kContacts:
        return config_.contacts.max_contact_samples + 2U * config_.contacts.margin_samples;
    }
    return 0;
  }
  [[nodiscard]] constexpr std::uint32_t max_lag() const {
    return config_.type == SegmentType::kStrides ||
                   (config_.type == SegmentType::kContacts && config_.contacts.margin_samples == 0)
               ? 1U
               : 0U;
  }
  [[nodiscard]] constexpr const SegmenterConfig& config() const { return config_; }
  [[nodiscard]] constexpr const SegmenterCounters& counters() const { return counters_; }

 private:
  enum class ContactState : std::uint8_t { kIdle, kContact, kTrailing, kTooLong };

  constexpr Segmenter(const SegmenterConfig& c, const StrideSegmenter& strides) : config_(c), strides_(strides) {}

  Segment Emit(std::uint32_t length, std::uint32_t lag) {
    ++counters_.segments;
    return {length, lag};
  }

  Segment StepContact(std::uint32_t i, double key) {
    const auto& k = config_.contacts;
    const bool on = key >= k.on_threshold, off = key <= k.off_threshold;
    switch (state_) {
      case ContactState::kIdle:
        if (armed_ && on) {
          onset_ = i;
          state_ = ContactState::kContact;
        } else if (off) {
          armed_ = true;
        }
        return {};
      case ContactState::kTooLong:
        if (off) state_ = ContactState::kIdle;
        return {};
      case ContactState::kTrailing:
        if (on) {
          state_ = ContactState::kContact;  // a bounce: the same contact goes on
          break;
        }
        {
          const std::uint32_t wait = k.margin_samples == 0 ? 1U : k.margin_samples;
          if (i - last_ < wait) return {};
          state_ = ContactState::kIdle;
          const std::uint32_t duration = last_ - onset_ + 1U;
          if (duration < k.min_contact_samples) {
            ++counters_.too_short;
            return {};
          }
          if (onset_ < k.margin_samples) {
            ++counters_.truncated;
            return {};
          }
          return Emit(duration + 2U * k.margin_samples, wait - k.margin_samples);
        }
      case ContactState::kContact:
        if (off) {
          last_ = i - 1U;
          state_ = ContactState::kTrailing;
          return StepContact(i, key);  // a margin of 0 ends the contact here
        }
        break;
    }
    // In contact at sample i.
    if (i - onset_ + 1U > k.max_contact_samples) {
      ++counters_.too_long;
      state_ = ContactState::kTooLong;
    }
    return {};
  }

  SegmenterConfig config_{};
  StrideSegmenter strides_{};
  SegmenterCounters counters_{};
  std::uint32_t index_ = 0;  // samples since the Reset
  // kContacts: the onset and the last contact sample of the contact in progress.
  std::uint32_t onset_ = 0, last_ = 0;
  ContactState state_ = ContactState::kIdle;
  bool armed_ = false;
};

}  // namespace underfoot::core
