// What `underfoot predict` writes: the JSON record, the per-window CSV, the printed summary and the
// HTML timeline report (docs/recipes.md, "Predict").
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "underfoot/eval/svg.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {
namespace {

using eval::HtmlEscape;
using Json = nlohmann::ordered_json;

std::string StreamList(const Recipe& r, std::uint32_t bits) {
  std::string s;
  for (std::size_t i = 0; i < r.streams.size(); ++i) {
    if ((bits & (1U << i)) != 0) s += (s.empty() ? "" : " + ") + r.streams[i].name;
  }
  return s;
}

double Share(std::size_t a, std::size_t b) { return b == 0 ? 0.0 : static_cast<double>(a) / static_cast<double>(b); }

// Strip colours: a class's categorical colour; unlabelled; the two views.
constexpr int kFullView = -2, kRequiredView = -3, kUnknown = -4, kKnown = -5;
std::string ColourOf(int key) {
  if (key == kFullView) return "#3b5b92";
  if (key == kRequiredView) return "#9db4d6";
  if (key == kUnknown) return "#d62728";
  if (key == kKnown) return "#8c8c8c";
  if (key < 0) return "#dddddd";
  return eval::CategoryColour(static_cast<std::size_t>(key));
}

std::size_t UnknownCount(const RecordingPrediction& p) {
  return static_cast<std::size_t>(
      std::count_if(p.windows.begin(), p.windows.end(), [](const WindowPrediction& w) { return w.unknown; }));
}

/// Per view: the unknown score's alpha, smoothing and calibration, or why the view has none.
Json UnknownJson(const RecipeModel& model) {
  Json j = Json::object();
  for (const auto& v : model.views) {
    if (v.unknown) {
      j[v.name] = {{"alpha", v.unknown->params().alpha},
                   {"smoothing_windows", v.unknown->params().smoothing_windows},
                   {"calibration_windows", v.unknown->calibration_windows()}};
    } else {
      j[v.name] = {{"none", v.unknown_note}};
    }
  }
  return j;
}

}  // namespace

nlohmann::ordered_json ToJson(const RecipeModel& model, const RecordingPrediction& p) {
  const auto& classes = model.classes();
  Json windows = Json::array();
  for (const auto& w : p.windows) {
    Json probs = Json::object(), smoothed = Json::object();
    for (std::size_t c = 0; c < classes.size(); ++c) {
      probs[classes[c]] = w.probabilities[c];
      smoothed[classes[c]] = w.smoothed[c];
    }
    Json row = {{"window", w.window},
                {"start_s", w.start_s},
                {"end_s", w.end_s},
                {"view", model.views[w.view].name},
                {"label", classes[static_cast<std::size_t>(w.label)]},
                {"probabilities", probs},
                {"smoothed_label", classes[static_cast<std::size_t>(w.smoothed_label)]},
                {"smoothed", smoothed},
                {"p_value", std::isnan(w.p_value) ? Json(nullptr) : Json(w.p_value)},
                {"unknown", std::isnan(w.p_value) ? Json(nullptr) : Json(w.unknown)},
                {"truth", w.truth < 0 ? Json(nullptr) : Json(classes[static_cast<std::size_t>(w.truth)])}};
    windows.push_back(std::move(row));
  }
  Json views = Json::object();
  for (std::size_t v = 0; v < model.views.size(); ++v) views[model.views[v].name] = p.view_windows[v];
  Json rates = Json::object();
  for (std::size_t s = 0; s < model.recipe().streams.size(); ++s) {
    if ((p.streams_present & (1U << s)) != 0) rates[model.recipe().streams[s].name] = p.measured_rate_hz[s];
  }
  Json j = {{"type", "recipe_prediction"},
            {"recipe", model.recipe().name},
            {"run", p.run},
            {"streams", StreamList(model.recipe(), p.streams_present)},
            {"measured_rate_hz", rates},
            {"clock", {{"t0_s", p.t0}, {"rate_hz", p.rate_hz}, {"samples", p.clock_samples}}},
            {"windows_classified", p.windows.size()},
            {"windows_skipped_invalid", p.skipped_invalid},
            {"file_rows_skipped", p.skipped_rows},
            {"view_windows", views},
            {"unknown_windows", UnknownCount(p)},
            {"unknown_score", UnknownJson(model)},
            {"labelled_windows", p.labelled},
            {"accuracy", p.labelled == 0 ? Json(nullptr) : Json(Share(p.correct, p.labelled))},
            {"smoothed_accuracy", p.labelled == 0 ? Json(nullptr) : Json(Share(p.correct_smoothed, p.labelled))},
            {"windows", windows}};
  return j;
}

