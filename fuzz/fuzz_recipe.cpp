// libFuzzer target: the recipe parser (pipelines::ParseRecipe) and the derived-channel expressions
// it compiles (pipelines::Expression), docs/fuzzing.md.
//
// Input: a TOML recipe. An input starting with '=' (never valid TOML) is instead one expression
// over the channels a, b, c, curL and velL, compiled directly (the recipe reaches the same compiler
// only through a valid [derived] table).
// Checked: the parser refuses only with pipelines::RecipeError, the compiler only with
// ExpressionError; an accepted recipe is consistent (every channel index, stream bit and feature
// reference in range, FindChannel inverts channel_names); an accepted expression reads only known
// channels and evaluates over arrays exactly as sample by sample.
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/core/segmenter.hpp"
#include "underfoot/pipelines/expression.hpp"
#include "underfoot/pipelines/recipe.hpp"

namespace {

using namespace underfoot;

constexpr std::array<double, 8> kValues = {0.0, -0.0, 1.5, -2.0, 1e308, 3e-310, 0.05, -7.25};

bool SameValue(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

// Evaluate (over arrays) must give what EvaluateOne gives for each sample.
void CheckEvaluation(const pipelines::Expression& e, std::size_t channels) {
  constexpr std::size_t kSamples = 5;
  std::vector<std::vector<double>> columns(channels, std::vector<double>(kSamples));
  for (std::size_t c = 0; c < channels; ++c) {
    for (std::size_t i = 0; i < kSamples; ++i) columns[c][i] = kValues[(3 * c + i) % kValues.size()];
  }
  std::vector<std::span<const double>> spans(columns.begin(), columns.end());
  std::vector<double> out(kSamples);
  e.Evaluate(spans, out);
  std::vector<double> row(channels);
  for (std::size_t i = 0; i < kSamples; ++i) {
    for (std::size_t c = 0; c < channels; ++c) row[c] = columns[c][i];
    UNDERFOOT_FUZZ_CHECK(SameValue(e.EvaluateOne(row), out[i]));
  }
}

void OneExpression(std::string_view text) {
  static constexpr std::array<std::string_view, 5> kNames = {"a", "b", "c", "curL", "velL"};
  const auto resolve = [](std::string_view name) -> std::optional<std::size_t> {
    for (std::size_t i = 0; i < kNames.size(); ++i) {
      if (kNames[i] == name) return i;
    }
    return std::nullopt;
  };
  std::optional<pipelines::Expression> e;
  try {
    e = pipelines::Expression::Compile(text, resolve);
  } catch (const pipelines::ExpressionError& err) {
    UNDERFOOT_FUZZ_CHECK(err.column() >= 1 && err.column() <= text.size() + 1);
    return;
  }
  const auto& inputs = e->inputs();
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    UNDERFOOT_FUZZ_CHECK(inputs[i] < kNames.size());
    if (i > 0) UNDERFOOT_FUZZ_CHECK(inputs[i] > inputs[i - 1]);
  }
  CheckEvaluation(*e, kNames.size());
}

void OneRecipe(const std::string& text) {
  pipelines::Recipe r;
  try {
    r = pipelines::ParseRecipe(text, "fuzz.toml");
  } catch (const pipelines::RecipeError&) {
    return;
  }
  const std::size_t nc = r.channel_names.size();
  UNDERFOOT_FUZZ_CHECK(r.classes.size() >= 2);
  UNDERFOOT_FUZZ_CHECK(!r.streams.empty() && r.streams.size() <= 16);
  UNDERFOOT_FUZZ_CHECK(r.channel_streams.size() == nc);
  UNDERFOOT_FUZZ_CHECK(r.num_stream_channels + r.derived.size() == nc);
  const std::uint32_t all = r.AllStreams();
  UNDERFOOT_FUZZ_CHECK(r.RequiredStreams() != 0 && (r.RequiredStreams() & ~all) == 0);
  for (std::size_t c = 0; c < nc; ++c) {
    UNDERFOOT_FUZZ_CHECK(r.FindChannel(r.channel_names[c]) == c);
    UNDERFOOT_FUZZ_CHECK((r.channel_streams[c] & ~all) == 0);
    if (c < r.num_stream_channels) UNDERFOOT_FUZZ_CHECK(std::popcount(r.channel_streams[c]) == 1);
  }
  for (std::size_t d = 0; d < r.derived.size(); ++d) {
    const std::size_t self = r.num_stream_channels + d;
    UNDERFOOT_FUZZ_CHECK(r.channel_names[self] == r.derived[d].name);
    for (const std::size_t in : r.derived[d].expression.inputs())
      UNDERFOOT_FUZZ_CHECK(in < self);  // earlier channels only
    CheckEvaluation(r.derived[d].expression, nc);
  }
  for (const auto& f : r.features) {
    for (const std::size_t c : f.channels) UNDERFOOT_FUZZ_CHECK(c < nc);
    for (const auto& [a, b] : f.pairs) UNDERFOOT_FUZZ_CHECK(a < nc && b < nc);
    for (const auto& [lo, hi] : f.bands_hz) UNDERFOOT_FUZZ_CHECK(std::isfinite(lo) && std::isfinite(hi) && lo < hi);
    if (f.kind == underfoot::pipelines::FeatureBlock::Kind::kCurves) {
      UNDERFOOT_FUZZ_CHECK(!f.curves.empty() && f.curve_window >= 2 && f.curve_window <= r.window_samples &&
                           f.curve_points >= 2);
    }
  }
  UNDERFOOT_FUZZ_CHECK(std::isfinite(r.clock_rate_hz) && r.clock_rate_hz > 0.0);
  // Fixed windows have a hop; strides and contacts (hop 0) a key channel and a segmenter that checks.
  UNDERFOOT_FUZZ_CHECK(r.window_samples >= 2);
  if (r.segments.windows()) {
    UNDERFOOT_FUZZ_CHECK(r.hop_samples >= 1 && r.segments.config.windows.length == r.window_samples &&
                         r.segments.config.windows.hop == r.hop_samples);
  } else {
    UNDERFOOT_FUZZ_CHECK(r.hop_samples == 0 && r.segments.key < nc);
    const auto segmenter = underfoot::core::Segmenter::Make(r.segments.config);
    UNDERFOOT_FUZZ_CHECK(segmenter.has_value() && segmenter->max_length() <= r.window_samples &&
                         segmenter->max_length() >= 2);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text = underfoot::fuzz::AsText(std::span(data, size));
  if (!text.empty() && text.front() == '=') {
    OneExpression(text.substr(1));
  } else {
    OneRecipe(std::string(text));
  }
  return 0;
}
