#pragma once
/// The recipe front end without a heap (issue 21, docs/mcu.md "Recipe models"): several streams at
/// their own rates put onto the recipe's clock sample by sample, the derived channels, the windows
/// and every window descriptor, in double, in fixed arrays sized by template parameters. It is
/// the host's live recognizer (pipelines::RecipeLiveRecognizer) rule for rule: the prediction
/// clock (the required streams' latest first sample; an optional stream valid only where it has
/// samples), linear interpolation as np.interp between the two samples around each clock sample
/// (or hold), the gap rule (an interval over 3 periods invalidates the clock samples inside), the
/// silence of an optional stream measured on the required streams' clock, clock jumps, and the
/// view of each window (every stream valid over it, else the required streams). The features are
/// those of pipelines::FeaturePlan::Compute, through the same descriptor functions, so a window
/// gives the host's numbers (a test compares them bit for bit). `underfoot export` writes the
/// RecipeFrontEndSpec of a recipe model as constexpr data.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/segmenter.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/features/window_descriptors.hpp"

namespace underfoot::features {

/// A derived channel's postfix program (pipelines::Expression's code, docs/recipes.md).
enum class RecipeOp : std::uint8_t { kConst, kChannel, kNeg, kAdd, kSub, kMul, kDiv, kAbs, kSqrt, kMin, kMax };

struct RecipeInstr {
  RecipeOp op = RecipeOp::kConst;
  std::uint16_t channel = 0;
  double value = 0.0;
};

struct RecipeStreamInfo {
  std::uint16_t first_channel = 0;  ///< its first channel among all channels
  std::uint16_t channels = 0;
  bool required = true;
  double gap_s = 0.0;               ///< 3 periods at the model's rate
  double optional_timeout_s = 1.0;  ///< optional streams: the silence after which it is not waited for
};

struct RecipeDerivedInfo {
  std::uint16_t first_instr = 0, instrs = 0;
  std::uint32_t streams = 0;  ///< the streams it needs (bit set)
};

enum class RecipeBlockKind : std::uint8_t { kStats, kBands, kCorrelations, kCurves };

struct RecipeBlockInfo {
  RecipeBlockKind kind = RecipeBlockKind::kStats;
  std::uint16_t first_channel = 0, channels = 0;  ///< into RecipeFrontEndSpec::block_channels (stats, bands)
  std::uint16_t first_stat = 0, stats = 0;        ///< into ::stats
  std::uint16_t first_band = 0, bands = 0;        ///< into ::bands
  std::uint32_t nfft = 0;                         ///< bands: the FFT length; stats: 0 (the smallest for the window)
  bool log = false, hann = false;
  std::uint16_t first_pair = 0, pairs = 0;    ///< into ::pairs (two channel indices each)
  std::uint16_t first_curve = 0, curves = 0;  ///< into ::curves (descriptor curves)
  std::uint32_t curve_window = 0, curve_points = 0;
};

/// A recipe model's front end as plain data (constexpr in an exported header).
struct RecipeFrontEndSpec {
  std::span<const RecipeStreamInfo> streams;
  std::uint16_t num_stream_channels = 0, num_channels = 0;
  std::span<const std::uint32_t> channel_streams;  ///< per channel: the streams it needs
  std::span<const RecipeDerivedInfo> derived;
  std::span<const RecipeInstr> program;
  std::uint16_t max_stack = 1;  ///< the deepest derived program's stack
  double clock_rate_hz = 100.0;
  bool hold = false;  ///< clock.method = "hold"
  /// Clock samples: fixed windows of `window` every `hop`. With strides or contacts (`segments`,
  /// docs/recipes.md [segments]) `window` is the ring of samples kept, the longest segment and its
  /// lag, and `hop` is unused.
  std::uint32_t window = 0, hop = 0;
  core::SegmenterConfig segments{};  ///< type kWindows: cut by window and hop, its other fields unused
  std::uint16_t segment_key = 0;     ///< strides, contacts: the key channel
  /// The segmenter's configuration (fixed windows: from window and hop).
  [[nodiscard]] constexpr core::SegmenterConfig Segments() const {
    core::SegmenterConfig c = segments;
    if (c.type == core::SegmentType::kWindows) c.windows = {window, hop};
    return c;
  }
  std::span<const RecipeBlockInfo> blocks;
  std::span<const std::uint16_t> block_channels;
  std::span<const WindowStat> stats;
  std::span<const FrequencyBand> bands;
  std::span<const std::uint16_t> pairs;
  std::span<const Descriptor> curves;
  std::span<const std::uint32_t> feature_streams;  ///< per feature: the streams it needs
  std::uint32_t required_streams = 0, all_streams = 0;
  double clock_jump_s = 10.0;
  [[nodiscard]] constexpr std::size_t num_features() const { return feature_streams.size(); }
};

/// Counters of one stream (fixed width: the same layout on the host and the target).
struct RecipeFrontEndStreamCounters {
  std::uint32_t samples = 0, non_finite = 0, not_increasing = 0, duplicate = 0, overflow_dropped = 0, after_end = 0,
                silences = 0;
};

struct RecipeFrontEndCounters {
  std::uint32_t clock_samples = 0, windows = 0, skipped_invalid = 0, descriptor_errors = 0, clock_resets = 0;
};

/// One completed window (or segment): its number from the clock's start, its last clock sample and
/// its length, the streams valid over all of it (all_streams, required_streams or 0: then no view
/// can classify it and features is empty), and every feature (NaN for the streams not valid).
struct RecipeWindow {
  std::uint32_t index = 0;
  std::uint32_t end_sample = 0;
  std::uint32_t length = 0;
  double end_s = 0.0;
  std::uint32_t valid_streams = 0;
  std::span<const double> features;
};

enum class RecipeSampleVerdict : std::uint8_t {
  kAccepted,
  kNonFinite,
  kNotIncreasing,
  kDuplicate,
  kAfterEnd,
  kNoSuchStream
};

/// kStreams streams of at most kWidth channels, kChannels channels in all (derived included), at
/// most kBuffered samples kept per stream, windows of at most kWindow clock samples, FFTs of at
/// most kNfft points, kFeatures features, at most kStats stats or bands per block, derived
/// programs of at most kStack deep.
template <std::size_t kStreams, std::size_t kWidth, std::size_t kChannels, std::size_t kBuffered, std::size_t kWindow,
          std::size_t kNfft, std::size_t kFeatures, std::size_t kStats, std::size_t kStack>
class RecipeFrontEnd {
 public:
  /// Whether `spec` fits these capacities.
  static constexpr core::Expected<bool> Check(const RecipeFrontEndSpec& s) {
    if (s.streams.empty() || s.streams.size() > kStreams)
      return core::Error{"recipe front end: too many streams for kStreams"};
    if (s.num_channels > kChannels || s.channel_streams.size() != s.num_channels)
      return core::Error{"recipe front end: too many channels"};
    for (const auto& st : s.streams) {
      if (st.channels > kWidth) return core::Error{"recipe front end: a stream has more channels than kWidth"};
      if (!(st.gap_s > 0.0)) return core::Error{"recipe front end: a stream's gap must be > 0"};
    }
    const auto segmenter = core::Segmenter::Make(s.Segments());
    if (!segmenter) return segmenter.error();
    if (s.window < 1 || s.window > kWindow || s.window != segmenter->max_length() + segmenter->max_lag())
      return core::Error{"recipe front end: the window (the longest segment and its lag) does not fit kWindow"};
    if (s.segments.type != core::SegmentType::kWindows && s.segment_key >= s.num_channels)
      return core::Error{"recipe front end: the segments' key channel is not a channel"};
    if (s.num_features() > kFeatures) return core::Error{"recipe front end: too many features for kFeatures"};
    if (s.max_stack > kStack) return core::Error{"recipe front end: a derived program is deeper than kStack"};
    // The streams' channels come first, in stream order; then one derived channel per program.
    std::size_t next_channel = 0;
    for (const auto& st : s.streams) {
      if (st.first_channel != next_channel)
        return core::Error{"recipe front end: the streams' channels are not in order"};
      next_channel += st.channels;
    }
    if (next_channel != s.num_stream_channels || s.num_stream_channels + s.derived.size() != s.num_channels)
      return core::Error{"recipe front end: the channel counts do not add up"};
    for (std::size_t d = 0; d < s.derived.size(); ++d) {
      if (!ProgramFits(s, s.derived[d], s.num_stream_channels + d))
        return core::Error{"recipe front end: a derived program reads a later channel, is too deep or is malformed"};
    }
    std::size_t features = 0;
    for (const auto& b : s.blocks) {
      if (b.stats > kStats || b.bands > kStats)
        return core::Error{"recipe front end: a block has more stats or bands than kStats"};
      if (b.nfft > kNfft) return core::Error{"recipe front end: an FFT is longer than kNfft"};
      if (b.kind != RecipeBlockKind::kCorrelations) {
        if (std::size_t{b.first_channel} + b.channels > s.block_channels.size())
          return core::Error{"recipe front end: a block's channels point past the channel list"};
        for (std::size_t i = 0; i < b.channels; ++i) {
          if (s.block_channels[b.first_channel + i] >= s.num_channels)
            return core::Error{"recipe front end: a block reads a channel that is not there"};
        }
      }
      switch (b.kind) {
        case RecipeBlockKind::kStats:
          if (std::size_t{b.first_stat} + b.stats > s.stats.size())
            return core::Error{"recipe front end: a stats block points past its statistics"};
          features += std::size_t{b.channels} * b.stats;
          break;
        case RecipeBlockKind::kBands:
          if (std::size_t{b.first_band} + b.bands > s.bands.size())
            return core::Error{"recipe front end: a bands block points past its bands"};
          features += std::size_t{b.channels} * b.bands;
          break;
        case RecipeBlockKind::kCorrelations:
          if (2 * (std::size_t{b.first_pair} + b.pairs) > s.pairs.size())
            return core::Error{"recipe front end: a correlation block points past its pairs"};
          for (std::size_t i = 0; i < 2 * std::size_t{b.pairs}; ++i) {
            if (s.pairs[2 * std::size_t{b.first_pair} + i] >= s.num_channels)
              return core::Error{"recipe front end: a correlation reads a channel that is not there"};
          }
          features += b.pairs;
          break;
        case RecipeBlockKind::kCurves:
          if (std::size_t{b.first_curve} + b.curves > s.curves.size() || b.curve_window < 1 || b.curve_points < 2)
            return core::Error{"recipe front end: a curve block's descriptors, window or points are out of range"};
          features += std::size_t{b.channels} * b.curves * b.curve_points;
          break;
        default:
          return core::Error{"recipe front end: a block of an unknown kind"};
      }
    }
    if (features != s.num_features())
      return core::Error{"recipe front end: the blocks' features are not the feature list's"};
    if (NeedsWindowFft(s) && ResolveNfft(0, s.window) > kNfft)
      return core::Error{"recipe front end: the window's FFT is longer than kNfft"};
    if (!(s.clock_rate_hz > 0.0)) return core::Error{"recipe front end: the clock rate must be > 0"};
    return true;
  }

