#pragma once
/// The live recipe runtime (docs/stream.md, "Recipe models"): samples of several streams, each at
/// its own rate and arriving in any interleaving, put onto the recipe's clock incrementally, with
/// the derived channels, windows, features, classifier and smoothing of the model. Replaying a
/// recording's files gives bit for bit PredictRecording's windows (a test on BorealTC runs): the
/// clock, the interpolation, the gap rule and the per-window view are the batch path's, sample by
/// sample, and both classify through RecipeWindowClassifier.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {

/// Samples buffered per stream while the clock waits for a slower stream; beyond it the oldest
/// sample is dropped and counted (`overflow_dropped`).
inline constexpr std::size_t kMaxBufferedSamples = std::size_t{1} << 16;

struct RecipeLiveConfig {
  /// An optional stream whose newest sample is this much older (on the required streams' clock)
  /// than the required streams' newest is silent: windows fall back to the required view until it
  /// returns. 0 = the default, max(1 s, 3 sample periods of the stream).
  double optional_timeout_s = 0.0;
  /// A time that jumps forward or back by more than this restarts the clock (a device rebooted, a
  /// clock reset). 0 = the default, max(10 s, 10 window lengths).
  double clock_jump_s = 0.0;
  bool keep_features = false;  ///< WindowPrediction::features (the parity test)
};

/// One line out of the live runtime: a classified window or a notice.
struct LiveRecord {
  enum class Kind { kWindow, kStreamSilent, kStreamBack, kClockReset };
  Kind kind = Kind::kWindow;
  WindowPrediction window;  ///< kWindow
  std::size_t stream = 0;   ///< notices about a stream
  double time_s = 0.0;      ///< notices: the clock time (required streams) at which it was noticed
  double since_s = 0.0;     ///< kStreamSilent: the stream's newest sample time; kClockReset: the old time
};

struct LiveStreamCounters {
  std::uint64_t samples = 0;         ///< accepted
  std::uint64_t non_finite = 0;      ///< dropped: NaN or Inf in the time or a value
  std::uint64_t not_increasing = 0;  ///< dropped: a time before the stream's previous one (within the jump limit)
  std::uint64_t duplicate = 0;       ///< dropped: the previous time again
  std::uint64_t overflow_dropped = 0;
  std::uint64_t after_end = 0;  ///< dropped: arrived after the stream was ended
  std::uint64_t silences = 0;   ///< times it went silent (optional streams)
  bool started = false, ended = false, silent = false;
  double first_s = 0.0, last_s = 0.0;
};

struct LiveCounters {
  std::uint64_t clock_samples = 0;
  std::uint64_t windows = 0;
  std::uint64_t skipped_invalid = 0;  ///< window positions no view could classify
  /// Window positions whose features are not finite (a value so large that a sum overflows, e.g.
  /// 1e200 squared): not classified, and the recognizer goes on.
  std::uint64_t skipped_non_finite = 0;
  std::uint64_t clock_resets = 0;
  std::vector<std::uint64_t> view_windows;  ///< per model view
};

class RecipeLiveRecognizer {
 public:
  RecipeLiveRecognizer(const RecipeModel& model, const RecipeLiveConfig& options = {});

  enum class Verdict { kAccepted, kNonFinite, kNotIncreasing, kDuplicate, kAfterEnd };
  /// One sample of stream `stream` (time in seconds, the stream's channels in recipe order); the
  /// records it completes are appended to `out`.
  Verdict Step(std::size_t stream, double time_s, std::span<const double> values, std::vector<LiveRecord>& out);
  /// The stream's input ended (end of file): it has no more samples.
  void EndStream(std::size_t stream, std::vector<LiveRecord>& out);
  /// Every input ended: completes what can be completed.
  void Finish(std::vector<LiveRecord>& out);

  /// The model took or dropped a class (live learning, docs/open_set.md): the windows from now on
  /// are classified and smoothed over its classes (the smoothing starts over; the clock goes on).
  void ModelChanged() { classifier_.ModelChanged(); }
  /// Whether each window keeps its features (WindowPrediction::features): on while a class is
  /// being learned from the windows.
  void KeepFeatures(bool keep) { options_.keep_features = keep; }

  /// The time of the next clock sample (the recording's time, seconds), the clock's start before
  /// its first sample; NaN while the clock has not started.
  [[nodiscard]] double clock_time_s() const {
    return clock_started_ ? t0_ + static_cast<double>(k_) / recipe_.clock_rate_hz
                          : std::numeric_limits<double>::quiet_NaN();
  }

