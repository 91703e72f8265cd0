// Tables, JSON and the HTML report of the impact-pad studies.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "underfoot/eval/metrics_json.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/pipelines/impact_pad.hpp"

namespace underfoot::pipelines {
namespace {

nlohmann::json Ms(const MeanSd& m) { return {{"mean", m.mean}, {"sd", m.sd}}; }

const char* kCorruptionNames[3] = {"white noise", "zeros", "both"};

std::string Pm(const MeanSd& m) { return fmt::format("{:.2f} +- {:.2f} %", m.mean, m.sd); }

}  // namespace

nlohmann::json ToJson(const ImpactPadResults& r) {
  nlohmann::json j;
  j["setup"] = "impact_pad";
  j["classes"] = r.classes;
  j["features"] = r.feature_names;
  j["impacts"] = r.rows;
  j["groups"] = r.groups;
  j["segmentation"] = {{"true_contacts", r.true_contacts},
                       {"impacts", r.counters.impacts},
                       {"matched_to_true_contacts", r.matched_contacts},
                       {"discarded_short", r.counters.too_short},
                       {"discarded_long", r.counters.too_long},
                       {"truncated", r.counters.truncated}};
  j["options"] = {{"repetitions", r.options.repetitions},
                  {"study_repetitions", r.options.study_repetitions},
                  {"test_groups_per_class", r.options.test_groups_per_class},
                  {"trees", r.options.trees},
                  {"seed", r.options.seed},
                  {"svm_c", r.options.svm_c},
                  {"svm_gamma", r.options.svm_gamma},
                  {"memory", {{"a", r.options.memory.a}, {"b", r.options.memory.b}}}};
  j["studies_run"] = r.studies_run;
  nlohmann::json cmp = nlohmann::json::array();
  for (const auto& m : r.comparison)
    cmp.push_back({{"model", m.name}, {"accuracy", Ms(m.accuracy)}, {"published", m.published}});
  j["comparison"] = cmp;
  j["confusion_random_forest"] = eval::ConfusionJson(r.rf_confusion);
  j["confusion_memory"] = eval::ConfusionJson(r.memory_confusion);
  nlohmann::json imp = nlohmann::json::object();
  for (std::size_t k = 0; k < r.importances.size() && k < r.feature_names.size(); ++k)
    imp[r.feature_names[k]] = r.importances[k];
  j["feature_importances"] = imp;
  nlohmann::json ch = nlohmann::json::array();
  for (const auto& c : r.changes)
    ch.push_back({{"changes_per_1000", c.changes}, {"random_forest", Ms(c.rf)}, {"memory", Ms(c.memory)}});
  j["changes"] = ch;
  j["memory_crossover_changes_per_1000"] = r.crossover;
  nlohmann::json ss = nlohmann::json::array();
  for (const auto& s : r.sensors) ss.push_back({{"sensors", s.name}, {"accuracy", Ms(s.accuracy)}});
  j["sensor_subsets"] = ss;
  nlohmann::json co = nlohmann::json::object();
  for (std::size_t k = 0; k < 3; ++k) {
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& c : r.corruption[k])
      rows.push_back({{"corrupted_share", c.ratio}, {"random_forest", Ms(c.rf)}, {"memory", Ms(c.memory)}});
    co[kCorruptionNames[k]] = rows;
  }
  j["corruption"] = co;
  j["held_out_trial"] = {{"random_forest", Ms(r.trial_rf)}, {"memory", Ms(r.trial_memory)}};
  j["pca"] = {{"dims", r.pca_dims},
              {"accuracy", Ms(r.pca_accuracy)},
              {"full_features_same_splits", Ms(r.full_accuracy_same_splits)},
              {"explained_variance", r.pca_explained}};
  j["timing_s"] = {{"simulate_cpu", r.simulate_s},
                   {"extract_cpu", r.extract_s},
                   {"corrupted_variants_cpu", r.corrupt_s},
                   {"studies", r.studies_s},
                   {"forest_fit_mean", r.rf_fit_s}};
  j["extraction_us_per_impact"] = r.rows > 0 ? 1e6 * r.extract_s / static_cast<double>(r.rows) : 0.0;
  if (r.open_set) j["open_set"] = nlohmann::json::parse(ToJson(*r.open_set).dump());
  return j;
}