  /// Whether a statistics block asks for the spectral centroid, the one statistic that takes the
  /// window's FFT (its length the smallest power of two >= the window): without one, the FFT
  /// scratch needs only the band blocks' own lengths (kNfft = 1 when there are none).
  static constexpr bool NeedsWindowFft(const RecipeFrontEndSpec& s) {
    for (const auto& b : s.blocks) {
      if (b.kind != RecipeBlockKind::kStats || std::size_t{b.first_stat} + b.stats > s.stats.size()) continue;
      for (std::size_t i = 0; i < b.stats; ++i) {
        if (s.stats[b.first_stat + i] == WindowStat::kSpectralCentroid) return true;
      }
    }
    return false;
  }

  /// Whether derived program `d` (channel `self`) reads only earlier channels, never pops an empty
  /// stack, stays within max_stack and leaves one value.
  static constexpr bool ProgramFits(const RecipeFrontEndSpec& s, const RecipeDerivedInfo& d, std::size_t self) {
    if (std::size_t{d.first_instr} + d.instrs > s.program.size()) return false;
    std::size_t depth = 0;
    for (std::size_t i = d.first_instr; i < std::size_t{d.first_instr} + d.instrs; ++i) {
      const RecipeInstr& in = s.program[i];
      switch (in.op) {
        case RecipeOp::kChannel:
          if (in.channel >= self) return false;
          [[fallthrough]];
        case RecipeOp::kConst:
          if (++depth > s.max_stack) return false;
          break;
        case RecipeOp::kNeg:
        case RecipeOp::kAbs:
        case RecipeOp::kSqrt:
          if (depth < 1) return false;
          break;
        case RecipeOp::kAdd:
        case RecipeOp::kSub:
        case RecipeOp::kMul:
        case RecipeOp::kDiv:
        case RecipeOp::kMin:
        case RecipeOp::kMax:
          if (depth < 2) return false;
          --depth;
          break;
        default:
          return false;
      }
    }
    return depth == 1;
  }