  /// The time of the clock's first sample; NaN while the clock has not started.
  [[nodiscard]] double clock_start_s() const { return clock_started_ ? t0_ : std::numeric_limits<double>::quiet_NaN(); }

  [[nodiscard]] const LiveCounters& counters() const { return counters_; }
  [[nodiscard]] const std::vector<LiveStreamCounters>& stream_counters() const { return streams_; }
  [[nodiscard]] double optional_timeout_s(std::size_t stream) const { return timeout_[stream]; }
  [[nodiscard]] double clock_jump_s() const { return jump_; }
  [[nodiscard]] const RecipeModel& model() const { return model_; }

 private:
  struct Buffer {
    std::vector<double> t, v;  // times and channel values (width per sample), from `head`
    std::size_t head = 0;
    void Clear() {
      t.clear();
      v.clear();
      head = 0;
    }
    [[nodiscard]] std::size_t size() const { return t.size() - head; }
  };
  void ResetClock();
  void Advance(std::vector<LiveRecord>& out);
  double RequiredNewest() const;
  void EmitClockSample(std::vector<LiveRecord>& out);

  const RecipeModel& model_;
  const Recipe& recipe_;
  RecipeLiveConfig options_;
  std::vector<double> timeout_;
  double jump_ = 0.0;
  std::vector<Buffer> buffers_;
  std::vector<LiveStreamCounters> streams_;
  std::vector<std::size_t> channel_base_;
  std::vector<double> gap_;  // per stream, 3 periods
  bool clock_started_ = false;
  double t0_ = 0.0;
  std::uint64_t k_ = 0;
  // Per clock sample being made.
  std::vector<double> values_;
  std::vector<std::uint8_t> stream_valid_;
  // Segments (fixed windows by default): the ring keeps the longest segment and its lag.
  core::Segmenter segmenter_;
  std::size_t capacity_ = 0;
  std::vector<std::vector<double>> ring_, linear_;
  std::vector<std::span<const double>> window_;
  std::size_t ring_head_ = 0;
  std::uint64_t segment_index_ = 0;
  core::SegmentValidity full_, required_;  // over every stream, over the required ones
  RecipeWindowClassifier classifier_;
  LiveCounters counters_;
  std::chrono::steady_clock::time_point push_start_{};
};

/// The JSON line (ending in '\n') of a window or a notice, as `underfoot stream` writes it
/// (docs/stream.md, "Recipe models"): every number with 17 significant digits, so that a parsed
/// line equals the batch path's doubles bit for bit.
std::string FormatRecipeRecord(const RecipeModel& model, const LiveRecord& record);

/// Reads the text lines of a live recipe input (docs/stream.md, "Recipe lines"): `time,v1,...,vn` in
/// the recipe's column order for one stream's own input, or `stream,time,v1,...` on a shared input;
/// a header line first (names, as in the stream's files) maps the columns by name instead, as the
/// stream's `columns` do from the start. A stream's own input is split at its `delimiter`; a leading
/// byte-order mark, empty lines and lines starting with '#' are skipped.
class RecipeLineParser {
 public:
  /// `stream` = the stream of an input of its own; nullopt = a shared input.
  RecipeLineParser(const Recipe& recipe, std::optional<std::size_t> stream);

  /// kMissing: a line with a missing cell under streams.*.missing = "skip_row" (dropped, counted,
  /// as the batch reader drops the row).
  enum class Status { kSample, kHeader, kSkipped, kBad, kMissing };
  struct Result {
    Status status = Status::kSkipped;
    std::size_t stream = 0;
    double time_s = 0.0;
    std::span<const double> values;  ///< into the parser's buffer, valid until the next Parse
    std::size_t column = 0;          ///< kBad: 1-based field of the problem
    std::string error;               ///< kBad
    enum class Problem {
      kNone,
      kFieldCount,
      kNotANumber,
      kNonFinite,
      kUnknownStream,
      kHeader
    } problem = Problem::kNone;
  };
  Result Parse(std::string_view line);

 private:
  struct Layout {
    bool header = false;     // columns by name (a header line was seen)
    std::size_t fields = 0;  // fields per line (without the stream name)
    std::size_t time_field = 0;
    std::vector<std::size_t> channel_field;  // per channel of the stream
  };
  const Recipe& recipe_;
  std::optional<std::size_t> stream_;
  std::vector<Layout> layouts_;  // per stream
  std::vector<bool> first_line_seen_;
  std::vector<double> values_;
  std::vector<std::string_view> fields_;
};

}  // namespace underfoot::pipelines
