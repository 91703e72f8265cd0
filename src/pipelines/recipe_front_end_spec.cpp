#include "underfoot/pipelines/recipe_front_end_spec.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace underfoot::pipelines {

namespace {

std::uint16_t U16(std::size_t v, const char* what) {
  if (v > 65535)
    throw std::invalid_argument(
        fmt::format("{} = {} does not fit the microcontroller front end (at most 65535)", what, v));
  return static_cast<std::uint16_t>(v);
}

features::RecipeOp OpOf(Expression::Op op) {
  using O = Expression::Op;
  using R = features::RecipeOp;
  switch (op) {
    case O::kConst:
      return R::kConst;
    case O::kChannel:
      return R::kChannel;
    case O::kNeg:
      return R::kNeg;
    case O::kAdd:
      return R::kAdd;
    case O::kSub:
      return R::kSub;
    case O::kMul:
      return R::kMul;
    case O::kDiv:
      return R::kDiv;
    case O::kAbs:
      return R::kAbs;
    case O::kSqrt:
      return R::kSqrt;
    case O::kMin:
      return R::kMin;
    case O::kMax:
      return R::kMax;
  }
  return R::kConst;
}

}  // namespace

void MakeRecipeFrontEndSpec(const RecipeModel& model, const RecipeLiveConfig& options, OwnedRecipeFrontEndSpec& o) {
  const Recipe& r = model.recipe();
  const RecipeLiveRecognizer rules(model, options);  // the timeout and jump rules as resolved live
  std::size_t base = 0;
  for (std::size_t s = 0; s < r.streams.size(); ++s) {
    features::RecipeStreamInfo info;
    info.first_channel = U16(base, "channel");
    info.channels = U16(r.streams[s].channels.size(), "channels of a stream");
    info.required = r.streams[s].required;
    info.gap_s = 3.0 * (1.0 / model.stream_rate_hz[s]);
    info.optional_timeout_s = rules.optional_timeout_s(s);
    o.max_width = std::max(o.max_width, r.streams[s].channels.size());
    base += r.streams[s].channels.size();
    o.streams.push_back(info);
  }
  o.channel_streams = r.channel_streams;
  std::size_t max_stack = 1;
  for (const auto& d : r.derived) {
    features::RecipeDerivedInfo info;
    info.first_instr = U16(o.program.size(), "derived instructions");
    for (const auto& in : d.expression.program()) {
      o.program.push_back({OpOf(in.op), U16(in.channel, "channel"), in.value});
    }
    info.instrs = U16(d.expression.program().size(), "derived instructions");
    max_stack = std::max(max_stack, d.expression.max_depth());
    o.derived.push_back(info);
  }
  for (std::size_t d = 0; d < r.derived.size(); ++d)
    o.derived[d].streams = r.channel_streams[r.num_stream_channels + d];
  for (const auto& b : r.features) {
    features::RecipeBlockInfo info;
    info.first_channel = U16(o.block_channels.size(), "block channels");
    for (const auto c : b.channels) o.block_channels.push_back(U16(c, "channel"));
    info.channels = U16(b.channels.size(), "block channels");
    info.first_stat = U16(o.stats.size(), "stats");
    o.stats.insert(o.stats.end(), b.stats.begin(), b.stats.end());
    info.stats = U16(b.stats.size(), "stats");
    info.first_band = U16(o.bands.size(), "bands");
    for (const auto& [lo, hi] : b.bands_hz) o.bands.push_back({lo, hi});
    info.bands = U16(b.bands_hz.size(), "bands");
    info.first_pair = U16(o.pairs.size() / 2, "pairs");
    for (const auto& [a, c] : b.pairs) {
      o.pairs.push_back(U16(a, "channel"));
      o.pairs.push_back(U16(c, "channel"));
    }
    info.pairs = U16(b.pairs.size(), "pairs");
    info.first_curve = U16(o.curves.size(), "curves");
    o.curves.insert(o.curves.end(), b.curves.begin(), b.curves.end());
    info.curves = U16(b.curves.size(), "curves");
    info.curve_window = static_cast<std::uint32_t>(b.curve_window);
    info.curve_points = static_cast<std::uint32_t>(b.curve_points);
    info.log = b.log;
    info.hann = b.hann;
    switch (b.kind) {
      case FeatureBlock::Kind::kStats:
        info.kind = features::RecipeBlockKind::kStats;
        info.nfft = 0;
        break;
      case FeatureBlock::Kind::kBands:
        info.kind = features::RecipeBlockKind::kBands;
        info.nfft = static_cast<std::uint32_t>(b.nfft);
        o.max_nfft = std::max(o.max_nfft, b.nfft);
        break;
      case FeatureBlock::Kind::kCorrelations:
        info.kind = features::RecipeBlockKind::kCorrelations;
        break;
      case FeatureBlock::Kind::kCurves:
        info.kind = features::RecipeBlockKind::kCurves;
        break;
    }
    o.max_stats = std::max({o.max_stats, b.stats.size(), b.bands_hz.size()});
    o.blocks.push_back(info);
  }
  // The spectral centroid takes the window's own FFT; no other statistic takes one.
  bool window_fft = false;
  for (const auto& b : r.features) {
    window_fft = window_fft ||
                 (b.kind == FeatureBlock::Kind::kStats &&
                  std::find(b.stats.begin(), b.stats.end(), features::WindowStat::kSpectralCentroid) != b.stats.end());
  }
  if (window_fft) o.max_nfft = std::max(o.max_nfft, features::ResolveNfft(0, r.window_samples));
  o.feature_streams = model.plan().streams();
  auto& s = o.spec;
  s.streams = o.streams;
  s.num_stream_channels = U16(r.num_stream_channels, "stream channels");
  s.num_channels = U16(r.channel_names.size(), "channels");
  s.channel_streams = o.channel_streams;
  s.derived = o.derived;
  s.program = o.program;
  s.max_stack = U16(max_stack, "derived stack depth");
  s.clock_rate_hz = r.clock_rate_hz;
  s.hold = r.clock_method == ClockMethod::kHold;
  s.window = static_cast<std::uint32_t>(r.window_samples);
  s.hop = static_cast<std::uint32_t>(r.hop_samples);
  if (!r.segments.windows()) {
    // The ring keeps the longest segment and its lag (a stride ends when the next one starts).
    const auto segmenter = core::Segmenter::Make(r.segments.config);
    if (!segmenter) throw std::invalid_argument(segmenter.error().message);
    s.segments = r.segments.config;
    s.segment_key = U16(r.segments.key, "segments' key channel");
    s.window = segmenter->max_length() + segmenter->max_lag();
    if (window_fft) o.max_nfft = std::max(o.max_nfft, features::ResolveNfft(0, s.window));
  }
  s.blocks = o.blocks;
  s.block_channels = o.block_channels;
  s.stats = o.stats;
  s.bands = o.bands;
  s.pairs = o.pairs;
  s.curves = o.curves;
  s.feature_streams = o.feature_streams;
  s.required_streams = r.RequiredStreams();
  s.all_streams = r.AllStreams();
  s.clock_jump_s = rules.clock_jump_s();
}

}  // namespace underfoot::pipelines