  /// Starts over. Every call takes the spec (constexpr data in flash on the target; it must pass
  /// Check and be the same on every call): the state holds fixed-width members only, so that its
  /// size is the same on the host that exports it and on the 32-bit target.
  void Start() {
    for (std::size_t s = 0; s < kStreams; ++s) streams_[s] = StreamState{};
    counters_ = {};
    for (auto& c : stream_counters_) c = {};
    ResetClock();
  }

  /// One sample of `stream` (its channels in recipe order); `on_window(const RecipeWindow&)` is
  /// called for every window it completes.
  template <class OnWindow>
  RecipeSampleVerdict Step(const RecipeFrontEndSpec& sp, std::size_t stream, double t, const double* values,
                           OnWindow&& on_window) {
    if (stream >= sp.streams.size()) return RecipeSampleVerdict::kNoSuchStream;
    auto& st = streams_[stream];
    auto& sc = stream_counters_[stream];
    const std::size_t width = sp.streams[stream].channels;
    if (st.ended) {
      ++sc.after_end;
      return RecipeSampleVerdict::kAfterEnd;
    }
    bool finite = std::isfinite(t);
    for (std::size_t c = 0; c < width; ++c) finite = finite && std::isfinite(values[c]);
    if (!finite) {
      ++sc.non_finite;
      return RecipeSampleVerdict::kNonFinite;
    }
    if (st.started && std::fabs(t - st.last) > sp.clock_jump_s) {
      ++counters_.clock_resets;
      ResetClock();
    }
    if (st.started && t == st.last) {
      ++sc.duplicate;
      return RecipeSampleVerdict::kDuplicate;
    }
    if (st.started && t < st.last) {
      ++sc.not_increasing;
      return RecipeSampleVerdict::kNotIncreasing;
    }
    if (st.count == kBuffered) {
      st.start = (st.start + 1) % kBuffered;
      --st.count;
      ++sc.overflow_dropped;
    }
    const std::size_t at = (st.start + st.count) % kBuffered;
    st.t[at] = t;
    for (std::size_t c = 0; c < width; ++c) st.v[at][c] = values[c];
    ++st.count;
    if (!st.started) {
      st.started = true;
      st.first = t;
    }
    st.silent = false;
    st.last = t;
    ++sc.samples;
    Advance(sp, on_window);
    return RecipeSampleVerdict::kAccepted;
  }