std::string PredictionCsv(const RecipeModel& model, const RecordingPrediction& p) {
  const auto& classes = model.classes();
  std::string s = "window,start_s,end_s,view,label,smoothed_label,truth";
  for (const auto& c : classes) s += ",p_" + io::CsvField(c);
  for (const auto& c : classes) s += ",smoothed_" + io::CsvField(c);
  s += ",p_value,unknown\n";
  auto it = std::back_inserter(s);
  for (const auto& w : p.windows) {
    fmt::format_to(it, "{},{:.17g},{:.17g},{},{},{},{}", w.window, w.start_s, w.end_s, model.views[w.view].name,
                   io::CsvField(classes[static_cast<std::size_t>(w.label)]),
                   io::CsvField(classes[static_cast<std::size_t>(w.smoothed_label)]),
                   w.truth < 0 ? std::string() : io::CsvField(classes[static_cast<std::size_t>(w.truth)]));
    for (const double v : w.probabilities) fmt::format_to(it, ",{:.17g}", v);
    for (const double v : w.smoothed) fmt::format_to(it, ",{:.17g}", v);
    if (std::isnan(w.p_value))
      s += ",,";
    else
      fmt::format_to(it, ",{:.17g},{}", w.p_value, w.unknown ? 1 : 0);
    s += '\n';
  }
  return s;
}

std::string FormatPrediction(const RecipeModel& model, const RecordingPrediction& p) {
  const auto& classes = model.classes();
  std::string s;
  auto it = std::back_inserter(s);
  const double duration = p.clock_samples == 0 ? 0.0 : static_cast<double>(p.clock_samples - 1) / p.rate_hz;
  fmt::format_to(it, "run {}: {} (streams {}), {:.1f} s on the clock; {} windows classified", p.run,
                 model.recipe().name, StreamList(model.recipe(), p.streams_present), duration, p.windows.size());
  for (std::size_t v = 0; v < model.views.size(); ++v)
    fmt::format_to(it, "{}{} by the {} view", v == 0 ? " (" : ", ", p.view_windows[v], model.views[v].name);
  fmt::format_to(it, "), {} skipped (a gap or missing data)\n", p.skipped_invalid);
  if (p.skipped_rows > 0)
    fmt::format_to(it, "{} file rows skipped for a missing value (streams.*.missing = \"skip_row\")\n", p.skipped_rows);
  // Time per predicted class (smoothed), largest first.
  std::vector<std::size_t> count(classes.size(), 0);
  for (const auto& w : p.windows) ++count[static_cast<std::size_t>(w.smoothed_label)];
  std::vector<std::size_t> order(classes.size());
  for (std::size_t c = 0; c < order.size(); ++c) order[c] = c;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return count[a] > count[b]; });
  fmt::format_to(it, "smoothed label shares:");
  for (const auto c : order) {
    if (count[c] == 0) continue;
    fmt::format_to(it, " {} {:.1f} %", classes[c], 100 * Share(count[c], p.windows.size()));
  }
  s += '\n';
  if (p.labelled > 0) {
    fmt::format_to(it, "accuracy on {} labelled windows: {:.2f} % window by window, {:.2f} % smoothed\n", p.labelled,
                   100 * Share(p.correct, p.labelled), 100 * Share(p.correct_smoothed, p.labelled));
  } else {
    fmt::format_to(it, "no truth (no class folder, no label column): no accuracy\n");
  }
  if (std::any_of(model.views.begin(), model.views.end(), [](const RecipeModelView& v) { return v.unknown; })) {
    const auto& u = std::find_if(model.views.begin(), model.views.end(), [](const RecipeModelView& v) {
                      return v.unknown;
                    })->unknown->params();
    const std::size_t n = UnknownCount(p);
    fmt::format_to(it,
                   "unknown ground: {} of {} windows ({:.1f} %) flagged (p-value below alpha = {:g}, score smoothed "
                   "over {} windows; known ground is flagged about alpha of the time)\n",
                   n, p.windows.size(), 100 * Share(n, p.windows.size()), u.alpha, u.smoothing_windows);
  }
  return s;
}

