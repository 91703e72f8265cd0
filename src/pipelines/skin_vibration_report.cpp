// Tables, JSON and the HTML reports of the skin-vibration studies (simulator and HapMat).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>

#include "underfoot/eval/metrics_json.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/pipelines/block_config.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"

namespace underfoot::pipelines {
namespace {

using nlohmann::json;

json Published(double v) { return v >= 0.0 ? json(v) : json(nullptr); }
std::string PublishedText(double v) { return v >= 0.0 ? fmt::format("{:.0f} %", v) : "-"; }

bool IsKnownWeight(double kg) {
  return std::find(sim::kSkinWeightsKg.begin(), sim::kSkinWeightsKg.end(), kg) != sim::kSkinWeightsKg.end();
}

// 2^k for an exact power of two (the grid's values), else the shortest decimal.
std::string Pow2(double v) {
  int e = 0;
  const double m = std::frexp(v, &e);
  return m == 0.5 ? fmt::format("2^{}", e - 1) : fmt::format("{:g}", v);
}

std::string Short(const std::string& name) {
  // "activity+mobility+complexity" -> "A+M+C" for narrow columns.
  std::string out;
  std::size_t start = 0;
  while (start <= name.size()) {
    const std::size_t plus = std::min(name.find('+', start), name.size());
    const std::string part = name.substr(start, plus - start);
    out += part == "correlation" ? "Corr"
                                 : std::string(1, static_cast<char>(std::toupper(static_cast<unsigned char>(part[0]))));
    if (plus == name.size()) break;
    out += "+";
    start = plus + 1;
  }
  return out;
}

// A table of the CV grid with each cell shaded by its accuracy.
std::string GridTable(const std::vector<eval::SvmGridCell>& cells, const std::string& caption) {
  if (cells.empty()) return {};
  std::vector<double> cs, gs;
  for (const auto& c : cells) {
    if (std::find(cs.begin(), cs.end(), c.C) == cs.end()) cs.push_back(c.C);
    if (std::find(gs.begin(), gs.end(), c.gamma) == gs.end()) gs.push_back(c.gamma);
  }
  double lo = 1.0, hi = 0.0;
  for (const auto& c : cells) lo = std::min(lo, c.mean_accuracy), hi = std::max(hi, c.mean_accuracy);
  std::string h = "<table class=\"grid\"><caption>" + eval::HtmlEscape(caption) + "</caption><tr><th>C \\ gamma</th>";
  for (const double g : gs) h += fmt::format("<th>2^{:g}</th>", std::log2(g));
  h += "</tr>\n";
  for (std::size_t i = 0; i < cs.size(); ++i) {
    h += fmt::format("<tr><th>2^{:g}</th>", std::log2(cs[i]));
    for (std::size_t j = 0; j < gs.size(); ++j) {
      const auto& c = cells[i * gs.size() + j];
      const double share = hi > lo ? (c.mean_accuracy - lo) / (hi - lo) : 1.0;
      h += fmt::format("<td style=\"background:{};color:{}\">{:.1f}</td>", eval::HeatColour(share),
                       share > 0.55 ? "#fff" : "#000", 100.0 * c.mean_accuracy);
    }
    h += "</tr>\n";
  }
  return h + "</table>\n";
}

}  // namespace

json ToJson(const SkinVibrationResults& r) {
  const auto& o = r.options;
  json j;
  j["setup"] = "skin_vibration";
  j["textures"] = r.textures;
  j["protocol"] = {{"trials", o.trials},
                   {"seed", o.seed},
                   {"texture_train_fraction", o.texture_train_fraction},
                   {"weight_train_fraction", o.weight_train_fraction},
                   {"cv_folds", o.cv_folds},
                   {"cv_repeats", o.cv_repeats},
                   {"grid_C", o.grid.C},
                   {"grid_gamma", o.grid.gamma},
                   {"split_repeats", o.split_repeats},
                   {"weight_descriptor", o.weight_descriptor},
                   {"unseen_weights_kg", o.unseen_weights_kg},
                   {"hardness_folds", o.hardness_folds},
                   {"hardness_repeats", o.hardness_repeats},
                   {"hardness_inner_folds", o.hardness_inner_folds}};
  json texture = json::array();
  for (const auto& t : r.texture) {
    texture.push_back({{"descriptor", t.descriptor},
                       {"dim", t.dim},
                       {"accuracy_mean", t.accuracy_mean},
                       {"accuracy_sd", t.accuracy_sd},
                       {"cv_accuracy_mean", t.cv_accuracy_mean},
                       {"chosen_C", t.chosen_C},
                       {"chosen_gamma", t.chosen_gamma},
                       {"mean_confidence", t.mean_confidence},
                       {"vote_disagreements", t.vote_disagreements},
                       {"published", Published(t.published)},
                       {"confusion", eval::ConfusionJson(t.confusion)}});
  }
  j["texture"] = texture;
  json weight = json::array();
  for (const auto& w : r.weight)
    weight.push_back({{"descriptor", w.descriptor}, {"accuracy_per_texture", w.accuracy}, {"mean", w.mean}});
  j["weight"] = weight;
  json cats = json::array();
  for (const auto& c : r.categories) {
    cats.push_back({{"texture", c.texture},
                    {"covariance", c.covariance},
                    {"accuracy", c.accuracy},
                    {"log_likelihood", c.log_likelihood},
                    {"heavy_share_of_unseen", c.heavy_share}});
  }
  j["weight_categories"] = cats;
  if (!RunsStudy(o.studies, "hardness")) {
    j["hardness"] = nullptr;  // the block did not run
  } else {
    j["hardness"] = {{"accuracy_mean", r.hardness.accuracy_mean},
                     {"accuracy_sd", r.hardness.accuracy_sd},
                     {"folds", r.hardness.folds},
                     {"repeats", r.hardness.repeats},
                     {"features", SkinForceFeatureNames()},
                     {"published", 70.0},
                     {"confusion", eval::ConfusionJson(r.hardness.confusion)}};
  }
  json pairs = json::array();
  for (const auto& p : r.pairs) {
    pairs.push_back({{"a", r.textures[static_cast<std::size_t>(p.a)]},
                     {"b", r.textures[static_cast<std::size_t>(p.b)]},
                     {"accuracy", p.accuracy},
                     {"accuracy_per_weight", p.per_weight},
                     {"accuracy_weights_pooled", p.pooled_accuracy},
                     {"published", Published(p.published)}});
  }
  j["pairwise_clustering"] = pairs;
  json grid = json::array();
  for (const auto& c : r.texture_grid)
    grid.push_back({{"C", c.C}, {"gamma", c.gamma}, {"cv_accuracy", c.mean_accuracy}});
  j["texture_grid_first_split"] = grid;
  j["seconds"] = r.seconds;
  if (r.open_set) j["open_set"] = json::parse(ToJson(*r.open_set).dump());
  return j;
}

std::string FormatSkinVibrationTables(const SkinVibrationResults& r) {
  const auto& o = r.options;
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it,
                 "skin vibration (simulated): {} textures x {} weights x {} trials per behaviour; {} split repeat(s); "
                 "grid {} x {} settings, {}-fold CV x {}\n\n",
                 r.textures.size(), sim::kSkinWeightsKg.size(), o.trials, o.split_repeats, o.grid.C.size(),
                 o.grid.gamma.size(), o.cv_folds, o.cv_repeats);
  if (RunsStudy(o.studies, "texture")) {
    fmt::format_to(
        it,
        "texture: RBF SVM, {:.0f}/{:.0f} split; test accuracy mean +- sd over repeats\n{:<30} {:>4} {:>9} {:>6} {:>8} "
        "{:>10} {:>10} {:>10}\n",
        100 * o.texture_train_fraction, 100 - 100 * o.texture_train_fraction, "descriptor", "dim", "accuracy", "sd",
        "CV", "confidence", "published", "C, gamma");
    for (const auto& t : r.texture) {
      fmt::format_to(it, "{:<30} {:>4} {:>8.1f}% {:>6.1f} {:>7.1f}% {:>10.2f} {:>10}   {}, {}\n", t.descriptor, t.dim,
                     t.accuracy_mean, t.accuracy_sd, t.cv_accuracy_mean, t.mean_confidence, PublishedText(t.published),
                     Pow2(t.chosen_C.front()), Pow2(t.chosen_gamma.front()));
    }
    std::size_t disagreements = 0;
    for (const auto& t : r.texture) disagreements += t.vote_disagreements;
    fmt::format_to(
        it,
        "(labels are the argmax of the Platt probabilities; the one-vs-one vote named another class on {} test records "
        "over all sets and repeats)\n",
        disagreements);
  }
  if (RunsStudy(o.studies, "weight")) {
    fmt::format_to(
        it,
        "\nweight: binary SVM (500 g / 1500 g) per texture, {:.0f}/{:.0f} split, accuracy % mean over repeats\n{:<30}",
        100 * o.weight_train_fraction, 100 - 100 * o.weight_train_fraction, "descriptor");
    for (const auto& n : r.textures) fmt::format_to(it, " {:>14.14}", n);
    fmt::format_to(it, " {:>7}\n", "mean");
    for (const auto& w : r.weight) {
      fmt::format_to(it, "{:<30}", w.descriptor);
      for (const double a : w.accuracy) fmt::format_to(it, " {:>14.1f}", a);
      fmt::format_to(it, " {:>7.1f}\n", w.mean);
    }
    s += "(published: 100 % with mobility+correlation)\n";
  }
  if (RunsStudy(o.studies, "categories")) {
    fmt::format_to(
        it,
        "\nweight categories: EM, 2 components on unlabelled {} descriptors, class-to-cluster accuracy %; fresh "
        "trials (never clustered) at each weight, * = a protocol weight: share (%) assigned to the 1500 g category\n"
        "{:<16} {:<9} {:>9} {:>10}",
        o.weight_descriptor, "texture", "cov", "accuracy", "loglik");
    for (const double w : o.unseen_weights_kg)
      fmt::format_to(it, " {:>7}", fmt::format("{:g} kg{}", w, IsKnownWeight(w) ? "*" : ""));
    s += "\n";
    for (const auto& c : r.categories) {
      fmt::format_to(it, "{:<16} {:<9} {:>9.1f} {:>10.2f}", c.texture, c.covariance, c.accuracy, c.log_likelihood);
      for (const double h : c.heavy_share) fmt::format_to(it, " {:>7.1f}", h);
      s += "\n";
    }
  }
  if (RunsStudy(o.studies, "hardness")) {
    fmt::format_to(
        it,
        "\nhardness: SVM on the grip's total normal force ({}), {}-fold CV x {}: {:.1f} % +- {:.1f} (published 70 %)\n",
        fmt::join(SkinForceFeatureNames(), ", "), r.hardness.folds, r.hardness.repeats, r.hardness.accuracy_mean,
        r.hardness.accuracy_sd);
    fmt::format_to(it, "{:<16}", "true \\ pred");
    for (const auto& n : r.textures) fmt::format_to(it, " {:>14.14}", n);
    s += "\n";
    for (std::size_t a = 0; a < r.textures.size(); ++a) {
      fmt::format_to(it, "{:<16}", r.textures[a]);
      for (std::size_t b = 0; b < r.textures.size(); ++b)
        fmt::format_to(it, " {:>13.1f}%", 100.0 * r.hardness.confusion.RowNormalised(a, b));
      s += "\n";
    }
  }
  if (RunsStudy(o.studies, "pairs")) {
    s += "\npairwise clustering of the grip force: EM, 2 components, class-to-cluster accuracy %, among objects of one "
         "weight "
         "(mean of 500 g and 1500 g) above the diagonal, both weights pooled below\n";
    fmt::format_to(it, "{:<16}", "");
    for (const auto& n : r.textures) fmt::format_to(it, " {:>14.14}", n);
    s += "\n";
    for (std::size_t a = 0; a < r.textures.size(); ++a) {
      fmt::format_to(it, "{:<16}", r.textures[a]);
      for (std::size_t b = 0; b < r.textures.size(); ++b) {
        std::string cell = "";
        for (const auto& p : r.pairs) {
          if (static_cast<std::size_t>(p.a) == a && static_cast<std::size_t>(p.b) == b)
            cell = fmt::format("{:.1f}", p.accuracy);
          if (static_cast<std::size_t>(p.a) == b && static_cast<std::size_t>(p.b) == a)
            cell = fmt::format("({:.1f})", p.pooled_accuracy);
        }
        fmt::format_to(it, " {:>14}", cell);
      }
      s += "\n";
    }
    s += "(published: glass vs sponge 100 %, sand_paper vs bubble_plastic 56 %)\n";
  }
  fmt::format_to(it, "\ntotal {:.1f} s\n", r.seconds);
  if (r.open_set) s += "\nNever-seen texture (open set, docs/open_set.md):\n" + FormatOpenSet(*r.open_set);
  return s;
}