  template <class OnWindow>
  void EndStream(const RecipeFrontEndSpec& sp, std::size_t stream, OnWindow&& on_window) {
    if (stream >= sp.streams.size()) return;
    streams_[stream].ended = true;
    Advance(sp, on_window);
  }

  template <class OnWindow>
  void Finish(const RecipeFrontEndSpec& sp, OnWindow&& on_window) {
    for (std::size_t s = 0; s < sp.streams.size(); ++s) streams_[s].ended = true;
    Advance(sp, on_window);
  }

  [[nodiscard]] const RecipeFrontEndCounters& counters() const { return counters_; }
  [[nodiscard]] const RecipeFrontEndStreamCounters& stream_counters(std::size_t s) const { return stream_counters_[s]; }

 private:
  struct StreamState {
    double t[kBuffered]{};
    double v[kBuffered][kWidth]{};
    std::uint32_t start = 0, count = 0;  // ring: the oldest kept sample (the segment start) and how many
    bool started = false, ended = false, silent = false;
    double first = 0.0, last = 0.0;
    [[nodiscard]] double T(std::size_t i) const { return t[(start + i) % kBuffered]; }
    [[nodiscard]] const double* V(std::size_t i) const { return v[(start + i) % kBuffered]; }
  };

  void ResetClock() {
    for (std::size_t s = 0; s < kStreams; ++s) {
      auto& st = streams_[s];
      st.start = st.count = 0;
      st.started = st.silent = false;  // `ended` stays: a stream whose input ended has no more samples on any clock
    }
    clock_started_ = false;
    k_ = 0;
    ring_head_ = 0;
    full_.Reset();
    required_.Reset();
  }

