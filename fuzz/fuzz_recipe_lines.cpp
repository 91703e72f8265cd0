// libFuzzer target: the live input of a recipe model (docs/fuzzing.md, docs/stream.md "Recipe
// models"): pipelines::RecipeLineParser on a shared input and on one input per stream, and the
// pipelines::RecipeLiveRecognizer fed every sample that parses, as `underfoot stream` drives them.
//
// The model is built here, once, in memory: a two-stream recipe (a required stream "w" in seconds,
// an optional stream "i" in milliseconds with a trailing delimiter whose rows with a missing cell
// are skipped, derived channels) and a Gaussian
// naive Bayes per view fitted on synthetic feature rows. Nothing is read or written.
//
// Input: byte 0 is the configuration (bit 0: one shared input, else one input per stream; bits 1-2:
// --optional-timeout 0 (the default) / 0.2 / 2 / 30 s; bits 3-4: --clock-jump 0 (the default) /
// 0.5 / 5 / 60 s; bit 5: with an input per stream, stream i has none (ended at the start)). The rest
// goes through core::LineAssembler as the bytes of a link; a 0x04 byte is a disconnect (the partial
// line is dropped). With an input per stream a line that starts with '|' is stream i's (the '|'
// removed), any other stream w's.
// Checked: the parser's verdicts mean what they say (a skipped line is empty or a comment, a header
// comes only first, a sample has the stream's channel count, finite values, and its values written
// back with 17 digits parse to the same bits; a bad line names a field within the line); the
// recognizer's counters equal its verdicts and its records; every window has a label and
// probabilities of the model's classes that sum to 1, times that increase within one clock; a
// stream is silent before it is back, and a stream without an input is never accepted nor waited
// for, across clock resets too; FormatRecipeRecord writes JSON whose numbers parse back to the
// same doubles.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/core/random.hpp"
#include "underfoot/core/sample_frames.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace {

using namespace underfoot;
using pipelines::LiveRecord;
using pipelines::RecipeLineParser;
using pipelines::RecipeLiveRecognizer;

constexpr const char* kRecipe = R"toml(recipe_version = 1
name = "fuzz"
[dataset]
label = "folder"
classes = ["flat", "rough", "soft"]
[streams.w]
file = "w_{run}.csv"
time_column = "time"
channels = ["c", "v"]
rate_hz = 10
[streams.i]
file = "i_{run}.csv"
time_column = "t"
time_unit = "ms"
trailing_delimiter = true
missing = "skip_row"
channels = ["ax", "ay"]
rate_hz = 40
required = false
[clock]
rate_hz = 20
[derived]
p = "c * v"
q = "ax / max(abs(c), 0.1)"
[windows]
length_s = 0.5
hop_s = 0.25
[[features]]
channels = ["c", "v", "p"]
stats = ["mean", "std"]
[[features]]
channels = ["ax", "q"]
stats = ["mean", "wl"]
[[features]]
correlations = [["c", "ay"]]
[model]
type = "gaussian_nb"
[smoothing]
type = "hmm"
switch_probability = 0.05
[evaluation]
partition_s = 2.0
)toml";

constexpr std::size_t kClasses = 3;

pipelines::RecipeModel BuildModel() {
  pipelines::RecipeModel m(kRecipe, "fuzz.toml");
  const auto& r = m.recipe();
  m.stream_rate_hz = {10.0, 40.0};
  m.recipe_file = "fuzz.toml";
  m.data_dir = "(synthetic feature rows)";
  m.model_description = "gaussian naive Bayes";
  m.runs = 6;
  core::SplitMix64 rng(11);
  for (const auto& [name, streams] :
       {std::pair<const char*, std::uint32_t>{"full", r.AllStreams()}, {"required", r.RequiredStreams()}}) {
    pipelines::RecipeModelView v;
    v.name = name;
    v.streams = streams;
    v.columns = m.plan().Columns(streams);
    const std::size_t D = v.columns.size();
    std::vector<double> x;
    std::vector<std::int32_t> y;
    for (std::size_t c = 0; c < kClasses; ++c) {
      for (int row = 0; row < 8; ++row) {
        for (std::size_t d = 0; d < D; ++d) x.push_back((d % kClasses == c ? 1.5 : 0.0) + rng.Uniform());
        y.push_back(static_cast<std::int32_t>(c));
      }
    }
    v.feature_min.assign(D, std::numeric_limits<double>::infinity());
    v.feature_max.assign(D, -std::numeric_limits<double>::infinity());
    for (std::size_t i = 0; i < x.size(); ++i) {
      v.feature_min[i % D] = std::min(v.feature_min[i % D], x[i]);
      v.feature_max[i % D] = std::max(v.feature_max[i % D], x[i]);
    }
    v.priors.assign(kClasses, 1.0 / kClasses);
    v.training_windows = y.size();
    v.training_runs = 6;
    v.classifier = models::train::MakeClassifier(models::train::GaussianNbParams{});
    v.classifier->Fit(x, y.size(), D, y, kClasses);
    m.views.push_back(std::move(v));
  }
  pipelines::ValidateRecipeModel(m, "fuzz model");  // what `train` would write
  return m;
}