std::string FormatImpactPadTables(const ImpactPadResults& r) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it,
      "impact pad: {} impacts in {} groups ({} terrains); segmentation found {} of {} simulated contacts ({} matched), "
      "discarded {} short, {} long, {} without margin\n",
      r.rows, r.groups, r.classes.size(), r.counters.impacts, r.true_contacts, r.matched_contacts, r.counters.too_short,
      r.counters.too_long, r.counters.truncated);
  fmt::format_to(it,
                 "grouped CV: {} test groups per terrain, {} repetitions ({} for the sensor, corruption and PCA "
                 "studies), {} trees\n\n",
                 r.options.test_groups_per_class, r.options.repetitions,
                 std::min(r.options.study_repetitions, r.options.repetitions), r.options.trees);
  if (!r.comparison.empty()) {
    fmt::format_to(it, "{:<40} {:>20} {:>10}\n", "model", "accuracy", "published");
    for (const auto& m : r.comparison)
      fmt::format_to(it, "{:<40} {:>20} {:>10}\n", m.name, Pm(m.accuracy),
                     m.published > 0 ? fmt::format("{:.1f} %", m.published) : "-");
    s += "\n";
  }
  if (!r.changes.empty()) {
    fmt::format_to(it, "{:>18} {:>20} {:>20} {:>8}\n", "changes per 1000", "random forest", "+ memory", "gain");
    for (const auto& c : r.changes)
      fmt::format_to(it, "{:>18} {:>20} {:>20} {:>+8.2f}\n", c.changes, Pm(c.rf), Pm(c.memory),
                     c.memory.mean - c.rf.mean);
    if (r.crossover >= 0)
      fmt::format_to(it, "memory stops paying at about {:.0f} changes per 1000 test points (published: about 340)\n\n",
                     r.crossover);
    else
      s += "memory pays at every tested change rate\n\n";
  }
  if (!r.sensors.empty()) {
    fmt::format_to(it, "{:<48} {:>20}\n", "sensors (random forest, retrained)", "accuracy");
    for (const auto& x : r.sensors) fmt::format_to(it, "{:<48} {:>20}\n", x.name, Pm(x.accuracy));
    s += "\n";
  }
  for (std::size_t k = 0; k < 3; ++k) {
    if (r.corruption[k].empty()) continue;
    fmt::format_to(it, "corrupted test points ({}: one random sensor per corrupted point)\n{:>10} {:>20} {:>20}\n",
                   kCorruptionNames[k], "share", "random forest", "+ memory");
    for (const auto& c : r.corruption[k])
      fmt::format_to(it, "{:>10.2f} {:>20} {:>20}\n", c.ratio, Pm(c.rf), Pm(c.memory));
    s += "\n";
  }
  if (std::find(r.studies_run.begin(), r.studies_run.end(), "trials") != r.studies_run.end())
    fmt::format_to(it,
                   "whole trials held out (one trial of every terrain, all its sets, never in training): random forest "
                   "{}, + memory {}\n",
                   Pm(r.trial_rf), Pm(r.trial_memory));
  if (r.pca_dims > 0)
    fmt::format_to(it,
                   "PCA to {} dimensions ({:.1f} % of the standardised variance): random forest {} (all 81 features, "
                   "same splits: {})\n",
                   r.pca_dims, 100 * r.pca_explained, Pm(r.pca_accuracy), Pm(r.full_accuracy_same_splits));
  if (r.open_set) s += "\nNever-seen terrain (open set, docs/open_set.md):\n" + FormatOpenSet(*r.open_set);
  return s;
}

