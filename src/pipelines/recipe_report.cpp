#include <fmt/format.h>

#include <algorithm>
#include <numeric>

#include "underfoot/eval/svg.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"

namespace underfoot::pipelines {
namespace {

using eval::HtmlEscape;

std::vector<double> F1(const eval::ConfusionMatrix& m) {
  std::vector<double> out;
  for (std::size_t c = 0; c < m.num_classes(); ++c) out.push_back(m.F1(c));
  return out;
}

/// True, raw and smoothed labels of the streamed run as three coloured bands over time.
std::string Timeline(const MixedResult& m, const std::vector<std::string>& classes) {
  if (m.time_s.empty()) return {};
  const int left = 120, width = 1100, plot = width - left - 20, band = 26, top = 36;
  const double t0 = m.time_s.front(), t1 = m.time_s.back();
  const auto x_of = [&](double t) {
    return left + static_cast<int>(std::lround(plot * (t - t0) / std::max(t1 - t0, 1e-9)));
  };
  std::string s;
  auto it = std::back_inserter(s);
  const int height = top + 3 * (band + 10) + 40;
  fmt::format_to(it,
                 "<figure><svg class=\"timeline\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" role=\"img\" "
                 "aria-label=\"terrain over time\">\n",
                 width, height, width, height);
  fmt::format_to(it, "<text x=\"8\" y=\"20\" class=\"t\">(c) {} streamed: true vs predicted terrain over time</text>\n",
                 HtmlEscape(m.run));
  const std::vector<std::pair<std::string, const std::vector<std::int32_t>*>> rows = {
      {"true", &m.truth}, {"window", &m.raw}, {"smoothed", &m.smoothed}};
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const int y = top + static_cast<int>(r) * (band + 10);
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" class=\"l\">{}</text>\n", left - 6,
                   y + band / 2 + 4, rows[r].first);
    const auto& lab = *rows[r].second;
    for (std::size_t i = 0; i < lab.size();) {
      std::size_t j = i;
      while (j + 1 < lab.size() && lab[j + 1] == lab[i]) ++j;
      const double a = m.time_s[i], b = j + 1 < lab.size() ? m.time_s[j + 1] : m.time_s[j];
      const int xa = x_of(a), xb = std::max(x_of(b), xa + 1);
      const std::string name = lab[i] < 0 ? "transition (unlabelled)" : classes[static_cast<std::size_t>(lab[i])];
      fmt::format_to(it,
                     "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"><title>{}: {} from {:.1f} s to "
                     "{:.1f} s</title></rect>\n",
                     xa, y, xb - xa, band,
                     lab[i] < 0 ? "#dddddd" : eval::CategoryColour(static_cast<std::size_t>(lab[i])), rows[r].first,
                     HtmlEscape(name), a, b);
      i = j + 1;
    }
  }
  const int axis_y = top + 3 * (band + 10) + 4;
  for (double t = std::ceil(t0 / 100) * 100; t <= t1; t += 100) {
    fmt::format_to(it, "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" class=\"l\">{:.0f} s</text>\n", x_of(t),
                   axis_y + 10, t);
  }
  for (std::size_t c = 0; c < m.change_time_s.size(); ++c) {
    const int x = x_of(m.change_time_s[c]);
    fmt::format_to(
        it,
        "<line x1=\"{}\" x2=\"{}\" y1=\"{}\" y2=\"{}\" stroke=\"#000\" stroke-width=\"1\" stroke-dasharray=\"2,2\">"
        "<title>terrain change at {:.1f} s, recognised after {}</title></line>\n",
        x, x, top - 4, top + band + 2, m.change_time_s[c],
        m.delay_s[c] < 0 ? std::string("never") : fmt::format("{:.1f} s", m.delay_s[c]));
  }
  fmt::format_to(it, "</svg><figcaption class=\"legend\">");
  for (std::size_t c = 0; c < classes.size(); ++c) {
    fmt::format_to(it, "<span><i style=\"background:{}\"></i>{}</span>", eval::CategoryColour(c),
                   HtmlEscape(classes[c]));
  }
  fmt::format_to(it,
                 "<span><i style=\"background:#dddddd\"></i>transition (not scored)</span> dashed: terrain "
                 "changes</figcaption></figure>\n");
  return s;
}

}  // namespace

