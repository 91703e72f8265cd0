// libFuzzer target: recipe model files (kind "recipe_model", docs/formats.md; docs/fuzzing.md):
// the envelope (io::ParseModelFile) and the payload loader pipelines::RecipeModelFromJson, which
// `underfoot predict` and `underfoot stream` load through.
//
// Input: byte 0 bit 0 chooses the mode:
//   0  the rest is a whole model file image: ParseModelFile, then RecipeModelFromJson if it passed;
//   1  the rest is a payload, wrapped here in a valid envelope (size and CRC-32 from io::Crc32) so
//      that mutations reach the loader, which a random change almost never does through the CRC.
// Checked: both refuse only with io::ModelFileError (any other exception escapes and is a finding);
// a valid envelope is refused only for a payload that is not JSON or nests more than 64 levels; an
// accepted model is consistent (views, columns, classifiers, priors, rates in range), saved as text
// and loaded again it gives the same payload, and it runs: the live recognizer takes a few seconds
// of samples of every stream and its windows carry a label of the model's classes.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/io/crc32.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace {

using namespace underfoot;
using nlohmann::json;

bool ParsesAsJson(const std::string& text) {
  if (text.find('\0') != std::string::npos) return false;
  try {
    (void)json::parse(text);
    return true;
  } catch (const json::exception&) {
    return false;
  }
}

std::size_t NestingDepth(const std::string& text) {
  std::size_t open = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++open);
    } else if ((c == ']' || c == '}') && open > 0) {
      --open;
    }
  }
  return deepest;
}

void Consistent(const pipelines::RecipeModel& m) {
  const auto& r = m.recipe();
  UNDERFOOT_FUZZ_CHECK(m.stream_rate_hz.size() == r.streams.size());
  for (const double hz : m.stream_rate_hz) UNDERFOOT_FUZZ_CHECK(hz > 0.0 && hz <= 1e7);
  UNDERFOOT_FUZZ_CHECK(!m.views.empty() && m.views.size() <= 2);
  if (m.views.size() == 2) UNDERFOOT_FUZZ_CHECK(m.views[0].name == "full" && m.views[1].name == "required");
  for (const auto& v : m.views) {
    UNDERFOOT_FUZZ_CHECK(v.name == "full" || v.name == "required");
    UNDERFOOT_FUZZ_CHECK(v.classifier != nullptr && v.classifier->Dim() == v.columns.size());
    UNDERFOOT_FUZZ_CHECK(v.classifier->NumClasses() == m.classes().size() && v.priors.size() == m.classes().size());
    UNDERFOOT_FUZZ_CHECK(v.feature_min.size() == v.columns.size() && v.feature_max.size() == v.columns.size());
    for (const auto c : v.columns) UNDERFOOT_FUZZ_CHECK(c < m.plan().size());
    UNDERFOOT_FUZZ_CHECK(m.ViewFor(v.streams) != nullptr);
  }
}

// The samples of every stream at its model rate over 3 hops past one window, in time order, then the
// end: the windows of an accepted model have a label of its classes. Skipped for a model whose run
// would be too long for a fuzzing run (the recipe's own bounds allow windows of 2^26 values).
void Run(const pipelines::RecipeModel& m) {
  const auto& r = m.recipe();
  const double clock = r.clock_rate_hz;
  const double slowest = *std::min_element(m.stream_rate_hz.begin(), m.stream_rate_hz.end());
  const double span = static_cast<double>(r.window_samples + 3 * r.hop_samples) / clock + 2.0 / slowest;
  const double windows_max = span * clock / static_cast<double>(r.hop_samples) + 1.0;
  double pushes = 0.0;
  for (const double hz : m.stream_rate_hz) pushes += span * hz + 1.0;
  if (!(span * clock <= 2e5 && pushes <= 5e4 &&
        windows_max * static_cast<double>(r.window_samples * r.channel_names.size()) <= 5e7)) {
    return;
  }
  pipelines::RecipeLiveRecognizer live(m);
  std::vector<pipelines::LiveRecord> out;
  std::vector<std::size_t> next(r.streams.size(), 0);
  for (;;) {
    // The stream whose next sample comes first.
    std::size_t best = r.streams.size();
    double t_best = span;
    for (std::size_t s = 0; s < r.streams.size(); ++s) {
      const double t = static_cast<double>(next[s]) / m.stream_rate_hz[s];
      if (t <= t_best) {
        best = s;
        t_best = t;
      }
    }
    if (best == r.streams.size()) break;
    std::vector<double> v(r.streams[best].channels.size());
    for (std::size_t c = 0; c < v.size(); ++c)
      v[c] = std::sin(0.7 * t_best + static_cast<double>(c)) + 0.1 * static_cast<double>(best);
    const auto verdict = live.Step(best, t_best, v, out);
    UNDERFOOT_FUZZ_CHECK(verdict == pipelines::RecipeLiveRecognizer::Verdict::kAccepted);
    ++next[best];
  }
  live.Finish(out);
  std::size_t windows = 0;
  for (const auto& rec : out) {
    if (rec.kind != pipelines::LiveRecord::Kind::kWindow) continue;
    ++windows;
    const auto& w = rec.window;
    UNDERFOOT_FUZZ_CHECK(w.label >= 0 && static_cast<std::size_t>(w.label) < m.classes().size());
    UNDERFOOT_FUZZ_CHECK(w.view < m.views.size() && w.probabilities.size() == m.classes().size());
    (void)json::parse(pipelines::FormatRecipeRecord(m, rec));
  }
  UNDERFOOT_FUZZ_CHECK(windows == live.counters().windows);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const bool wrap = (data[0] & 1U) != 0;
  const std::string rest(reinterpret_cast<const char*>(data + 1), size - 1);
  std::string image;
  if (wrap) {
    image = fmt::format("UNDERFOOT-MODEL {} {} {} {:08x}\n", io::kModelFormatVersion, pipelines::kRecipeModelKind,
                        rest.size(), io::Crc32(rest));
    image += rest;
  }
  json payload;
  try {
    payload = io::ParseModelFile(wrap ? image : rest, pipelines::kRecipeModelKind, "fuzz.model");
  } catch (const io::ModelFileError&) {
    if (wrap) UNDERFOOT_FUZZ_CHECK(!ParsesAsJson(rest) || NestingDepth(rest) > 64);
    return 0;
  }
  if (wrap) UNDERFOOT_FUZZ_CHECK(NestingDepth(rest) <= 64);
  std::optional<pipelines::RecipeModel> model;
  try {
    model.emplace(pipelines::RecipeModelFromJson(payload, "fuzz.model"));
  } catch (const io::ModelFileError& e) {
    UNDERFOOT_FUZZ_CHECK(std::string(e.what()).find("fuzz.model") != std::string::npos);  // it names the file
    return 0;
  }
  Consistent(*model);
  // Saved (as WriteModelFile lays the payload out) and loaded again: the same payload.
  const json saved = json::parse(pipelines::RecipeModelToJson(*model).dump(1));
  UNDERFOOT_FUZZ_CHECK(pipelines::RecipeModelToJson(pipelines::RecipeModelFromJson(saved, "again.model")) == saved);
  Run(*model);
  return 0;
}