  [[nodiscard]] double RequiredNewest(const RecipeFrontEndSpec& sp) const {
    double newest = std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < sp.streams.size(); ++s) {
      if (sp.streams[s].required && streams_[s].last < newest) newest = streams_[s].last;
    }
    return newest;
  }

  template <class OnWindow>
  void Advance(const RecipeFrontEndSpec& sp, OnWindow& on_window) {
    const std::size_t S = sp.streams.size();
    if (!clock_started_) {
      double t0 = -std::numeric_limits<double>::infinity();
      for (std::size_t s = 0; s < S; ++s) {
        if (!sp.streams[s].required) continue;
        if (!streams_[s].started) return;
        if (streams_[s].first > t0) t0 = streams_[s].first;
      }
      clock_started_ = true;
      t0_ = t0;
      k_ = 0;
      segmenter_ = core::Segmenter::Make(sp.Segments()).value();  // Check passed
      segment_index_ = 0;
    }
    for (;;) {
      const double t_end = RequiredNewest(sp);
      const double last_k = std::floor((t_end - t0_) * sp.clock_rate_hz + 1e-9);
      if (!(static_cast<double>(k_) <= last_k)) return;
      const double tk = t0_ + static_cast<double>(k_) / sp.clock_rate_hz;
      for (std::size_t s = 0; s < S; ++s) {
        auto& st = streams_[s];
        while (st.count >= 2 && st.T(1) <= tk) {
          st.start = (st.start + 1) % kBuffered;
          --st.count;
        }
        const bool known_after = st.count >= 2 || (st.count == 1 && st.T(0) > tk);
        if (known_after || st.ended) continue;
        if (sp.streams[s].required) return;
        const double ref = st.started ? st.last : t0_;
        if (!st.silent && !(t_end - ref > sp.streams[s].optional_timeout_s)) return;
        if (!st.silent) {
          st.silent = true;
          ++stream_counters_[s].silences;
        }
      }
      bool full_ok = true, required_ok = true;
      for (std::size_t s = 0; s < S; ++s) {
        const auto& st = streams_[s];
        const auto& info = sp.streams[s];
        const bool optional = !info.required;
        bool ok = st.count > 0;
        if (ok && optional &&
            (tk < st.T(0) || (st.silent && st.count < 2) || (st.ended && st.count < 2 && tk > st.T(0))))
          ok = false;
        bool valid = ok;
        if (ok) {
          const bool has_next = st.count >= 2;
          if (has_next && st.T(1) - st.T(0) > info.gap_s && tk > st.T(0)) valid = false;
          const double* xj = st.V(0);
          for (std::size_t c = 0; c < info.channels; ++c) {
            if (sp.hold || !has_next) {
              values_[info.first_channel + c] = xj[c];
            } else {
              const double* xn = st.V(1);
              const double slope = (xn[c] - xj[c]) / (st.T(1) - st.T(0));
              values_[info.first_channel + c] = slope * (tk - st.T(0)) + xj[c];
            }
          }
        } else {
          for (std::size_t c = 0; c < info.channels; ++c) values_[info.first_channel + c] = 0.0;
        }
        if (!valid) {
          full_ok = false;
          if (info.required) required_ok = false;
        }
      }
      for (std::size_t d = 0; d < sp.derived.size(); ++d) {
        const std::size_t ch = sp.num_stream_channels + d;
        const double y = Evaluate(sp, sp.derived[d]);
        if (std::isfinite(y)) {
          values_[ch] = y;
        } else {
          values_[ch] = 0.0;
          full_ok = false;
          if ((sp.derived[d].streams & ~sp.required_streams) == 0) required_ok = false;
        }
      }
      EmitClockSample(sp, full_ok, required_ok, on_window);
      ++k_;
    }
  }