void WriteRecipeReport(const std::filesystem::path& path, const RecipeEvaluation& e) {
  std::string s = eval::ReportHead(fmt::format("Underfoot recipe evaluation: {}", e.recipe_name));
  auto it = std::back_inserter(s);
  fmt::format_to(it, "<p>Recipe <b>{}</b> on <b>{}</b>; model: {}; smoothing: {}; {} folds x {} repetition{}{}.</p>\n",
                 HtmlEscape(e.recipe_path), HtmlEscape(e.data_dir), HtmlEscape(e.model), HtmlEscape(e.smoothing),
                 e.folds, e.repetitions, e.repetitions == 1 ? "" : "s", e.quick ? " (quick mode)" : "");
  const ViewResult& full = e.views.front();
  const ProtocolResult* fa = full.Find("a");
  const ProtocolResult* fb = full.Find("b");
  fmt::format_to(it, "<p class=\"kpi\">");
  if (fa != nullptr) {
    fmt::format_to(
        it, "Protocol (a), partitions stratified by class, on the {} runs with every stream: <b>{:.2f} %</b>{}. ",
        full.runs.size(), 100 * fa->accuracy, e.reference.empty() ? "" : " (" + HtmlEscape(e.reference) + ")");
  }
  if (fb != nullptr) {
    fmt::format_to(
        it,
        "Protocol (b), no run in both training and test: <b>{:.2f} %</b> window by window, <b>{:.2f} %</b> with "
        "temporal smoothing.",
        100 * fb->accuracy, 100 * fb->smoothed_accuracy);
  }
  fmt::format_to(it, "</p>\n");
  fmt::format_to(
      it,
      "<h2>Accuracy</h2>\n<table><tr><th class=\"n\">view</th><th class=\"n\">streams</th><th>runs</th><th>windows</th>"
      "<th>features</th><th class=\"n\">protocol</th><th>accuracy %</th><th>sd</th><th>smoothed %</th>"
      "<th>runs in train and test</th></tr>\n");
  for (const auto& v : e.views) {
    std::string streams;
    for (const auto& st : v.streams) streams += (streams.empty() ? "" : " + ") + st;
    for (const auto& p : v.protocols) {
      fmt::format_to(
          it,
          "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"n\">{}</td>"
          "<td>{:.2f}</td><td>{:.2f}</td><td>{:.2f}</td><td>{}</td></tr>\n",
          v.name, HtmlEscape(streams), v.runs.size(), v.windows, v.feature_names.size(), HtmlEscape(p.title),
          100 * p.accuracy, 100 * p.accuracy_sd, 100 * p.smoothed_accuracy, p.runs_in_train_and_test);
    }
  }
  fmt::format_to(it, "</table>\n");
  if (fa != nullptr && fb != nullptr) {
    fmt::format_to(
        it,
        "<h2>Why (a) and (b) differ</h2>\n<p>In (a) a run is cut into partitions and the partitions are dealt to "
        "folds, so a run (in (a): {} of {} runs) has windows in training and in test. Windows of one run share its "
        "speed profile, its patch of ground, the weather and the sensor offsets of that day; a model can recognise "
        "the <i>run</i>, which gives away its terrain. (b) tests every run with a model that never saw any of it, "
        "which is what a robot on new ground faces; in (a) neighbouring partitions of one run sit on both sides of "
        "the split.</p>\n",
        fa->runs_in_train_and_test, full.runs.size());
  }
  fmt::format_to(it, "<h2>Confusion matrices (window by window)</h2>\n<div class=\"grid\">\n");
  for (const auto& v : e.views) {
    for (const auto& p : v.protocols) {
      s += eval::ConfusionHeatmap(p.confusion, e.classes, fmt::format("{} view, {}", v.name, p.title.substr(0, 3)),
                                  fmt::format("accuracy {:.1f} %", 100 * p.accuracy), "windows");
    }
  }
  fmt::format_to(it, "</div>\n<h2>Per-class F1</h2>\n<div class=\"grid\">\n");
  for (const auto& v : e.views) {
    std::vector<eval::BarSeries> series;
    for (const auto& p : v.protocols) {
      series.push_back({fmt::format("({}) window", p.id), F1(p.confusion)});
      series.push_back({fmt::format("({}) smoothed", p.id), F1(p.smoothed_confusion)});
    }
    s += eval::BarChart(fmt::format("F1 per class, {} view", v.name), e.classes, series, 1.0, "{:.2f}");
  }
  fmt::format_to(it, "</div>\n");
  for (const auto& v : e.views) {
    if (v.importances.empty()) continue;
    std::vector<std::size_t> order(v.importances.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return v.importances[a] > v.importances[b]; });
    order.resize(std::min<std::size_t>(order.size(), 25));
    std::vector<std::string> names;
    std::vector<double> vals;
    for (const auto f : order) {
      names.push_back(v.feature_names[f]);
      vals.push_back(v.importances[f]);
    }
    fmt::format_to(it, "<h2>Feature importance, {} view (mean decrease in impurity, protocol ({}) folds)</h2>\n",
                   v.name, v.protocols.back().id);
    s += eval::BarChart(fmt::format("top {} of {} features", names.size(), v.feature_names.size()), names,
                        {{"importance", vals}}, vals.empty() ? 1.0 : vals.front(), "{:.3f}");
  }
  const auto& m = e.mixed;
  fmt::format_to(it, "<h2>(c) Streaming a run with terrain changes</h2>\n");
  if (m.done) {
    fmt::format_to(
        it,
        "<p>{}: accuracy on {} labelled windows <b>{:.1f} %</b> window by window, <b>{:.1f} %</b> smoothed; {} "
        "terrain changes, median delay to the new label <b>{:.2f} s</b>, {} never recognised before the next "
        "change. {}.</p>\n",
        HtmlEscape(m.run), m.labelled, 100 * m.accuracy_raw, 100 * m.accuracy_smoothed, m.change_time_s.size(),
        m.median_delay_s, m.undetected, HtmlEscape(m.note));
    s += Timeline(m, e.classes);
  } else {
    fmt::format_to(it, "<p>{}</p>\n",
                   HtmlEscape(m.note.empty() ? std::string("not configured in the recipe") : m.note));
  }
  fmt::format_to(
      it,
      "<h2>Runs used</h2>\n<p>Per run: accuracy of its test windows under the last protocol (window by window / "
      "smoothed), in each view.</p>\n<table><tr><th class=\"n\">run</th>"
      "<th class=\"n\">streams</th><th>duration s</th><th>windows</th><th class=\"n\">measured rates Hz</th>");
  for (const auto& v : e.views) fmt::format_to(it, "<th>({}) {} %</th>", v.protocols.back().id, HtmlEscape(v.name));
  fmt::format_to(it, "</tr>\n");
  for (std::size_t ri = 0; ri < e.runs.size(); ++ri) {
    const auto& r = e.runs[ri];
    std::string streams, rates;
    for (std::size_t st = 0; st < e.stream_names.size(); ++st) {
      if (((r.streams_present >> st) & 1U) == 0) continue;
      streams += (streams.empty() ? "" : " + ") + e.stream_names[st];
      rates += fmt::format("{}{}: {:.2f}", rates.empty() ? "" : ", ", e.stream_names[st], r.measured_rate_hz[st]);
    }
    fmt::format_to(
        it, "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{:.1f}</td><td>{}</td><td class=\"n\">{}</td>",
        HtmlEscape(r.name), HtmlEscape(streams), r.duration_s, r.windows, HtmlEscape(rates));
    for (const auto& v : e.views) {
      const auto at = std::find(v.runs.begin(), v.runs.end(), ri);
      const auto k = static_cast<std::size_t>(at - v.runs.begin());
      const ProtocolResult& last = v.protocols.back();
      if (at == v.runs.end() || last.run_windows[k] == 0) {
        fmt::format_to(it, "<td>–</td>");
      } else {
        const auto n = static_cast<double>(last.run_windows[k]);
        fmt::format_to(it, "<td>{:.0f} / {:.0f}</td>", 100 * static_cast<double>(last.run_correct[k]) / n,
                       100 * static_cast<double>(last.run_correct_smoothed[k]) / n);
      }
    }
    fmt::format_to(it, "</tr>\n");
  }
  fmt::format_to(
      it,
      "</table>\n<p>Windows dropped over gaps or invalid values: {}. Time: read {:.1f} s, features {:.1f} s, "
      "cross-validation {:.1f} s, (c) {:.1f} s.</p>\n</body></html>\n",
      e.dropped_invalid, e.timing.read_s, e.timing.features_s, e.timing.cv_s, e.timing.mixed_s);
  eval::WriteTextFile(path, s);
}

}  // namespace underfoot::pipelines