const pipelines::RecipeModel& Model() {
  static const pipelines::RecipeModel model = BuildModel();
  return model;
}

bool Same(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

std::size_t FieldCount(std::string_view line) {
  return static_cast<std::size_t>(std::count(line.begin(), line.end(), ',')) + 1;
}

class Harness {
 public:
  Harness(std::uint8_t config)
      : model_(Model()),
        recipe_(model_.recipe()),
        shared_((config & 1U) != 0),
        live_(model_, Options(config)),
        shared_parser_(recipe_, std::nullopt),
        own_{RecipeLineParser(recipe_, 0), RecipeLineParser(recipe_, 1)} {
    const std::size_t S = recipe_.streams.size();
    accepted_.assign(S, 0);
    duplicate_.assign(S, 0);
    not_increasing_.assign(S, 0);
    after_end_.assign(S, 0);
    had_line_.assign(2 * S, false);
    silent_.assign(S, false);
    silences_.assign(S, 0);
    no_input_ = !shared_ && (config & 0x20U) != 0;
    if (no_input_) live_.EndStream(1, records_);
    Drain();
  }

  void Line(std::string_view line) {
    std::size_t input = 0;  // which parser
    std::optional<std::size_t> stream;
    if (!shared_) {
      stream = 0;
      if (!line.empty() && line.front() == '|') {
        line.remove_prefix(1);
        stream = 1;
      }
      input = *stream;
    }
    RecipeLineParser& parser = shared_ ? shared_parser_ : own_[input];
    const auto r = parser.Parse(line);
    std::string_view body = line;
    if (!body.empty() && body.back() == '\r') body.remove_suffix(1);
    body = pipelines::WithoutByteOrderMark(body);
    const bool skipped = body.empty() || body.front() == '#';
    UNDERFOOT_FUZZ_CHECK((r.status == RecipeLineParser::Status::kSkipped) == skipped);
    if (skipped) return;
    // The stream the line is for (shared: its first field, when it names one).
    std::optional<std::size_t> named = stream;
    std::size_t first = 0;
    if (shared_) {
      const std::string_view name = body.substr(0, body.find(','));
      for (std::size_t s = 0; s < recipe_.streams.size(); ++s) {
        if (recipe_.streams[s].name == name) named = s;
      }
      first = 1;
      UNDERFOOT_FUZZ_CHECK(named.has_value() == (r.problem != RecipeLineParser::Result::Problem::kUnknownStream));
    }
    const std::size_t slot = named ? (shared_ ? 2 : 0) + *named : 0;
    const bool first_line = named && !had_line_[slot];
    if (named && FieldCount(body) > first) had_line_[slot] = true;
    switch (r.status) {
      case RecipeLineParser::Status::kSkipped:
        break;
      case RecipeLineParser::Status::kHeader:
        UNDERFOOT_FUZZ_CHECK(first_line && r.stream == *named);
        break;
      case RecipeLineParser::Status::kBad:
        UNDERFOOT_FUZZ_CHECK(r.problem != RecipeLineParser::Result::Problem::kNone && !r.error.empty());
        UNDERFOOT_FUZZ_CHECK(r.column >= 1 && r.column <= FieldCount(body));
        if (r.problem == RecipeLineParser::Result::Problem::kHeader) UNDERFOOT_FUZZ_CHECK(first_line);
        break;
      case RecipeLineParser::Status::kMissing:
        // Only stream i skips rows with a missing cell (missing = "skip_row"); the cell is in the line.
        UNDERFOOT_FUZZ_CHECK(named == std::optional<std::size_t>(1) && r.column >= 1 && r.column <= FieldCount(body));
        break;
      case RecipeLineParser::Status::kSample:
        Sample(r, *named);
        break;
    }
  }

  void Finish() {
    live_.Finish(records_);
    Drain();
    const auto& c = live_.counters();
    const auto& sc = live_.stream_counters();
    UNDERFOOT_FUZZ_CHECK(c.windows == windows_ && c.clock_resets == resets_);
    std::uint64_t by_view = 0;
    for (const auto n : c.view_windows) by_view += n;
    UNDERFOOT_FUZZ_CHECK(by_view == c.windows);
    for (std::size_t s = 0; s < sc.size(); ++s) {
      UNDERFOOT_FUZZ_CHECK(sc[s].samples == accepted_[s] && sc[s].duplicate == duplicate_[s]);
      UNDERFOOT_FUZZ_CHECK(sc[s].not_increasing == not_increasing_[s] && sc[s].after_end == after_end_[s]);
      UNDERFOOT_FUZZ_CHECK(sc[s].non_finite == 0 && sc[s].silences == silences_[s]);
      UNDERFOOT_FUZZ_CHECK(sc[s].overflow_dropped == 0);  // no input holds 65536 samples
    }
    // A stream without an input has ended, on every clock: never waited for, nothing accepted.
    if (no_input_) UNDERFOOT_FUZZ_CHECK(accepted_[1] == 0 && silences_[1] == 0);
  }

 private:
  static pipelines::RecipeLiveConfig Options(std::uint8_t config) {
    constexpr std::array<double, 4> kTimeouts = {0.0, 0.2, 2.0, 30.0};
    constexpr std::array<double, 4> kJumps = {0.0, 0.5, 5.0, 60.0};
    pipelines::RecipeLiveConfig o;
    o.optional_timeout_s = kTimeouts[(config >> 1U) & 3U];
    o.clock_jump_s = kJumps[(config >> 3U) & 3U];
    return o;
  }

  void Sample(const RecipeLineParser::Result& r, std::size_t named) {
    const auto& spec = recipe_.streams[r.stream];
    UNDERFOOT_FUZZ_CHECK(r.stream == named);
    UNDERFOOT_FUZZ_CHECK(r.values.size() == spec.channels.size());
    UNDERFOOT_FUZZ_CHECK(std::isfinite(r.time_s));
    for (const double v : r.values) UNDERFOOT_FUZZ_CHECK(std::isfinite(v));
    // Written back with 17 digits in the recipe's order, the values read back to the same bits.
    RecipeLineParser again(recipe_, r.stream);
    std::string text = fmt::format("{:.17g}", spec.time_scale == 1.0 ? r.time_s : 0.0);
    for (const double v : r.values) text += fmt::format(",{:.17g}", v);
    const auto back = again.Parse(text);
    UNDERFOOT_FUZZ_CHECK(back.status == RecipeLineParser::Status::kSample && back.values.size() == r.values.size());
    for (std::size_t c = 0; c < r.values.size(); ++c) UNDERFOOT_FUZZ_CHECK(Same(back.values[c], r.values[c]));
    if (spec.time_scale == 1.0) UNDERFOOT_FUZZ_CHECK(Same(back.time_s, r.time_s));
    const std::vector<double> values(r.values.begin(), r.values.end());  // the parser's buffer is reused below
    switch (live_.Step(r.stream, r.time_s, values, records_)) {
      case RecipeLiveRecognizer::Verdict::kAccepted:
        ++accepted_[r.stream];
        break;
      case RecipeLiveRecognizer::Verdict::kDuplicate:
        ++duplicate_[r.stream];
        break;
      case RecipeLiveRecognizer::Verdict::kNotIncreasing:
        ++not_increasing_[r.stream];
        break;
      case RecipeLiveRecognizer::Verdict::kAfterEnd:
        ++after_end_[r.stream];
        break;
      case RecipeLiveRecognizer::Verdict::kNonFinite:
        UNDERFOOT_FUZZ_CHECK(false);
        break;
    }
    Drain();
  }

  void Drain() {
    const std::size_t C = model_.classes().size();
    for (const auto& rec : records_) {
      // Every record is written; its line is parsed back for the first 256 and then every 16th
      // (an input can make tens of thousands of windows).
      const std::string line = pipelines::FormatRecipeRecord(model_, rec);
      const bool parse = records_seen_++ < 256 || records_seen_ % 16 == 0;
      UNDERFOOT_FUZZ_CHECK(!line.empty() && line.back() == '\n' && std::count(line.begin(), line.end(), '\n') == 1);
      nlohmann::json j;
      if (parse) {
        try {
          j = nlohmann::json::parse(line);
        } catch (const nlohmann::json::exception&) {
          UNDERFOOT_FUZZ_CHECK(false);
        }
      }
      switch (rec.kind) {
        case LiveRecord::Kind::kWindow: {
          const auto& w = rec.window;
          ++windows_;
          UNDERFOOT_FUZZ_CHECK(w.view < model_.views.size());
          UNDERFOOT_FUZZ_CHECK(w.label >= 0 && static_cast<std::size_t>(w.label) < C);
          UNDERFOOT_FUZZ_CHECK(w.smoothed_label >= 0 && static_cast<std::size_t>(w.smoothed_label) < C);
          UNDERFOOT_FUZZ_CHECK(w.probabilities.size() == C && w.smoothed.size() == C);
          double sum = 0.0, smoothed = 0.0;
          for (std::size_t c = 0; c < C; ++c) {
            UNDERFOOT_FUZZ_CHECK(w.probabilities[c] >= 0.0 && w.probabilities[c] <= 1.0 + 1e-12);
            UNDERFOOT_FUZZ_CHECK(w.smoothed[c] >= 0.0 && w.smoothed[c] <= 1.0 + 1e-12);
            sum += w.probabilities[c];
            smoothed += w.smoothed[c];
            if (parse) {
              UNDERFOOT_FUZZ_CHECK(Same(j["probabilities"][model_.classes()[c]].get<double>(), w.probabilities[c]));
              UNDERFOOT_FUZZ_CHECK(Same(j["smoothed"][model_.classes()[c]].get<double>(), w.smoothed[c]));
            }
          }
          UNDERFOOT_FUZZ_CHECK(std::fabs(sum - 1.0) < 1e-9 && std::fabs(smoothed - 1.0) < 1e-9);
          if (parse) {
            UNDERFOOT_FUZZ_CHECK(j["label"] == model_.classes()[static_cast<std::size_t>(w.label)]);
            UNDERFOOT_FUZZ_CHECK(j["view"] == model_.views[w.view].name);
            UNDERFOOT_FUZZ_CHECK(Same(j["time_s"].get<double>(), w.end_s) &&
                                 Same(j["start_s"].get<double>(), w.start_s));
            UNDERFOOT_FUZZ_CHECK(j["window"].get<std::uint64_t>() == w.window);
          }
          UNDERFOOT_FUZZ_CHECK(w.end_s >= w.start_s && w.latency_us >= 0.0);
          // Within one clock: window numbers and times increase.
          if (last_window_) {
            UNDERFOOT_FUZZ_CHECK(w.window > last_window_->window && w.end_s >= last_window_->end_s);
          }
          last_window_ = w;
          break;
        }
        case LiveRecord::Kind::kStreamSilent:
          UNDERFOOT_FUZZ_CHECK(rec.stream < silent_.size() && !recipe_.streams[rec.stream].required &&
                               !silent_[rec.stream]);
          if (parse)
            UNDERFOOT_FUZZ_CHECK(j["event"] == "stream_silent" && j["stream"] == recipe_.streams[rec.stream].name);
          silent_[rec.stream] = true;
          ++silences_[rec.stream];
          break;
        case LiveRecord::Kind::kStreamBack:
          UNDERFOOT_FUZZ_CHECK(rec.stream < silent_.size() && silent_[rec.stream]);
          if (parse) UNDERFOOT_FUZZ_CHECK(j["event"] == "stream_back" && Same(j["time_s"].get<double>(), rec.time_s));
          silent_[rec.stream] = false;
          break;
        case LiveRecord::Kind::kClockReset:
          UNDERFOOT_FUZZ_CHECK(rec.stream < silent_.size());
          if (parse)
            UNDERFOOT_FUZZ_CHECK(j["event"] == "clock_reset" && Same(j["previous_s"].get<double>(), rec.since_s));
          ++resets_;
          last_window_.reset();                              // a new clock: numbering starts over
          std::fill(silent_.begin(), silent_.end(), false);  // and no stream is silent on it yet
          break;
      }
    }
    records_.clear();
  }

  const pipelines::RecipeModel& model_;
  const pipelines::Recipe& recipe_;
  bool shared_, no_input_ = false;
  RecipeLiveRecognizer live_;
  RecipeLineParser shared_parser_;
  std::array<RecipeLineParser, 2> own_;
  std::vector<LiveRecord> records_;
  std::vector<std::uint64_t> accepted_, duplicate_, not_increasing_, after_end_, silences_;
  std::vector<bool> had_line_, silent_;
  std::uint64_t windows_ = 0, resets_ = 0, records_seen_ = 0;
  std::optional<pipelines::WindowPrediction> last_window_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Harness h(data[0]);
  core::LineAssembler<512> lines;
  const auto on_line = [&](std::string_view line) { h.Line(line); };
  const std::span<const std::uint8_t> rest(data + 1, size - 1);
  std::size_t from = 0;
  for (std::size_t i = 0; i <= rest.size(); ++i) {
    if (i == rest.size() || rest[i] == 0x04) {
      lines.Push(rest.subspan(from, i - from), on_line);
      if (i < rest.size()) lines.Reset();  // a disconnect: the partial line is dropped
      from = i + 1;
    }
  }
  lines.Flush(on_line);
  h.Finish();
  return 0;
}