void WritePredictionReport(const std::filesystem::path& path, const RecipeModel& model, const RecordingPrediction& p) {
  const auto& classes = model.classes();
  std::string s = eval::ReportHead(fmt::format("Underfoot prediction: {}", p.run));
  auto it = std::back_inserter(s);
  fmt::format_to(it, "<p>Model: recipe <b>{}</b> ({}), {}; trained on {} runs of {}.</p>\n",
                 HtmlEscape(model.recipe().name), HtmlEscape(model.recipe_file), HtmlEscape(model.model_description),
                 model.runs, HtmlEscape(model.data_dir));
  fmt::format_to(it, "<p class=\"kpi\">{} windows classified", p.windows.size());
  if (p.labelled > 0) {
    fmt::format_to(it, "; accuracy on {} labelled windows <b>{:.1f} %</b> window by window, <b>{:.1f} %</b> smoothed",
                   p.labelled, 100 * Share(p.correct, p.labelled), 100 * Share(p.correct_smoothed, p.labelled));
  }
  fmt::format_to(it, ".</p>\n");
  if (p.windows.empty()) {
    fmt::format_to(it, "<p>No window could be classified ({} skipped over gaps or missing data).</p>\n</body></html>\n",
                   p.skipped_invalid);
    eval::WriteTextFile(path, s);
    return;
  }
  // The timeline: one strip per row, a rectangle per window (its hop), the class's colour with the
  // opacity of the winner's probability; the truth in full colour.
  const int left = 130, width = 1100, plot = width - left - 20, band = 26, top = 36;
  const double t0 = p.windows.front().end_s, t1 = p.windows.back().end_s;
  const double hop = model.recipe().hop_s;
  const auto x_of = [&](double t) {
    return left + static_cast<int>(std::lround(plot * (t - t0) / std::max(t1 - t0 + hop, 1e-9)));
  };
  const bool has_truth = p.labelled > 0;
  const bool has_unknown =
      std::any_of(p.windows.begin(), p.windows.end(), [](const WindowPrediction& w) { return !std::isnan(w.p_value); });
  const int rows = (has_truth ? 4 : 3) + (has_unknown ? 1 : 0);
  const int height = top + rows * (band + 10) + 40;
  fmt::format_to(
      it,
      "<h2>Terrain over time</h2>\n<figure><svg class=\"timeline\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "role=\"img\" aria-label=\"terrain over time\">\n",
      width, height, width, height);
  fmt::format_to(it,
                 "<text x=\"8\" y=\"20\" class=\"t\">{}: predicted terrain per window (opacity: the winner's "
                 "probability)</text>\n",
                 HtmlEscape(p.run));
  int row = 0;
  // Consecutive windows of one label and one opacity step (a tenth) are one rectangle: a long
  // recording stays a small page.
  const auto strip = [&](const char* title, auto label_of, auto alpha_of, auto name_of) {
    const int y = top + row * (band + 10);
    ++row;
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" class=\"l\">{}</text>\n", left - 6,
                   y + band / 2 + 4, title);
    const auto step_of = [&](const WindowPrediction& w) { return static_cast<int>(std::lround(10.0 * alpha_of(w))); };
    for (std::size_t i = 0; i < p.windows.size();) {
      const auto& w = p.windows[i];
      const int label = label_of(w), step = step_of(w);
      std::size_t j = i + 1;
      while (j < p.windows.size() && label_of(p.windows[j]) == label && step_of(p.windows[j]) == step &&
             p.windows[j].window == p.windows[j - 1].window + 1) {
        ++j;
      }
      const double a = w.end_s, b = p.windows[j - 1].end_s + hop;
      const int xa = x_of(a), xb = std::max(x_of(b), xa + 1);
      fmt::format_to(it,
                     "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\" "
                     "fill-opacity=\"{:.1f}\"><title>{:.1f} to {:.1f} s: {}</title></rect>\n",
                     xa, y, xb - xa, band, ColourOf(label), step / 10.0, a, b, HtmlEscape(name_of(w)));
      i = j;
    }
  };
  const auto class_name = [&](int c) {
    return c < 0 ? std::string("unlabelled") : classes[static_cast<std::size_t>(c)];
  };
  if (has_truth) {
    strip(
        "truth", [](const WindowPrediction& w) { return w.truth; }, [](const WindowPrediction&) { return 1.0; },
        [&](const WindowPrediction& w) { return "truth " + class_name(w.truth); });
  }
  strip(
      "window", [](const WindowPrediction& w) { return w.label; },
      [](const WindowPrediction& w) { return 0.15 + 0.85 * w.probabilities[static_cast<std::size_t>(w.label)]; },
      [&](const WindowPrediction& w) {
        return fmt::format("{}, probability about {:.0f} %", class_name(w.label),
                           100 * w.probabilities[static_cast<std::size_t>(w.label)]);
      });
  strip(
      "smoothed", [](const WindowPrediction& w) { return w.smoothed_label; },
      [](const WindowPrediction& w) { return 0.15 + 0.85 * w.smoothed[static_cast<std::size_t>(w.smoothed_label)]; },
      [&](const WindowPrediction& w) {
        return fmt::format("smoothed {}, probability about {:.0f} %", class_name(w.smoothed_label),
                           100 * w.smoothed[static_cast<std::size_t>(w.smoothed_label)]);
      });
  if (has_unknown) {
    // Red where the window is flagged unknown; grey where it is not; opacity: 1 - p-value.
    strip(
        "unknown?", [](const WindowPrediction& w) { return w.unknown ? kUnknown : kKnown; },
        [](const WindowPrediction& w) { return std::isnan(w.p_value) ? 0.0 : 0.15 + 0.85 * (1.0 - w.p_value); },
        [](const WindowPrediction& w) {
          return std::isnan(w.p_value)
                     ? std::string("no unknown score (this view has none)")
                     : fmt::format("{}, p-value {:.3f}", w.unknown ? "unknown ground" : "known ground", w.p_value);
        });
  }
  strip(
      "view", [](const WindowPrediction& w) { return w.view == 0 ? kFullView : kRequiredView; },
      [](const WindowPrediction&) { return 1.0; },
      [&](const WindowPrediction& w) { return model.views[w.view].name + " view"; });
  const int axis_y = top + rows * (band + 10) + 4;
  const double span = t1 - t0;
  const double step = span > 2000 ? 500 : span > 400 ? 100 : span > 80 ? 20 : span > 20 ? 5 : 1;
  for (double t = std::ceil(t0 / step) * step; t <= t1; t += step) {
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">{:.0f} s</text>\n", x_of(t),
                   axis_y + 10, t);
  }
  fmt::format_to(it, "</svg><figcaption class=\"legend\">");
  for (std::size_t c = 0; c < classes.size(); ++c) {
    fmt::format_to(it, "<span><i style=\"background:{}\"></i>{}</span>", eval::CategoryColour(c),
                   HtmlEscape(classes[c]));
  }
  fmt::format_to(
      it,
      "<span><i style=\"background:{}\"></i>unlabelled</span> view: <span><i style=\"background:{}\"></i>full (every "
      "stream)</span><span><i style=\"background:{}\"></i>required streams only</span>",
      ColourOf(-1), ColourOf(kFullView), ColourOf(kRequiredView));
  if (has_unknown) {
    fmt::format_to(it,
                   " unknown?: <span><i style=\"background:{}\"></i>never-seen ground (p-value below alpha)</span>"
                   "<span><i style=\"background:{}\"></i>known ground (darker: lower p-value)</span>",
                   ColourOf(kUnknown), ColourOf(kKnown));
  }
  fmt::format_to(it, "</figcaption></figure>\n");
  // Time per class.
  std::vector<double> share(classes.size(), 0.0), share_smoothed(classes.size(), 0.0), truth_share(classes.size(), 0.0);
  // Over the labelled windows when the truth is known (so that the three compare), else all.
  std::size_t counted = 0;
  for (const auto& w : p.windows) {
    if (has_truth && w.truth < 0) continue;
    ++counted;
    share[static_cast<std::size_t>(w.label)] += 1.0;
    share_smoothed[static_cast<std::size_t>(w.smoothed_label)] += 1.0;
    if (w.truth >= 0) truth_share[static_cast<std::size_t>(w.truth)] += 1.0;
  }
  for (auto* v : {&share, &share_smoothed, &truth_share}) {
    for (double& x : *v) x /= static_cast<double>(std::max<std::size_t>(counted, 1));
  }
  std::vector<eval::BarSeries> series = {{"window", share}, {"smoothed", share_smoothed}};
  if (has_truth) series.push_back({"truth", truth_share});
  fmt::format_to(it, "<h2>Share per class</h2>\n<p>Over the {} {}windows.</p>\n", counted,
                 has_truth ? "labelled " : "");
  s += eval::BarChart("share of windows", classes, series, 1.0, "{:.2f}");
  fmt::format_to(it,
                 "<p>Windows: {} classified, {} skipped over gaps or missing data. Clock: {} Hz from t = {:.3f} s, {} "
                 "samples.</p>\n"
                 "</body></html>\n",
                 p.windows.size(), p.skipped_invalid, p.rate_hz, p.t0, p.clock_samples);
  eval::WriteTextFile(path, s);
}

}  // namespace underfoot::pipelines