void WriteSkinVibrationHtml(const SkinVibrationResults& r, const std::filesystem::path& path) {
  using eval::HtmlEscape;
  const auto& o = r.options;
  std::string h = eval::ReportHead("Underfoot: texture, weight and compliance from artificial skin (simulated)");
  auto it = std::back_inserter(h);
  fmt::format_to(
      it,
      "<p class=\"kpi\">{} textures x {} weights x {} trials per behaviour (sliding, grip), two forearms of {} skin "
      "cells. Every figure from records never used to fit or choose the model that scores them; {} independent "
      "split(s), confusion matrices summed over them.</p>\n",
      r.textures.size(), sim::kSkinWeightsKg.size(), o.trials, sim::kSkinCellsPerArm, o.split_repeats);

  // Texture.
  if (RunsStudy(o.studies, "texture")) {
    fmt::format_to(
        it,
        "<h2>Texture</h2><p>Multi-class RBF SVM (libsvm, one-vs-one, Platt probabilities); {:.0f}/{:.0f} stratified "
        "split; C and gamma by {}-fold CV repeated {} times over {} settings on the training part, then a refit on "
        "all of it.</p>\n",
        100 * o.texture_train_fraction, 100 - 100 * o.texture_train_fraction, o.cv_folds, o.cv_repeats,
        o.grid.C.size() * o.grid.gamma.size());
    h += "<table><tr><th class=\"n\">descriptor</th><th>dim</th><th>accuracy</th><th>sd</th><th>CV accuracy</th>"
         "<th>mean confidence</th><th>published</th><th>C, gamma (first split)</th></tr>\n";
    for (const auto& t : r.texture) {
      fmt::format_to(
          it,
          "<tr><td class=\"n\">{}</td><td>{}</td><td>{:.1f} %</td><td>{:.1f}</td><td>{:.1f} %</td><td>{:.2f}</td>"
          "<td>{}</td><td>{}, {}</td></tr>\n",
          HtmlEscape(t.descriptor), t.dim, t.accuracy_mean, t.accuracy_sd, t.cv_accuracy_mean, t.mean_confidence,
          PublishedText(t.published), Pow2(t.chosen_C.front()), Pow2(t.chosen_gamma.front()));
    }
    h += "</table>\n";
    std::vector<std::string> labels;
    eval::BarSeries ours{"ours", {}}, pub{"published", {}};
    for (const auto& t : r.texture) {
      labels.push_back(Short(t.descriptor));
      ours.values.push_back(t.accuracy_mean);
      pub.values.push_back(t.published >= 0.0 ? t.published : std::nan(""));
    }
    h += eval::BarChart("Texture accuracy (%) per descriptor set", labels, {ours, pub}, 100.0, "{:.1f}");
    const auto best = std::max_element(r.texture.begin(), r.texture.end(),
                                       [](const auto& a, const auto& b) { return a.accuracy_mean < b.accuracy_mean; });
    for (const auto& t : r.texture) {
      if (t.descriptor == "activity" || t.descriptor == "mobility" || &t == &*best) {
        h += eval::ConfusionHeatmap(t.confusion, r.textures, "Texture, " + t.descriptor,
                                    fmt::format("{:.1f} %", t.accuracy_mean), "records");
      }
    }
    h += GridTable(r.texture_grid, "CV accuracy (%) over the grid, " + o.weight_descriptor + ", first split");
  }

  // Weight.
  if (RunsStudy(o.studies, "weight")) {
    fmt::format_to(
        it,
        "<h2>Weight</h2><p>Per texture, a binary SVM (500 g against 1500 g) on that texture's sliding records, "
        "{:.0f}/{:.0f} split, the same grid search; accuracy mean over {} repeats. Published: 100 % with "
        "mobility+correlation.</p><table><tr><th class=\"n\">descriptor</th>",
        100 * o.weight_train_fraction, 100 - 100 * o.weight_train_fraction, o.split_repeats);
    for (const auto& n : r.textures) fmt::format_to(it, "<th>{}</th>", HtmlEscape(n));
    h += "<th>mean</th></tr>\n";
    for (const auto& w : r.weight) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td>", HtmlEscape(w.descriptor));
      for (const double a : w.accuracy) fmt::format_to(it, "<td>{:.1f} %</td>", a);
      fmt::format_to(it, "<td>{:.1f} %</td></tr>\n", w.mean);
    }
    h += "</table>\n";
  }

  // Categories.
  if (RunsStudy(o.studies, "categories")) {
    fmt::format_to(
        it,
        "<h2>Weight categories</h2><p>EM Gaussian mixture with 2 components on the unlabelled {} descriptors "
        "(standardised), {} k-means++ starts; each component takes its majority weight (class-to-cluster). Diagonal "
        "covariance is the method's model (WEKA's EM); the full covariance, 78 parameters per component from about "
        "15 records, is shown beside it. Fresh trials (never clustered) of unseen weights, and of the two protocol "
        "weights, are assigned to the most probable component.</p>\n",
        HtmlEscape(o.weight_descriptor), o.mixture.n_init);
    h += "<table><tr><th class=\"n\">texture</th><th class=\"n\">covariance</th><th>class-to-cluster</th><th>mean "
         "log-lik.</th>";
    for (const double w : o.unseen_weights_kg)
      fmt::format_to(it, "<th>{:g} kg{}: heavy</th>", w, IsKnownWeight(w) ? " (known)" : "");
    h += "</tr>\n";
    for (const auto& c : r.categories) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{:.1f} %</td><td>{:.2f}</td>",
                     HtmlEscape(c.texture), c.covariance, c.accuracy, c.log_likelihood);
      for (const double s : c.heavy_share) fmt::format_to(it, "<td>{:.0f} %</td>", s);
      h += "</tr>\n";
    }
    h += "</table>\n";
    std::vector<eval::LineSeries> lines;
    for (std::size_t t = 0; t < r.categories.size(); ++t) {
      const auto& c = r.categories[t];
      if (c.covariance != "diagonal") continue;
      eval::LineSeries l{c.texture, {}, {}, {}, static_cast<int>(lines.size()), c.texture == "all textures"};
      for (std::size_t w = 0; w < o.unseen_weights_kg.size(); ++w) {
        l.x.push_back(o.unseen_weights_kg[w]);
        l.y.push_back(c.heavy_share[w]);
      }
      lines.push_back(std::move(l));
    }
    h += eval::LineChart("Fresh trials: share put in the 1500 g category (diagonal)", "object weight (kg)",
                         "assigned heavy (%)", lines, 0.0, 100.0, 1.0, "midpoint");
  }

  // Hardness and pairs.
  if (RunsStudy(o.studies, "hardness")) {
    fmt::format_to(
        it,
        "<h2>Hardness</h2><p>RBF SVM on descriptors of the grip's total normal force ({}); {}-fold CV repeated {} "
        "times, C and gamma chosen by {}-fold CV inside each training part: {:.1f} % +- {:.1f} (published 70 %).</p>\n",
        HtmlEscape(fmt::format("{}", fmt::join(SkinForceFeatureNames(), ", "))), r.hardness.folds, r.hardness.repeats,
        o.hardness_inner_folds, r.hardness.accuracy_mean, r.hardness.accuracy_sd);
    h += eval::ConfusionHeatmap(r.hardness.confusion, r.textures, "Hardness from the grip force",
                                fmt::format("{:.1f} %", r.hardness.accuracy_mean), "records");
  }
  if (RunsStudy(o.studies, "pairs")) {
    h += "<h3>Pairwise clustering of the grip force</h3><p>EM with 2 components (diagonal) on the grip records of two "
         "textures, "
         "class-to-cluster accuracy. Above the diagonal: among objects of one weight (the mean of 500 g and 1500 g), "
         "since the "
         "holding force scales with the weight; below: both weights pooled. Published: glass vs sponge 100 %, sand "
         "paper vs "
         "bubble plastic 56 %.</p>"
         "<table><tr><th></th>";
    for (const auto& n : r.textures) fmt::format_to(it, "<th>{}</th>", HtmlEscape(n));
    h += "</tr>\n";
    for (std::size_t a = 0; a < r.textures.size(); ++a) {
      fmt::format_to(it, "<tr><th>{}</th>", HtmlEscape(r.textures[a]));
      for (std::size_t b = 0; b < r.textures.size(); ++b) {
        const SkinPairRow* p = nullptr;
        bool above = true;
        for (const auto& q : r.pairs) {
          if (static_cast<std::size_t>(q.a) == a && static_cast<std::size_t>(q.b) == b) p = &q, above = true;
          if (static_cast<std::size_t>(q.a) == b && static_cast<std::size_t>(q.b) == a) p = &q, above = false;
        }
        if (p == nullptr) {
          h += "<td></td>";
        } else {
          const double v = above ? p->accuracy : p->pooled_accuracy;
          const double share = std::clamp((v - 50.0) / 50.0, 0.0, 1.0);
          fmt::format_to(it, "<td style=\"background:{};color:{}\">{:.0f} %{}</td>", eval::HeatColour(share),
                         share > 0.55 ? "#fff" : "#000", v,
                         above && p->published >= 0.0 ? fmt::format(" (pub. {:.0f})", p->published) : "");
        }
      }
      h += "</tr>\n";
    }
    h += "</table>\n";
  }
  if (r.open_set) h += "<h2>Never-seen texture (open set)</h2>\n" + OpenSetHtml(*r.open_set);
  fmt::format_to(it,
                 "<p>Total {:.1f} s. Simulator: docs/sim_skin_slide.md; method and choices: "
                 "docs/skin_vibration.md.</p></body></html>\n",
                 r.seconds);
  eval::WriteTextFile(path, h);
}