  [[nodiscard]] double Evaluate(const RecipeFrontEndSpec& sp, const RecipeDerivedInfo& d) const {
    double stack[kStack]{};  // zeroed: GCC 12 at -Os cannot see that a program pushes before it reads
    std::size_t top = 0;
    for (std::size_t i = d.first_instr; i < static_cast<std::size_t>(d.first_instr) + d.instrs; ++i) {
      const RecipeInstr& in = sp.program[i];
      switch (in.op) {
        case RecipeOp::kConst:
          stack[top++] = in.value;
          break;
        case RecipeOp::kChannel:
          stack[top++] = values_[in.channel];
          break;
        case RecipeOp::kNeg:
          stack[top - 1] = -stack[top - 1];
          break;
        case RecipeOp::kAbs:
          stack[top - 1] = std::fabs(stack[top - 1]);
          break;
        case RecipeOp::kSqrt:
          stack[top - 1] = std::sqrt(stack[top - 1]);
          break;
        default: {
          const double a = stack[top - 2], b = stack[top - 1];
          double r = 0.0;
          switch (in.op) {
            case RecipeOp::kAdd:
              r = a + b;
              break;
            case RecipeOp::kSub:
              r = a - b;
              break;
            case RecipeOp::kMul:
              r = a * b;
              break;
            case RecipeOp::kDiv:
              r = a / b;
              break;
            case RecipeOp::kMin:
              r = std::fmin(a, b);
              break;
            default:
              r = std::fmax(a, b);
              break;  // kMax
          }
          stack[top - 2] = r;
          --top;
        }
      }
    }
    return stack[0];
  }

  template <class OnWindow>
  void EmitClockSample(const RecipeFrontEndSpec& sp, bool full_ok, bool required_ok, OnWindow& on_window) {
    const std::size_t L = sp.window;
    for (std::size_t c = 0; c < sp.num_channels; ++c) ring_[c][ring_head_] = values_[c];
    ring_head_ = (ring_head_ + 1) % L;
    ++counters_.clock_samples;
    const std::uint64_t k = k_;
    const core::Segment seg = segmenter_.Step(values_[sp.segment_key]);
    // A view is valid over the segment when none of its samples is invalid for that view.
    const bool full_clean = full_.Step(k, seg, full_ok);
    const bool required_clean = required_.Step(k, seg, required_ok);
    if (!seg) return;
    seg_length_ = seg.length;
    seg_lag_ = seg.lag;
    RecipeWindow w;
    w.index = segment_index_++;
    w.end_sample = static_cast<std::uint32_t>(k - seg.lag);
    w.length = seg.length;
    w.end_s = t0_ + static_cast<double>(k - seg.lag) / sp.clock_rate_hz;
    w.valid_streams = full_clean ? sp.all_streams : required_clean ? sp.required_streams : 0U;
    if (w.valid_streams == 0) {
      ++counters_.skipped_invalid;
      on_window(w);
      return;
    }
    if (!ComputeFeatures(sp, w.valid_streams)) {
      ++counters_.descriptor_errors;
      w.valid_streams = 0;
      on_window(w);
      return;
    }
    ++counters_.windows;
    w.features = std::span<const double>(features_, sp.num_features());
    on_window(w);
  }