void WriteImpactPadReport(const std::filesystem::path& path, const ImpactPadResults& r) {
  using eval::HtmlEscape;
  std::string h = eval::ReportHead("Underfoot: impact-pad terrain classification (simulated protocol)");
  auto it = std::back_inserter(h);
  fmt::format_to(
      it,
      "<p class=\"kpi\">{} impacts, {} groups of one run each, {} terrains. Grouped CV: {} test groups per terrain, {} "
      "repetitions. Segmentation: {} impacts from {} simulated contacts ({} matched within 0.2 s).</p>\n",
      r.rows, r.groups, r.classes.size(), r.options.test_groups_per_class, r.options.repetitions, r.counters.impacts,
      r.true_contacts, r.matched_contacts);
  if (!r.comparison.empty()) {
    h += "<h2>Models</h2><table><tr><th class=\"n\">model</th><th>accuracy (mean +- sd)</th><th>published</th></tr>\n";
    std::vector<std::string> labels;
    eval::BarSeries ours{"Underfoot (simulated)", {}}, pub{"published (real pad)", {}};
    for (const auto& m : r.comparison) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>\n", HtmlEscape(m.name), Pm(m.accuracy),
                     m.published > 0 ? fmt::format("{:.1f} %", m.published) : "-");
      labels.push_back(m.name);
      ours.values.push_back(m.accuracy.mean);
      pub.values.push_back(m.published > 0 ? m.published : std::nan(""));
    }
    h += "</table>\n<div class=\"grid\">";
    h += eval::BarChart("Accuracy per model (%)", labels, {ours, pub}, 100.0, "{:.1f}");
    h += eval::ConfusionHeatmap(r.memory_confusion, r.classes, "Random forest + memory", "pooled over the repetitions",
                                "impacts");
    h += eval::ConfusionHeatmap(r.rf_confusion, r.classes, "Random forest", "pooled over the repetitions", "impacts");
    h += "</div>\n";
    if (!r.importances.empty()) {
      std::vector<std::size_t> order(r.importances.size());
      std::iota(order.begin(), order.end(), std::size_t{0});
      std::sort(order.begin(), order.end(),
                [&](std::size_t a, std::size_t b) { return r.importances[a] > r.importances[b]; });
      order.resize(std::min<std::size_t>(20, order.size()));
      std::vector<std::string> names;
      eval::BarSeries imp{"mean decrease in impurity (%)", {}};
      for (const std::size_t k : order)
        names.push_back(r.feature_names[k]), imp.values.push_back(100 * r.importances[k]);
      h += eval::BarChart("The 20 most important features (random forest)", names, {imp},
                          std::max(1.0, imp.values.front()), "{:.2f}");
    }
  }
  if (!r.changes.empty()) {
    h += "<h2>Terrain changes</h2><p>Test sequences of 1000 impacts with a given number of terrain changes at random "
         "places; the "
         "memory function carries the class scores over consecutive impacts.</p>\n";
    eval::LineSeries rf{"random forest", {}, {}, {}}, mem{"random forest + memory", {}, {}, {}};
    eval::LineSeries gain{"memory - no memory (points)", {}, {}, {}}, zero{"no gain", {}, {}, {}};
    double lo = 100, hi = 0, glo = 0, ghi = 0;
    for (const auto& c : r.changes) {
      rf.x.push_back(c.changes), rf.y.push_back(c.rf.mean);
      mem.x.push_back(c.changes), mem.y.push_back(c.memory.mean);
      gain.x.push_back(c.changes), gain.y.push_back(c.memory.mean - c.rf.mean);
      zero.x.push_back(c.changes), zero.y.push_back(0.0);
      lo = std::min({lo, c.rf.mean, c.memory.mean}), hi = std::max({hi, c.rf.mean, c.memory.mean});
      glo = std::min(glo, c.memory.mean - c.rf.mean), ghi = std::max(ghi, c.memory.mean - c.rf.mean);
    }
    const std::string mark = r.crossover >= 0 ? fmt::format("crossover ~{:.0f}", r.crossover) : "";
    h += "<div class=\"grid\">";
    h += eval::LineChart("Accuracy vs terrain changes per 1000 test impacts (mean over the repetitions)",
                         "terrain changes per 1000 impacts", "accuracy (%)", {rf, mem}, std::floor(lo - 0.5),
                         std::min(100.0, std::ceil(hi + 0.5)), r.crossover, mark);
    const double pad = 0.1 * std::max(0.1, ghi - glo);
    h += eval::LineChart("What the memory function gains", "terrain changes per 1000 impacts", "accuracy gain (points)",
                         {gain, zero}, glo - pad, ghi + pad, r.crossover, mark);
    h += "</div>\n";
  }
  if (!r.sensors.empty()) {
    h += "<h2>Sensor subsets</h2>";
    std::vector<std::string> labels;
    eval::BarSeries acc{"accuracy (%)", {}};
    for (const auto& s : r.sensors) labels.push_back(s.name), acc.values.push_back(s.accuracy.mean);
    h += eval::BarChart("Random forest retrained on each sensor subset (%)", labels, {acc}, 100.0, "{:.1f}");
  }
  if (!r.corruption[0].empty()) {
    h += "<h2>Corrupted test points</h2><p>A share of the test impacts has one randomly chosen sensor replaced by "
         "Gaussian white "
         "noise (of that sensor's own variance), by zeros, or by either; the models are not retrained.</p><div "
         "class=\"grid\">\n";
    std::vector<eval::LineSeries> lines;
    for (std::size_t k = 0; k < 3; ++k) {
      eval::LineSeries l{std::string("random forest, ") + kCorruptionNames[k], {}, {}, {}};
      for (const auto& c : r.corruption[k]) l.x.push_back(c.ratio), l.y.push_back(c.rf.mean);
      lines.push_back(l);
    }
    eval::LineSeries m{"random forest + memory, both", {}, {}, {}};
    for (const auto& c : r.corruption[2]) m.x.push_back(c.ratio), m.y.push_back(c.memory.mean);
    lines.push_back(m);
    double lo = 100;
    for (const auto& l : lines)
      for (const double v : l.y) lo = std::min(lo, v);
    h += eval::LineChart("Accuracy vs the share of corrupted test impacts", "share of corrupted test impacts",
                         "accuracy (%)", lines, std::floor(lo / 5) * 5, 100.0);
    h += "</div>\n";
  }
  if (std::find(r.studies_run.begin(), r.studies_run.end(), "trials") != r.studies_run.end())
    fmt::format_to(
        it,
        "<h2>A new trial</h2><p>The grouped CV holds out runs, but each test run's trial (material batch, moisture, "
        "room) "
        "is in training through its other sets. With one whole trial of every terrain held out instead (same 160 / 40 "
        "groups): random forest {}, with memory {}.</p>\n",
        Pm(r.trial_rf), Pm(r.trial_memory));
  if (r.pca_dims > 0)
    fmt::format_to(it,
                   "<h2>PCA</h2><p>Standardised features projected on their first {} principal components ({:.1f} % of "
                   "the variance): "
                   "random forest {} against {} with all 81 features on the same splits.</p>\n",
                   r.pca_dims, 100 * r.pca_explained, Pm(r.pca_accuracy), Pm(r.full_accuracy_same_splits));
  if (r.open_set) h += "<h2>Never-seen terrain (open set)</h2>\n" + OpenSetHtml(*r.open_set);
  h += "<p>Definitions, references and what the simulator does: docs/impact_pad.md and "
       "docs/sim_impact_pad.md.</p></body></html>\n";
  eval::WriteTextFile(path, h);
}

}  // namespace underfoot::pipelines