// ---- HapMat

json ToJson(const HapMatResults& r) {
  json j;
  j["setup"] = "skin_vibration";
  j["data"] = "hapmat_imu_texture";
  j["dir"] = r.dir.string();
  j["materials"] = r.materials;
  j["windows_per_material"] = r.windows_per_material;
  j["rate_hz"] = r.rate_hz;
  j["protocol"] = {
      {"window_s", r.options.window_s}, {"blocks", r.options.blocks}, {"guard_windows", r.options.guard_windows}};
  json rows = json::array();
  for (const auto& x : r.rows) {
    rows.push_back({{"sensors", x.sensors},
                    {"descriptor", x.descriptor},
                    {"block_accuracy", x.block_accuracy},
                    {"block_sd", x.block_sd},
                    {"shuffled_accuracy", x.shuffled_accuracy}});
  }
  j["rows"] = rows;
  j["best"] = r.best_label;
  j["best_confusion"] = eval::ConfusionJson(r.best_confusion);
  j["seconds"] = r.seconds;
  return j;
}

std::string FormatHapMatTables(const HapMatResults& r) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it,
      "HapMat ({}): {} materials, {} windows of {:g} s each at {:g} Hz; {} contiguous time blocks, {} window(s) "
      "dropped either side of the test block\n",
      r.dir.string(), r.materials.size(), r.windows_per_material, r.options.window_s, r.rate_hz, r.options.blocks,
      r.options.guard_windows);
  fmt::format_to(it, "{:<11} {:<30} {:>15} {:>6} {:>17}\n", "sensors", "descriptor", "block split", "sd",
                 "shuffled (leaky)");
  for (const auto& x : r.rows) {
    fmt::format_to(it, "{:<11} {:<30} {:>14.1f}% {:>6.1f} {:>16.1f}%\n", x.sensors, x.descriptor, x.block_accuracy,
                   x.block_sd, x.shuffled_accuracy);
  }
  fmt::format_to(it, "best (block split): {}; chance 20 %\n{:<12}", r.best_label, "true \\ pred");
  for (const auto& m : r.materials) fmt::format_to(it, " {:>8}", m);
  s += "\n";
  for (std::size_t a = 0; a < r.materials.size(); ++a) {
    fmt::format_to(it, "{:<12}", r.materials[a]);
    for (std::size_t b = 0; b < r.materials.size(); ++b) fmt::format_to(it, " {:>8}", r.best_confusion.Count(a, b));
    s += "\n";
  }
  fmt::format_to(it, "total {:.1f} s\n", r.seconds);
  return s;
}