  /// FeaturePlan::Compute over the linearised window; channels whose streams are not all in
  /// `valid` give NaN features.
  bool ComputeFeatures(const RecipeFrontEndSpec& sp, std::uint32_t valid) {
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    const std::size_t L = sp.window;
    const auto usable = [&](std::size_t c) { return (sp.channel_streams[c] & valid) == sp.channel_streams[c]; };
    // A channel's segment, oldest sample first, in one of two buffers (a correlation needs two at
    // once): it starts lag + length places before ring_head_, the next sample's place.
    const auto channel = [&](std::size_t c, std::size_t slot = 0) {
      std::size_t at = (ring_head_ + L - seg_lag_ - seg_length_) % L;
      for (std::size_t n = 0; n < seg_length_; ++n, at = at + 1 == L ? 0 : at + 1) linear_[slot][n] = ring_[c][at];
      return std::span<const double>(linear_[slot], seg_length_);
    };
    // The twiddle factors of the last FFT length stay in fft_ from window to window. No spectrum is
    // kept: every channel's window is copied to the same linear_ buffer, so before each spectral
    // call the scratch forgets the spectrum it holds.
    SpectralScratch<double> spectral(std::span<Complex<double>>(fft_, kNfft));
    spectral.twiddles_nfft = twiddles_nfft_;
    const auto fresh_spectral = [&]() -> SpectralScratch<double>& {
      spectral.ForgetSpectrum();
      return spectral;
    };
    const auto keep_twiddles = [&] { twiddles_nfft_ = static_cast<std::uint32_t>(spectral.twiddles_nfft); };
    std::size_t f = 0;
    for (const RecipeBlockInfo& b : sp.blocks) {
      switch (b.kind) {
        case RecipeBlockKind::kStats: {
          const SpectralConfig sc{sp.clock_rate_hz, 0, SpectralWindow::kRectangular};
          const std::span<const WindowStat> which = sp.stats.subspan(b.first_stat, b.stats);
          for (std::size_t i = 0; i < b.channels; ++i) {
            const std::size_t c = sp.block_channels[b.first_channel + i];
            if (!usable(c)) {
              for (std::size_t j = 0; j < b.stats; ++j) features_[f + j] = kNaN;
            } else {
              const auto r = ComputeWindowStats<double>(channel(c), which, std::span<double>(features_ + f, b.stats),
                                                        sc, fresh_spectral());
              keep_twiddles();
              if (!r) return false;
            }
            f += b.stats;
          }
          break;
        }
        case RecipeBlockKind::kBands: {
          const SpectralConfig sc{sp.clock_rate_hz, b.nfft,
                                  b.hann ? SpectralWindow::kHann : SpectralWindow::kRectangular};
          const std::span<const FrequencyBand> bands = sp.bands.subspan(b.first_band, b.bands);
          for (std::size_t i = 0; i < b.channels; ++i) {
            const std::size_t c = sp.block_channels[b.first_channel + i];
            const std::span<double> dst(features_ + f, b.bands);
            if (!usable(c)) {
              for (double& v : dst) v = kNaN;
            } else {
              const auto r = BandEnergies<double>(channel(c), sc, bands, dst, fresh_spectral());
              keep_twiddles();
              if (!r) return false;
              if (b.log) {
                for (double& v : dst) v = std::log(v + 1e-12);
              }
            }
            f += b.bands;
          }
          break;
        }
        case RecipeBlockKind::kCurves:
          for (std::size_t i = 0; i < b.channels; ++i) {
            const std::size_t c = sp.block_channels[b.first_channel + i];
            for (std::size_t j = 0; j < b.curves; ++j) {
              const std::span<double> dst(features_ + f, b.curve_points);
              if (!usable(c)) {
                for (double& v : dst) v = kNaN;
              } else if (!DescriptorCurve<double>(channel(c), sp.curves[b.first_curve + j], b.curve_window, dst)) {
                return false;
              }
              f += b.curve_points;
            }
          }
          break;
        case RecipeBlockKind::kCorrelations:
          for (std::size_t i = 0; i < b.pairs; ++i) {
            const std::size_t a = sp.pairs[2 * (b.first_pair + i)], c = sp.pairs[2 * (b.first_pair + i) + 1];
            if (!usable(a) || !usable(c)) {
              features_[f] = kNaN;
            } else {
              const auto r = PearsonCorrelation<double>(channel(a, 0), channel(c, 1));
              if (!r) return false;
              features_[f] = *r;
            }
            ++f;
          }
          break;
      }
    }
    return true;
  }

