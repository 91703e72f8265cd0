#pragma once
/// Features of recipe windows (docs/recipes.md, [[features]]): one plan compiled from the recipe,
/// used by batch extraction over whole runs and by the streaming windower alike, so both give the
/// same numbers by construction (the same function on the same window samples; a test checks it).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/segmenter.hpp"
#include "underfoot/features/window_descriptors.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"

namespace underfoot::pipelines {

class FeaturePlan {
 public:
  explicit FeaturePlan(const Recipe& recipe);

  [[nodiscard]] std::size_t size() const { return names_.size(); }
  [[nodiscard]] const std::vector<std::string>& names() const { return names_; }
  /// For each feature, the streams it needs (bit set over Recipe::streams).
  [[nodiscard]] const std::vector<std::uint32_t>& streams() const { return streams_; }
  /// The features computable from the streams in `present`, in plan order.
  [[nodiscard]] std::vector<std::size_t> Columns(std::uint32_t present) const;
  /// A knn_vote's group of each of `columns`, numbered in order of first appearance: by
  /// "descriptor" (the statistic, the band, the descriptor of a curve; every correlation is one
  /// group), or by "channel" (the channel; every correlation is one group).
  [[nodiscard]] std::vector<std::size_t> VoteGroups(std::span<const std::size_t> columns,
                                                    std::string_view vote_by) const;
  /// Makes `spec` the model of a view of `columns`: a knn_vote (vote_by other than "given") gets its
  /// groups from VoteGroups; other kinds are left as they are. Throws std::invalid_argument when
  /// the features make more than kMaxVoteGroups groups.
  void ResolveModelSpec(models::train::ModelSpec& spec, std::span<const std::size_t> columns) const;

  /// Reusable buffers of one thread. Not copyable: `spectral` points into `fft`.
  struct Scratch {
    Scratch() = default;
    Scratch(Scratch&&) = default;
    Scratch& operator=(Scratch&&) = default;
    Scratch(const Scratch&) = delete;
    Scratch& operator=(const Scratch&) = delete;

    std::vector<features::Complex<double>> fft;  // one FFT scratch per entry of `spectral`
    /// Entry 0 serves every channel whose spectrum one descriptor reads; each channel whose
    /// spectrum two or more read (spectral_centroid and band energies) has its own, so that its
    /// FFT runs once per window.
    std::vector<features::SpectralScratch<double>> spectral;
    std::vector<double> values;
  };
  [[nodiscard]] Scratch MakeScratch() const;

  /// The features of one window. `window[c]` is recipe channel c's window (window_samples values) or
  /// empty when its streams are missing; those features are written as NaN. Throws
  /// std::runtime_error naming the feature if a descriptor refuses the window.
  void Compute(std::span<const std::span<const double>> window, std::span<double> out, Scratch& scratch) const;

 private:
  const Recipe* recipe_;
  std::vector<std::string> names_;
  std::vector<std::uint32_t> streams_;
  struct VoteKey {
    std::string channel, descriptor;
  };
  std::vector<VoteKey> keys_;                                // per feature
  std::vector<std::vector<features::FrequencyBand>> bands_;  // per block
  std::size_t max_nfft_ = 0;
  std::vector<std::size_t> spectral_slot_;  // per channel: its entry of Scratch::spectral
  std::size_t num_spectral_slots_ = 1;
};

/// The windows of protocols (a)/(b): per run, inside partitions, with their features.
struct WindowSet {
  std::size_t num_features = 0;
  std::vector<double> features;  ///< rows x num_features, NaN where a stream is missing
  std::vector<std::int32_t> label;
  std::vector<std::uint32_t> run;        ///< index into the runs
  std::vector<std::uint32_t> partition;  ///< global partition id
  std::vector<std::size_t> start;        ///< first clock sample
  std::vector<std::size_t> length;       ///< clock samples (the window length, or the segment's)
  std::vector<std::int32_t> partition_label;
  std::size_t dropped_invalid = 0;  ///< windows over a gap or an invalid derived value
  std::size_t dropped_across = 0;   ///< segments (strides, contacts) across a partition boundary
  /// What the segmenter dropped (warm-up strides, contacts too short, too long or truncated).
  core::SegmenterCounters segmenter{};
  std::size_t dropped_unlabelled = 0;  ///< per-sample labels: windows whose last sample is unlabelled
  [[nodiscard]] std::size_t rows() const { return label.size(); }
  [[nodiscard]] std::span<const double> Row(std::size_t r) const {
    return {features.data() + r * num_features, num_features};
  }
};

/// One segment of a run: its first clock sample and its length.
struct SegmentCut {
  std::size_t start = 0, length = 0;
};

/// The segments the recipe's segmenter ([segments]; fixed windows by default) cuts from clock samples
/// [begin, end) of a run, a fresh segmenter starting at `begin`, in order. `counters`, when given,
/// receives what the segmenter dropped.
std::vector<SegmentCut> CutSegments(const Recipe& recipe, const RunSignals& run, std::size_t begin, std::size_t end,
                                    core::SegmenterCounters* counters = nullptr);

/// Cuts every run into partitions and windows and computes the features, on `threads` threads.
/// The same as ExtractRunWindows of each run appended in run order (AppendWindows): run indices are
/// positions in `runs`, partition ids count the partitions of all runs in run order.
WindowSet ExtractWindows(const Recipe& recipe, const FeaturePlan& plan, const std::vector<RunSignals>& runs,
                         std::size_t threads, const std::function<void(std::size_t, std::size_t)>& progress = {});

/// The windows of one run alone, with their features: run index 0 and partition ids 0, 1, ... of its
/// own partitions. Throws DataError naming the run and the window's time if a descriptor refuses a window.
WindowSet ExtractRunWindows(const Recipe& recipe, const FeaturePlan& plan, const RunSignals& run);

/// Appends `part` (windows numbered as by ExtractRunWindows or ExtractWindows: runs and partitions
/// from 0) after the windows of `into`: its run indices are shifted by `run_offset`, its partition ids
/// by the number of partitions `into` has, and the dropped-window counts are added. `into` takes
/// part's num_features when it has no windows yet; otherwise they must agree (std::invalid_argument).
void AppendWindows(WindowSet& into, const WindowSet& part, std::uint32_t run_offset);

/// Streaming windower: fed one clock sample of every recipe channel at a time; when the recipe's
/// segmenter completes a segment (every hop samples once a window is full, for fixed windows) it
/// yields the segment's features. Segments containing an invalid sample are skipped (counted).
class WindowStreamer {
 public:
  WindowStreamer(const Recipe& recipe, const FeaturePlan& plan, std::uint32_t streams_present);
  /// `sample[c]` is channel c's value (ignored for channels whose streams are missing). Returns true
  /// when `features_out` (plan.size() values) holds the features of the window ending at this sample.
  bool Step(std::span<const double> sample, bool valid, std::span<double> features_out);
  [[nodiscard]] std::size_t skipped_invalid() const { return skipped_; }

 private:
  const Recipe& recipe_;
  const FeaturePlan& plan_;
  std::vector<bool> present_;  // per channel
  core::Segmenter segmenter_;
  std::size_t capacity_;                   // the longest segment and its lag
  std::vector<std::vector<double>> ring_;  // per channel, capacity_ samples
  std::vector<std::vector<double>> linear_;
  std::vector<std::span<const double>> window_;  // per channel, into linear_
  std::size_t head_ = 0, k_ = 0;                 // the next sample's place in the ring, and its index
  core::SegmentValidity validity_;
  std::size_t skipped_ = 0;
  FeaturePlan::Scratch scratch_;
};

}  // namespace underfoot::pipelines