void WriteHapMatHtml(const HapMatResults& r, const std::filesystem::path& path) {
  using eval::HtmlEscape;
  std::string h = eval::ReportHead("Underfoot: skin-vibration descriptors on HapMat (real IMU swipes)");
  auto it = std::back_inserter(h);
  fmt::format_to(
      it,
      "<p class=\"kpi\">{} materials, one continuous recording each (a hand-swiped IMU stick, {:g} Hz), cut into "
      "{} windows of {:g} s. Test folds are {} contiguous time blocks; {} window(s) either side of the test block "
      "are left out of training. The shuffled column splits windows at random (neighbours on both sides): it "
      "shows how much a random split flatters this data.</p>\n",
      r.materials.size(), r.rate_hz, r.windows_per_material, r.options.window_s, r.options.blocks,
      r.options.guard_windows);
  h += "<table><tr><th class=\"n\">sensors</th><th class=\"n\">descriptor</th><th>block split</th><th>sd</th>"
       "<th>shuffled (leaky)</th></tr>\n";
  for (const auto& x : r.rows) {
    fmt::format_to(
        it,
        "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{:.1f} %</td><td>{:.1f}</td><td>{:.1f} %</td></tr>\n",
        HtmlEscape(x.sensors), HtmlEscape(x.descriptor), x.block_accuracy, x.block_sd, x.shuffled_accuracy);
  }
  h += "</table>\n";
  std::vector<std::string> labels;
  eval::BarSeries block{"block split", {}}, shuffled{"shuffled (leaky)", {}};
  for (const auto& x : r.rows) {
    if (x.sensors != "accel") continue;
    labels.push_back(Short(x.descriptor));
    block.values.push_back(x.block_accuracy);
    shuffled.values.push_back(x.shuffled_accuracy);
  }
  h += eval::BarChart("HapMat accuracy (%), accelerometer only", labels, {block, shuffled}, 100.0, "{:.1f}");
  h += eval::ConfusionHeatmap(r.best_confusion, r.materials, "Block split, " + r.best_label,
                              fmt::format("{:.1f} %", 100.0 * r.best_confusion.Accuracy()), "windows");
  fmt::format_to(it, "<p>Total {:.1f} s. Data: {}.</p></body></html>\n", r.seconds, HtmlEscape(r.dir.string()));
  eval::WriteTextFile(path, h);
}

}  // namespace underfoot::pipelines