  StreamState streams_[kStreams]{};
  RecipeFrontEndStreamCounters stream_counters_[kStreams]{};
  RecipeFrontEndCounters counters_{};
  bool clock_started_ = false;
  double t0_ = 0.0;
  std::uint64_t k_ = 0;
  double values_[kChannels]{};
  double ring_[kChannels][kWindow]{};
  double linear_[2][kWindow]{};
  std::uint32_t ring_head_ = 0;
  std::uint32_t twiddles_nfft_ = 0;            // the FFT length whose twiddles fft_[nfft/2, nfft) holds
  core::SegmentValidity full_{}, required_{};  // over every stream, over the required ones
  double features_[kFeatures]{};
  Complex<double> fft_[kNfft]{};
  core::Segmenter segmenter_{};
  std::uint32_t segment_index_ = 0, seg_length_ = 0, seg_lag_ = 0;  // the segment being computed
};

/// sizeof(RecipeFrontEnd<...>) from its capacities (kStats and kStack size nothing): what
/// `underfoot export` prints as the state's RAM before the target compiles it. The members are
/// fixed-width and 8-byte aligned on the host and on the Cortex-M (AAPCS), so one formula serves
/// both; the static_assert below and each exported header check it.
constexpr std::size_t RecipeFrontEndBytes(std::size_t streams, std::size_t width, std::size_t channels,
                                          std::size_t buffered, std::size_t window, std::size_t nfft,
                                          std::size_t features) {
  const auto align8 = [](std::size_t n) { return (n + 7) / 8 * 8; };
  std::size_t n = streams * (8 * buffered * (1 + width) + 32);                               // streams_
  n += streams * sizeof(RecipeFrontEndStreamCounters) + sizeof(RecipeFrontEndCounters) + 1;  // counters, clock_started_
  n = align8(n) + 16;                                                                        // t0_, k_
  n += 8 * channels + 8 * channels * window + 16 * window + 8;  // values_, ring_, linear_, ring_head_, twiddles_nfft_
  n = align8(n) + 16 + 8 * features + 16 * nfft;                // full_, required_, features_, fft_
  n += sizeof(core::Segmenter) + 12;                            // segmenter_, segment_index_, seg_length_, seg_lag_
  return align8(n);
}
static_assert(sizeof(RecipeFrontEnd<2, 6, 16, 64, 170, 256, 138, 8, 8>) ==
              RecipeFrontEndBytes(2, 6, 16, 64, 170, 256, 138));
static_assert(sizeof(RecipeFrontEnd<3, 1, 5, 7, 9, 16, 11, 2, 3>) == RecipeFrontEndBytes(3, 1, 5, 7, 9, 16, 11));

}  // namespace underfoot::features
