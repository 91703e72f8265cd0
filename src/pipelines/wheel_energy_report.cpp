// Tables, JSON and the HTML report of the wheel-energy studies.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "underfoot/eval/metrics_json.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/pipelines/block_config.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"

namespace underfoot::pipelines {
namespace {

using nlohmann::json;

// NaN is not JSON: null.
json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json Nums(std::span<const double> v) {
  json a = json::array();
  for (const double x : v) a.push_back(Num(x));
  return a;
}

std::vector<std::string> KnownNames(const WheelEnergyResults& r) {
  std::vector<std::string> k;
  for (std::size_t s = 0; s < r.surfaces.size(); ++s)
    if (static_cast<int>(s) != r.unknown_surface) k.push_back(r.surfaces[s]);
  return k;
}

std::string Pct(double v) { return std::isfinite(v) ? fmt::format("{:.1f}", v) : "-"; }

}  // namespace

json ToJson(const WheelEnergyResults& r) {
  const auto& o = r.options;
  json j;
  j["setup"] = "wheel_energy";
  j["surfaces"] = r.surfaces;
  j["unknown_surface"] = r.surfaces[static_cast<std::size_t>(r.unknown_surface)];
  j["sessions"] = {
      {"model_trials", o.model_trials}, {"detector_trials", o.detector_trials}, {"test_trials", o.test_trials}};
  j["samples"] = {{"model", r.model_samples}, {"test", r.test_samples}};
  j["front_end"] = ToJson(o.data.front_end);
  j["surface_database"] = ToJson(r.database);
  json fits = json::array();
  for (std::size_t i = 0; i < r.model_fits.size(); ++i) {
    const auto& f = r.model_fits[i];
    fits.push_back({{"surface", f.surface},
                    {"amplitude", f.amplitude},
                    {"sigma", f.sigma},
                    {"mape_percent",
                     {{"harmonic_published_basis", Num(f.harmonic_mape)},
                      {"dct_3_largest", Num(f.dct_mape)},
                      {"polynomial_4", Num(f.poly4_mape)},
                      {"polynomial_8", Num(f.poly8_mape)}}},
                    {"dct_basis", {f.dct_order1, f.dct_phase1, f.dct_order2, f.dct_phase2}},
                    {"ke_by_direction_test", Nums(r.ke_by_direction[i])}});
  }
  j["surface_models"] = fits;
  json val = json::array();
  for (const auto& [a, acc] : r.memory_validation) val.push_back({{"a", a}, {"validation_accuracy", acc}});
  json cls = json::array();
  for (const auto& c : r.classifier)
    cls.push_back({{"experiment", c.experiment},
                   {"front_end", c.front_end},
                   {"memory_coefficient", c.memory_coefficient},
                   {"accuracy_no_memory", c.accuracy_no_memory},
                   {"accuracy_memory", c.accuracy_memory},
                   {"scored_frames", c.scored},
                   {"undefined_frames", c.undefined},
                   {"published_no_memory", c.published_no_memory},
                   {"published_memory", c.published_memory}});
  j["classifier"] = {{"memory_coefficient", r.memory_coefficient},
                     {"memory_validation", val},
                     {"experiments", cls},
                     {"linear_confusion_memory", eval::ConfusionJson(r.linear_confusion_memory)},
                     {"classes", KnownNames(r)}};
  json det = json::array();
  for (const auto& d : r.detectors)
    det.push_back({{"name", d.name},
                   {"accuracy_per_surface", Nums(d.accuracy_per_surface)},
                   {"balanced_accuracy", d.balanced_accuracy},
                   {"f_score", d.f_score},
                   {"fit_s", d.fit_s},
                   {"heldout_rotation_accuracy", Nums(d.rotation_heldout_accuracy)}});
  json by_dir = json::array();
  for (const auto& b : r.detection_by_direction) by_dir.push_back(Nums(b));
  j["detectors"] = {{"windows",
                     {{"samples", o.windows.window},
                      {"directions", {o.windows.min_directions, o.windows.max_directions}},
                      {"train_windows_per_class_and_model", o.windows.windows_per_class},
                      {"test_windows_per_surface", o.test_windows_per_surface}}},
                    {"models", det},
                    {"best", r.best_detector},
                    {"best_accuracy_by_direction", by_dir}};
  json idm = json::array(), idk = json::array();
  for (std::size_t w = 0; w < r.identification_mape.size(); ++w) {
    idm.push_back(
        {{"width_s", o.identification_widths_s[w]}, {"mape_by_directions_from_3", Nums(r.identification_mape[w])}});
    idk.push_back({{"width_s", o.identification_widths_s[w]},
                   {"mape_by_directions_from_3", Nums(r.identification_mape_known[w])}});
  }
  json idc = json::array();
  for (const auto& x : r.identified)
    idc.push_back(
        {{"database", x.database}, {"accuracy_per_surface", Nums(x.accuracy_per_surface)}, {"accuracy", x.accuracy}});
  j["identification"] = {{"speed_m_s", o.identification_speed_m_s},
                         {"direction_order_deg", r.direction_order_deg},
                         {"unknown_surface", idm},
                         {"known_surfaces_mean", idk},
                         {"floor_mape_full_sweep", r.identification_floor_mape},
                         {"floor_mape_full_sweep_known", r.identification_floor_mape_known},
                         {"classification", idc}};
  j["timing_s"] = {{"simulate", r.simulate_s}, {"total", r.total_s}};
  return j;
}

std::string FormatWheelEnergyTables(const WheelEnergyResults& r) {
  const auto& o = r.options;
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(
      it,
      "wheel energy: {} surfaces ({} held out as unknown); sessions: models {}, detectors/memory {}, test {}; "
      "{} model and {} test frames\n\n",
      r.surfaces.size(), r.surfaces[static_cast<std::size_t>(r.unknown_surface)], fmt::join(o.model_trials, ","),
      fmt::join(o.detector_trials, ","), fmt::join(o.test_trials, ","), r.model_samples, r.test_samples);
  fmt::format_to(it,
                 "surface models: MAPE (%) on the test sessions of models fitted on the model sessions\n{:<22} {:>8} "
                 "{:>8} {:>8} {:>8} {:>8}  {}\n",
                 "surface", "harmonic", "DCT-3", "poly 4", "poly 8", "sigma", "A0, A1, A2 (published basis)");
  for (const auto& f : r.model_fits)
    fmt::format_to(
        it,
        "{:<22} {:>8.2f} {:>8.2f} {:>8.2f} {:>8.2f} {:>8.3f}  {:.3f}, {:.3f}, {:.3f}  (DCT kept orders {:g}, {:g})\n",
        f.surface, f.harmonic_mape, f.dct_mape, f.poly4_mape, f.poly8_mape, f.sigma, f.amplitude[0], f.amplitude[1],
        f.amplitude[2], f.dct_order1, f.dct_order2);
  if (RunsStudy(o.studies, "classifier")) {
    fmt::format_to(it,
                   "\nclassifier on the {} known surfaces, memory coefficient a chosen on the detector sessions\n"
                   "{:<44} {:<8} {:>6} {:>10} {:>8} {:>13} {:>13} {:>8} {:>9}\n",
                   r.surfaces.size() - 1, "front end", "run", "a", "no memory", "memory", "published no",
                   "published mem", "frames", "undefined");
    for (const auto& c : r.classifier)
      fmt::format_to(it, "{:<44} {:<8} {:>6g} {:>9.1f}% {:>7.1f}% {:>12.1f}% {:>12.1f}% {:>8} {:>9}\n", c.front_end,
                     c.experiment, c.memory_coefficient, c.accuracy_no_memory, c.accuracy_memory, c.published_no_memory,
                     c.published_memory, c.scored, c.undefined);
  }
  if (RunsStudy(o.studies, "detectors")) {
    fmt::format_to(it,
                   "\nunknown-surface detectors ({} held out; windows of {} frames, {}..{} directions; accuracy % per "
                   "test surface, "
                   "AND over the known models)\n{:<24}",
                   r.surfaces[static_cast<std::size_t>(r.unknown_surface)], o.windows.window, o.windows.min_directions,
                   o.windows.max_directions, "detector");
    for (const auto& n : r.surfaces) fmt::format_to(it, " {:>10.10}", n);
    fmt::format_to(it, " {:>9} {:>8} {:>8}\n", "balanced", "F-score", "fit s");
    for (const auto& d : r.detectors) {
      fmt::format_to(it, "{:<24}", d.name);
      for (const double a : d.accuracy_per_surface) fmt::format_to(it, " {:>10.1f}", a);
      fmt::format_to(it, " {:>9.1f} {:>8.1f} {:>8.2f}\n", d.balanced_accuracy, d.f_score, d.fit_s);
    }
    fmt::format_to(it, "held-out rotation: accuracy % on each surface when it is the one left out of training\n{:<24}",
                   "detector");
    for (const auto& n : r.surfaces) fmt::format_to(it, " {:>10.10}", n);
    s += "\n";
    for (const auto& d : r.detectors) {
      fmt::format_to(it, "{:<24}", d.name);
      for (const double a : d.rotation_heldout_accuracy) fmt::format_to(it, " {:>10}", Pct(a));
      s += "\n";
    }
    fmt::format_to(it, "best detector: {} (published best: 96.2 % on the held-out surface)\n", r.best_detector);
  }
  if (RunsStudy(o.studies, "identification")) {
    fmt::format_to(
        it,
        "\nidentification of {} at {:g} m/s: MAPE (%) against its full sweep of the same session; directions in the "
        "order chosen on the known surfaces: {}\n{:>8}",
        r.surfaces[static_cast<std::size_t>(r.unknown_surface)], o.identification_speed_m_s,
        fmt::join(r.direction_order_deg, ", "), "width s");
    const std::size_t cols = r.identification_mape.empty() ? 0 : r.identification_mape.front().size();
    for (std::size_t n = 0; n < cols; ++n) fmt::format_to(it, " {:>6}", fmt::format("{} dir", n + 3));
    s += "\n";
    for (std::size_t w = 0; w < r.identification_mape.size(); ++w) {
      fmt::format_to(it, "{:>8g}", o.identification_widths_s[w]);
      for (const double e : r.identification_mape[w]) fmt::format_to(it, " {:>6.2f}", e);
      fmt::format_to(it, "   (known surfaces: {:.2f} .. {:.2f})\n",
                     *std::min_element(r.identification_mape_known[w].begin(), r.identification_mape_known[w].end()),
                     *std::max_element(r.identification_mape_known[w].begin(), r.identification_mape_known[w].end()));
    }
    fmt::format_to(
        it,
        "floor (the model fitted on the whole same-session sweep, every direction and speed): {:.2f} % (known "
        "surfaces: {:.2f} %)\n",
        r.identification_floor_mape, r.identification_floor_mape_known);
    s += "(published: 9 directions x 0.5 s -> MAPE about 3 %)\n";
    fmt::format_to(it, "\nclassification of all {} surfaces (memory a = {:g}), accuracy %\n{:<64}", r.surfaces.size(),
                   r.memory_coefficient, "database");
    for (const auto& n : r.surfaces) fmt::format_to(it, " {:>10.10}", n);
    fmt::format_to(it, " {:>8}\n", "mean");
    for (const auto& x : r.identified) {
      fmt::format_to(it, "{:<64}", x.database);
      for (const double a : x.accuracy_per_surface) fmt::format_to(it, " {:>10.1f}", a);
      fmt::format_to(it, " {:>8.1f}\n", x.accuracy);
    }
  }
  fmt::format_to(it, "\nsimulation {:.1f} s, total {:.1f} s\n", r.simulate_s, r.total_s);
  return s;
}

void WriteWheelEnergyHtml(const WheelEnergyResults& r, const std::filesystem::path& path) {
  using eval::HtmlEscape;
  const auto& o = r.options;
  std::string h = eval::ReportHead("Underfoot: wheel-energy surface classification (simulated omni-wheel robot)");
  auto it = std::back_inserter(h);
  fmt::format_to(
      it,
      "<p class=\"kpi\">{} surfaces, {} kept out of training as the unknown one. Sessions: surface models fitted on "
      "trials {}, detectors and the memory coefficient chosen on trials {}, every figure below from trials {}.</p>\n",
      r.surfaces.size(), HtmlEscape(r.surfaces[static_cast<std::size_t>(r.unknown_surface)]),
      fmt::join(o.model_trials, ", "), fmt::join(o.detector_trials, ", "), fmt::join(o.test_trials, ", "));

  // K_e against direction with the models.
  {
    std::vector<eval::LineSeries> lines;
    double lo = 1e300, hi = -1e300;
    for (std::size_t s = 0; s < r.surfaces.size(); ++s) {
      eval::LineSeries data{r.surfaces[s] + " (test sessions)", {}, {}, {}, static_cast<int>(s), false};
      eval::LineSeries model{r.surfaces[s] + " model", {}, {}, {}, static_cast<int>(s), true};
      for (std::size_t b = 0; b < 72; ++b) {
        const double a = 5.0 * static_cast<double>(b);
        if (std::isfinite(r.ke_by_direction[s][b])) {
          data.x.push_back(a);
          data.y.push_back(r.ke_by_direction[s][b]);
          lo = std::min(lo, data.y.back());
          hi = std::max(hi, data.y.back());
        }
        model.x.push_back(a);
        model.y.push_back(r.database.surfaces[s].model.Evaluate(a));
      }
      lines.push_back(std::move(data));
      lines.push_back(std::move(model));
    }
    h += "<h2>Energy coefficient against the direction of motion</h2>";
    h += "<p>Points: the test sessions' mean K_e per 5-degree bin; dashed: the harmonic models fitted on the model "
         "sessions.</p>";
    h += eval::LineChart("K_e by direction: test sessions and surface models", "direction of motion alpha (deg)", "K_e",
                         lines, std::floor(lo * 0.9), std::ceil(hi * 1.05));
    h += "<table><tr><th class=\"n\">surface</th><th>A0</th><th>A1</th><th>A2</th><th>sigma</th><th>MAPE harmonic</th>"
         "<th>MAPE DCT-3</th><th>MAPE poly 4</th><th>MAPE poly 8</th></tr>\n";
    for (const auto& f : r.model_fits)
      fmt::format_to(
          it,
          "<tr><td class=\"n\">{}</td><td>{:.3f}</td><td>{:.3f}</td><td>{:.3f}</td><td>{:.3f}</td><td>{:.2f} %</td>"
          "<td>{:.2f} %</td><td>{:.2f} %</td><td>{:.2f} %</td></tr>\n",
          HtmlEscape(f.surface), f.amplitude[0], f.amplitude[1], f.amplitude[2], f.sigma, f.harmonic_mape, f.dct_mape,
          f.poly4_mape, f.poly8_mape);
    h += "</table>\n";
  }

  // Classifier.
  {
    h += "<h2>Classifier with and without memory</h2>";
    fmt::format_to(
        it,
        "<p>Membership of each known surface N(K_e - f_s(alpha); 0, sigma_s) + 1e-3, normalised; memory: an "
        "exponential moving average with a = {:g}, chosen on the detector sessions (validation below). Frames "
        "where the wheels stand on two surfaces are not scored.</p>\n",
        r.memory_coefficient);
    h += "<table><tr><th class=\"n\">front end</th><th class=\"n\">run</th><th>a</th><th>no memory</th><th>memory</th>"
         "<th>published no memory</th><th>published memory</th><th>scored frames</th><th>undefined frames</th></tr>\n";
    for (const auto& c : r.classifier)
      fmt::format_to(it,
                     "<tr><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{:g}</td><td>{:.1f} %</td><td>{:.1f} "
                     "%</td><td>{:.1f} %</td>"
                     "<td>{:.1f} %</td><td>{}</td><td>{}</td></tr>\n",
                     HtmlEscape(c.front_end), HtmlEscape(c.experiment), c.memory_coefficient, c.accuracy_no_memory,
                     c.accuracy_memory, c.published_no_memory, c.published_memory, c.scored, c.undefined);
    h += "</table>\n";
    std::vector<std::string> labels;
    eval::BarSeries no{"no memory", {}}, mem{"memory", {}}, pub{"published, memory", {}};
    for (const auto& c : r.classifier) {
      if (c.front_end != r.classifier.front().front_end) continue;
      labels.push_back(c.experiment);
      no.values.push_back(c.accuracy_no_memory);
      mem.values.push_back(c.accuracy_memory);
      pub.values.push_back(c.published_memory);
    }
    h += eval::BarChart("Accuracy (%), " + r.classifier.front().front_end, labels, {no, mem, pub}, 100.0, "{:.1f}");
    eval::LineSeries v{"validation accuracy", {}, {}, {}};
    for (const auto& [a, acc] : r.memory_validation) {
      v.x.push_back(a);
      v.y.push_back(acc);
    }
    h += eval::LineChart("Choosing a on the detector sessions (linear, circle, square)", "a (1 = no memory)",
                         "accuracy (%)", {v}, 0.0, 100.0, r.memory_coefficient, "chosen");
    h += eval::ConfusionHeatmap(r.linear_confusion_memory, KnownNames(r), "Linear runs, with memory", "test sessions",
                                "frames");
  }

  // Detectors.
  {
    fmt::format_to(
        it,
        "<h2>Unknown-surface detectors</h2><p>Windows of {} frames (2 s) from {}..{} directions; features against "
        "each known model: |mean deviation| / A0, mean direction, the model's std / A0, |mean deviation| in stds. A "
        "window is unknown "
        "only if the detector says \"different\" against every known model. Trained on windows of the known "
        "surfaces of the detector sessions (each against itself and against the others, balanced); tested on the "
        "test sessions, {} windows per surface.</p>\n",
        o.windows.window, o.windows.min_directions, o.windows.max_directions, o.test_windows_per_surface);
    h += "<table><tr><th class=\"n\">detector</th>";
    for (const auto& n : r.surfaces) fmt::format_to(it, "<th>{}</th>", HtmlEscape(n));
    h += "<th>balanced</th><th>F-score (unknown)</th><th>fit (s)</th></tr>\n";
    for (const auto& d : r.detectors) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td>", HtmlEscape(d.name));
      for (const double a : d.accuracy_per_surface) fmt::format_to(it, "<td>{:.1f} %</td>", a);
      fmt::format_to(it, "<td>{:.1f} %</td><td>{:.1f}</td><td>{:.2f}</td></tr>\n", d.balanced_accuracy, d.f_score,
                     d.fit_s);
    }
    h += "</table><p>Held-out rotation: the accuracy on each surface when it is the one left out of the detector's "
         "training "
         "and of the database.</p><table><tr><th class=\"n\">detector</th>";
    for (const auto& n : r.surfaces) fmt::format_to(it, "<th>{}</th>", HtmlEscape(n));
    h += "</tr>\n";
    for (const auto& d : r.detectors) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td>", HtmlEscape(d.name));
      for (const double a : d.rotation_heldout_accuracy) fmt::format_to(it, "<td>{}</td>", Pct(a));
      h += "</tr>\n";
    }
    h += "</table>\n";
    std::vector<eval::LineSeries> lines;
    for (std::size_t s = 0; s < r.detection_by_direction.size(); ++s) {
      eval::LineSeries l{r.surfaces[s], {}, {}, {}};
      for (std::size_t b = 0; b < 72; ++b) {
        l.x.push_back(5.0 * static_cast<double>(b));
        l.y.push_back(r.detection_by_direction[s][b]);
      }
      lines.push_back(std::move(l));
    }
    h += eval::LineChart(fmt::format("Detection by direction, {}, one-direction windows", r.best_detector),
                         "direction of motion alpha (deg)", "accuracy (%)", lines, 0.0, 100.0);
  }

  // Identification.
  {
    fmt::format_to(
        it,
        "<h2>Identifying the unknown surface</h2><p>Least squares for A0..A2 from the first w seconds after the "
        "start-up of linear runs at {:g} m/s in the first n directions of the order chosen greedily by MAPE on the "
        "known surfaces ({} deg). MAPE against the per-direction means of the surface's full sweep in the same "
        "session. The floor, the model fitted on that whole sweep: {:.2f} % (known surfaces {:.2f} %). Published: 9 "
        "directions x 0.5 s, MAPE about 3 %.</p>\n",
        o.identification_speed_m_s, fmt::join(r.direction_order_deg, ", "), r.identification_floor_mape,
        r.identification_floor_mape_known);
    std::vector<eval::LineSeries> lines;
    double hi = 1.0;
    for (std::size_t w = 0; w < r.identification_mape.size(); ++w) {
      eval::LineSeries l{fmt::format("{:g} s per direction", o.identification_widths_s[w]), {}, {}, {}};
      for (std::size_t n = 0; n < r.identification_mape[w].size(); ++n) {
        l.x.push_back(static_cast<double>(n + 3) * o.identification_widths_s[w]);
        l.y.push_back(r.identification_mape[w][n]);
        hi = std::max(hi, l.y.back());
      }
      lines.push_back(std::move(l));
    }
    h += eval::LineChart("Identified model: MAPE vs identification time",
                         "identification time = directions x width (s)", "MAPE (%)", lines, 0.0, std::ceil(hi * 1.1));
    h += "<table><tr><th class=\"n\">database</th>";
    for (const auto& n : r.surfaces) fmt::format_to(it, "<th>{}</th>", HtmlEscape(n));
    h += "<th>mean</th></tr>\n";
    for (const auto& x : r.identified) {
      fmt::format_to(it, "<tr><td class=\"n\">{}</td>", HtmlEscape(x.database));
      for (const double a : x.accuracy_per_surface) fmt::format_to(it, "<td>{:.1f} %</td>", a);
      fmt::format_to(it, "<td>{:.1f} %</td></tr>\n", x.accuracy);
    }
    h += "</table>\n";
  }
  fmt::format_to(it,
                 "<p>Simulation {:.1f} s, total {:.1f} s. Definitions and references: docs/wheel_energy.md and "
                 "docs/sim_omni_wheel.md.</p></body></html>\n",
                 r.simulate_s, r.total_s);
  eval::WriteTextFile(path, h);
}

}  // namespace underfoot::pipelines
