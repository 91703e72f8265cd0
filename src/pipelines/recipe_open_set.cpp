#include "underfoot/pipelines/recipe_open_set.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "underfoot/eval/folds.hpp"
#include "underfoot/eval/metrics.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"
#include "underfoot/pipelines/recipe_learn.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {
namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

namespace {

double Share(std::size_t n, std::size_t d) { return d == 0 ? 0.0 : static_cast<double>(n) / static_cast<double>(d); }

double ShareBelow(const std::vector<double>& p, double alpha) {
  return Share(static_cast<std::size_t>(std::count_if(p.begin(), p.end(), [&](double v) { return v < alpha; })),
               p.size());
}

/// One held-out class of one view: outer folds over the known runs, each a model with its
/// calibrated unknown score fitted on the fold's training runs only.
HeldOutResult HoldOut(const Recipe& recipe, const OpenSetOptions& o, const WindowSet& ws,
                      const std::vector<std::size_t>& rows, const std::vector<std::size_t>& columns,
                      const models::train::ModelSpec& view_spec, std::size_t unknown_class,
                      const std::function<void(std::size_t, std::size_t)>& fold_progress) {
  const std::size_t C = recipe.classes.size(), D = columns.size(), K = recipe.evaluation.folds;
  HeldOutResult h;
  h.terrain = recipe.classes[unknown_class];
  // Known classes renumbered 0..C-2.
  std::vector<std::int32_t> remap(C, -1);
  for (std::size_t c = 0, n = 0; c < C; ++c) {
    if (c != unknown_class) remap[c] = static_cast<std::int32_t>(n++);
  }
  std::vector<std::size_t> known, unknown;
  for (const std::size_t row : rows)
    (remap[static_cast<std::size_t>(ws.label[row])] < 0 ? unknown : known).push_back(row);
  // Known runs, their class (of most windows) and size, for the grouped folds.
  std::map<std::uint32_t, std::size_t> run_index;
  std::vector<std::uint32_t> runs;
  for (const std::size_t row : known) {
    if (run_index.try_emplace(ws.run[row], runs.size()).second) runs.push_back(ws.run[row]);
  }
  std::vector<std::size_t> votes(runs.size() * (C - 1), 0), sizes(runs.size(), 0);
  for (const std::size_t row : known) {
    const std::size_t i = run_index[ws.run[row]];
    ++votes[i * (C - 1) + static_cast<std::size_t>(remap[static_cast<std::size_t>(ws.label[row])])];
    ++sizes[i];
  }
  std::vector<std::int32_t> labels(runs.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const auto first = votes.begin() + static_cast<std::ptrdiff_t>(i * (C - 1));
    labels[i] = static_cast<std::int32_t>(std::max_element(first, first + static_cast<std::ptrdiff_t>(C - 1)) - first);
  }
  h.known_runs = runs.size();
  {
    std::map<std::uint32_t, int> u;
    for (const std::size_t row : unknown) u[ws.run[row]] = 1;
    h.unknown_runs = u.size();
  }
  const auto run_fold = eval::BalancedGroupFolds(labels, sizes, K, recipe.evaluation.seed);
  std::vector<double> known_p, unknown_p;
  std::size_t correct = 0, correct_before_fold = 0;
  // The never-seen class's runs it learns from, and every run's first clock time.
  std::vector<std::uint32_t> learn_runs;
  std::map<std::uint32_t, double> run_start_s;
  for (const std::size_t row : unknown) {
    const double t0 = static_cast<double>(ws.start[row]) / recipe.clock_rate_hz;
    const auto [it, fresh] = run_start_s.try_emplace(ws.run[row], t0);
    if (!fresh) it->second = std::min(it->second, t0);
    if (fresh && learn_runs.size() < o.learning_runs) learn_runs.push_back(ws.run[row]);
  }
  // Fewer than 2 runs: no other run to test the learned class on.
  if (run_start_s.size() < 2) learn_runs.clear();
  std::vector<double> recall_sum(o.learn_s.size(), 0.0), rest_sum(o.learn_s.size(), 0.0);
  std::vector<std::size_t> rest_curves(o.learn_s.size(), 0);
  std::vector<std::size_t> curves(o.learn_s.size(), 0), after_right(o.learn_s.size(), 0),
      before_right(o.learn_s.size(), 0), curve_windows(o.learn_s.size(), 0);
  std::vector<double> x, q(D), p(C - 1);
  std::vector<std::int32_t> y;
  std::vector<std::uint32_t> groups;
  for (std::size_t k = 0; k < K; ++k) {
    x.clear();
    y.clear();
    groups.clear();
    std::vector<std::size_t> test;
    for (const std::size_t row : known) {
      if (run_fold[run_index[ws.run[row]]] == k) {
        test.push_back(row);
        continue;
      }
      const double* src = ws.features.data() + row * ws.num_features;
      for (const std::size_t c : columns) x.push_back(src[c]);
      y.push_back(remap[static_cast<std::size_t>(ws.label[row])]);
      groups.push_back(ws.run[row]);
    }
    if (test.empty() || y.empty()) {
      if (fold_progress) fold_progress(k + 1, K);
      continue;
    }
    auto spec = view_spec;
    if (auto* rf = std::get_if<models::train::RandomForestParams>(&spec)) rf->seed += 1000 * (k + 1);
    auto model = models::train::MakeClassifier(spec);
    model->Fit(x, y.size(), D, y, C - 1);
    const auto detector = FitUnknownDetector(spec, recipe.unknown.params, x, y.size(), D, y, C - 1, groups, K,
                                             recipe.evaluation.seed + k + 1);
    h.smallest_p_value = std::max(h.smallest_p_value, detector.PValue(std::numeric_limits<double>::infinity()));
    // Score test rows in order, smoothing over each run's consecutive windows as live prediction does.
    const auto score = [&](const std::vector<std::size_t>& set, std::vector<double>& out, bool count_correct) {
      std::map<std::uint32_t, models::train::UnknownSmoother> smoothers;
      for (const std::size_t row : set) {
        const double* src = ws.features.data() + row * ws.num_features;
        for (std::size_t j = 0; j < D; ++j) q[j] = src[columns[j]];
        const std::int32_t label = model->PredictProba(q, p);
        if (count_correct && label == remap[static_cast<std::size_t>(ws.label[row])]) ++correct;
        const double doubt = 1.0 - *std::max_element(p.begin(), p.end());
        auto& sm = smoothers.try_emplace(ws.run[row], recipe.unknown.params.smoothing_windows).first->second;
        out.push_back(detector.PValue(sm.Step(detector.Combine(doubt, detector.Distance(q, label)))));
      }
    };
    score(test, known_p, true);
    score(unknown, unknown_p, false);
    // The learning curve: the fold's model learns the never-seen class from the first T seconds
    // of one of its runs; recall on its other runs, accuracy on the fold's known runs.
    if (!o.learn_s.empty()) {
      RecipeModelView base;
      base.name = "open set";
      base.columns = columns;
      base.classifier = std::move(model);
      base.unknown = detector;
      base.training_windows = y.size();
      base.priors.assign(C - 1, 0.0);
      for (const auto l : y) base.priors[static_cast<std::size_t>(l)] += 1.0 / static_cast<double>(y.size());
      base.feature_min.assign(D, std::numeric_limits<double>::infinity());
      base.feature_max.assign(D, -std::numeric_limits<double>::infinity());
      for (std::size_t i = 0; i < x.size(); ++i) {
        base.feature_min[i % D] = std::min(base.feature_min[i % D], x[i]);
        base.feature_max[i % D] = std::max(base.feature_max[i % D], x[i]);
      }
      const auto payload = base.classifier->ToJson();
      for (std::size_t lr = 0; lr < learn_runs.size(); ++lr) {
        for (std::size_t t = 0; t < o.learn_s.size(); ++t) {
          RecipeModelView v;
          v.columns = columns;
          v.classifier = io::ClassifierFromPayload(payload, "open set");
          v.unknown = base.unknown;
          v.training_windows = base.training_windows;
          v.priors = base.priors;
          v.feature_min = base.feature_min;
          v.feature_max = base.feature_max;
          std::vector<double> learn_rows;
          std::size_t n = 0;
          for (const std::size_t row : unknown) {
            if (ws.run[row] != learn_runs[lr]) continue;
            const double end_s = static_cast<double>(ws.start[row] + ws.length[row] - 1) / recipe.clock_rate_hz;
            if (end_s - run_start_s.at(learn_runs[lr]) > o.learn_s[t]) continue;
            const double* src = ws.features.data() + row * ws.num_features;
            for (const std::size_t c : columns) learn_rows.push_back(src[c]);
            ++n;
          }
          std::string how;
          AddClassToView(v, learn_rows, n, recipe.evaluation.seed + 31 * (k + 1) + lr, how);
          std::vector<double> pl(C);
          std::size_t hit = 0, total = 0, right = 0, hit_rest = 0, rest = 0;
          for (const std::size_t row : unknown) {
            const double* src = ws.features.data() + row * ws.num_features;
            for (std::size_t j = 0; j < D; ++j) q[j] = src[columns[j]];
            if (ws.run[row] == learn_runs[lr]) {
              // The learning run is never a test run; the rest of it (windows sharing no sample with
              // the learned seconds) is shown apart, as what learning reaches at best.
              const double start_s = static_cast<double>(ws.start[row]) / recipe.clock_rate_hz;
              if (start_s - run_start_s.at(learn_runs[lr]) < o.learn_s[t]) continue;
              hit_rest += v.classifier->PredictProba(q, pl) == static_cast<std::int32_t>(C - 1) ? 1 : 0;
              ++rest;
              continue;
            }
            hit += v.classifier->PredictProba(q, pl) == static_cast<std::int32_t>(C - 1) ? 1 : 0;
            ++total;
          }
          if (rest > 0) {
            rest_sum[t] += Share(hit_rest, rest);
            ++rest_curves[t];
          }
          for (const std::size_t row : test) {
            const double* src = ws.features.data() + row * ws.num_features;
            for (std::size_t j = 0; j < D; ++j) q[j] = src[columns[j]];
            right += v.classifier->PredictProba(q, pl) == remap[static_cast<std::size_t>(ws.label[row])] ? 1 : 0;
          }
          recall_sum[t] += Share(hit, total);
          after_right[t] += right;
          before_right[t] += correct - correct_before_fold;
          curve_windows[t] += test.size();
          ++curves[t];
        }
      }
    }
    correct_before_fold = correct;
    if (fold_progress) fold_progress(k + 1, K);
  }
  h.learning_runs = learn_runs.size();
  for (std::size_t t = 0; t < o.learn_s.size(); ++t) {
    h.learned_recall.push_back(curves[t] == 0 ? std::nan("") : recall_sum[t] / static_cast<double>(curves[t]));
    h.known_accuracy_after.push_back(curves[t] == 0 ? std::nan("") : Share(after_right[t], curve_windows[t]));
    h.known_accuracy_before.push_back(curves[t] == 0 ? std::nan("") : Share(before_right[t], curve_windows[t]));
    h.learned_recall_same_run.push_back(rest_curves[t] == 0 ? std::nan("")
                                                            : rest_sum[t] / static_cast<double>(rest_curves[t]));
  }
  h.known_windows = known_p.size();
  h.unknown_windows = unknown_p.size();
  h.known_accuracy = Share(correct, known_p.size());
  // The unknown score is 1 - p: higher means less like the calibration windows.
  std::vector<double> sk(known_p.size()), su(unknown_p.size());
  std::transform(known_p.begin(), known_p.end(), sk.begin(), [](double v) { return 1.0 - v; });
  std::transform(unknown_p.begin(), unknown_p.end(), su.begin(), [](double v) { return 1.0 - v; });
  h.auroc = eval::Auroc(sk, su);
  h.roc = eval::RocCurve(sk, su);
  for (const double a : o.alphas) {
    h.false_alarm.push_back(ShareBelow(known_p, a));
    h.flagged.push_back(ShareBelow(unknown_p, a));
  }
  return h;
}

/// The study of one view (its rows of `ws` and its feature columns) into `v` (name, streams, runs
/// and windows set): every class with windows in it held out in turn, the means over them.
void StudyView(const Recipe& recipe, const OpenSetOptions& o, const WindowSet& ws, const std::vector<std::size_t>& rows,
               const std::vector<std::size_t>& columns, const models::train::ModelSpec& view_spec, OpenSetView& v) {
  const std::size_t C = recipe.classes.size();
  std::vector<std::size_t> classes_here;
  for (std::size_t c = 0; c < C; ++c) {
    if (std::any_of(rows.begin(), rows.end(), [&](std::size_t r) { return ws.label[r] == static_cast<int>(c); }))
      classes_here.push_back(c);
  }
  if (classes_here.size() < 3) {
    v.skipped = fmt::format("{} classes have windows in this view; the study needs at least 3", classes_here.size());
    return;
  }
  // Folds grouped by run need 2 runs of every class (each is a known class in some turn), as
  // protocol (b) does; one run per class would test every known window on a class not trained on.
  {
    std::vector<std::map<std::uint32_t, int>> class_runs(C);
    for (const std::size_t row : rows) class_runs[static_cast<std::size_t>(ws.label[row])][ws.run[row]] = 1;
    std::vector<std::string> short_of;
    for (const std::size_t c : classes_here) {
      if (class_runs[c].size() < 2)
        short_of.push_back(fmt::format("{} has {}", recipe.classes[c], class_runs[c].size()));
    }
    if (!short_of.empty()) {
      v.skipped =
          fmt::format("folds grouped by run need at least 2 runs of every class: {}", fmt::join(short_of, ", "));
      return;
    }
  }
  std::size_t step = 0;
  const std::size_t total = classes_here.size() * recipe.evaluation.folds;
  // A copy of the stage's name: a lambda may not capture a structured binding (clang, C++20).
  const std::string stage = fmt::format("open set, {} view", v.name);
  for (const std::size_t u : classes_here) {
    v.held_out.push_back(HoldOut(recipe, o, ws, rows, columns, view_spec, u, [&](std::size_t, std::size_t) {
      ++step;
      if (o.progress) o.progress(stage, step, total);
    }));
  }
  v.mean_false_alarm.assign(o.alphas.size(), 0.0);
  v.mean_flagged.assign(o.alphas.size(), 0.0);
  for (std::size_t t = 0; t < o.learn_s.size(); ++t) {
    double r = 0.0, b = 0.0, a = 0.0, same = 0.0;
    std::size_t n = 0, n_same = 0;
    for (const auto& h : v.held_out) {
      if (!std::isnan(h.learned_recall_same_run[t])) {
        same += h.learned_recall_same_run[t];
        ++n_same;
      }
      if (std::isnan(h.learned_recall[t])) continue;
      r += h.learned_recall[t];
      b += h.known_accuracy_before[t];
      a += h.known_accuracy_after[t];
      ++n;
    }
    const double d = n == 0 ? std::nan("") : static_cast<double>(n);
    v.mean_learned_recall.push_back(r / d);
    v.mean_learned_recall_same_run.push_back(n_same == 0 ? std::nan("") : same / static_cast<double>(n_same));
    v.mean_known_accuracy_before.push_back(b / d);
    v.mean_known_accuracy_after.push_back(a / d);
  }
  for (const auto& h : v.held_out) {
    v.mean_auroc += h.auroc / static_cast<double>(v.held_out.size());
    for (std::size_t a = 0; a < o.alphas.size(); ++a) {
      v.mean_false_alarm[a] += h.false_alarm[a] / static_cast<double>(v.held_out.size());
      v.mean_flagged[a] += h.flagged[a] / static_cast<double>(v.held_out.size());
    }
  }
}

}  // namespace

OpenSetStudy RunOpenSetStudy(const Recipe& recipe, const fs::path& data_dir, const OpenSetOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  const std::size_t C = recipe.classes.size();
  if (C < 3) {
    throw std::invalid_argument(fmt::format(
        "{}: the open-set study holds out one class and needs at least 2 known ones: the recipe has {} classes",
        recipe.source.string(), C));
  }
  const FeaturePlan plan(recipe);
  const auto runs = DiscoverRuns(recipe, data_dir);
  const std::vector<ExtractedRun> parts = ExtractRuns(recipe, plan, runs, o.threads, o.progress);
  const WindowSet ws = MergeExtracted(recipe, parts);
  RecipeEvalOptions eo;
  eo.quick = o.quick;
  eo.threads = o.threads;
  eo.model_type = o.model_type;
  const auto spec = RecipeModelSpec(recipe, eo, 0);
  OpenSetStudy s;
  s.recipe_name = recipe.name;
  s.recipe_path = recipe.source.string();
  s.data_dir = data_dir.string();
  s.model = DescribeModelSpec(spec);
  s.classes = recipe.classes;
  s.alphas = o.alphas;
  s.learn_s = o.learn_s;
  s.folds = recipe.evaluation.folds;
  s.smoothing_windows = recipe.unknown.params.smoothing_windows;
  s.reference_windows = recipe.unknown.params.reference_windows;
  s.alpha = recipe.unknown.params.alpha;
  s.quick = o.quick;
  const bool has_optional = recipe.RequiredStreams() != recipe.AllStreams();
  std::vector<std::pair<std::string, std::uint32_t>> wanted = {{"full", recipe.AllStreams()}};
  if (has_optional && recipe.evaluation.missing == MissingStreams::kFallback)
    wanted.emplace_back("required", recipe.RequiredStreams());
  for (const auto& [name, streams] : wanted) {
    OpenSetView v;
    v.name = name;
    for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
      if ((streams & (1U << st)) != 0) v.streams.push_back(recipe.streams[st].name);
    }
    const auto columns = plan.Columns(streams);
    std::vector<std::size_t> rows;
    std::map<std::uint32_t, int> view_runs;
    for (std::size_t row = 0; row < ws.rows(); ++row) {
      if ((parts[ws.run[row]].summary.streams_present & streams) != streams) continue;
      rows.push_back(row);
      view_runs[ws.run[row]] = 1;
    }
    v.runs = view_runs.size();
    v.windows = rows.size();
    models::train::ModelSpec view_spec = spec;
    plan.ResolveModelSpec(view_spec, columns);
    StudyView(recipe, o, ws, rows, columns, view_spec, v);
    s.views.push_back(std::move(v));
  }
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

OpenSetStudy RunOpenSetOnWindows(const Recipe& recipe, const WindowSet& ws, const models::train::ModelSpec& spec,
                                 const std::string& source, const std::string& view_name, const OpenSetOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (recipe.classes.size() < 3) {
    throw std::invalid_argument(
        fmt::format("{}: the open-set study holds out one class and needs at least 2 known ones: it has {} classes",
                    source, recipe.classes.size()));
  }
  OpenSetStudy s;
  s.recipe_name = recipe.name;
  s.recipe_path = recipe.source.string();
  s.data_dir = source;
  s.model = DescribeModelSpec(spec);
  s.classes = recipe.classes;
  s.alphas = o.alphas;
  s.learn_s = o.learn_s;
  s.folds = recipe.evaluation.folds;
  s.smoothing_windows = recipe.unknown.params.smoothing_windows;
  s.reference_windows = recipe.unknown.params.reference_windows;
  s.alpha = recipe.unknown.params.alpha;
  s.quick = o.quick;
  OpenSetView v;
  v.name = view_name;
  std::vector<std::size_t> rows(ws.rows()), columns(ws.num_features);
  std::iota(rows.begin(), rows.end(), std::size_t{0});
  std::iota(columns.begin(), columns.end(), std::size_t{0});
  std::map<std::uint32_t, int> runs;
  for (const auto r : ws.run) runs[r] = 1;
  v.runs = runs.size();
  v.windows = rows.size();
  StudyView(recipe, o, ws, rows, columns, spec, v);
  s.views.push_back(std::move(v));
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

namespace {

/// NaN (nothing measured) as null.
Json Numbers(const std::vector<double>& v) {
  Json a = Json::array();
  for (const double x : v) a.push_back(std::isnan(x) ? Json(nullptr) : Json(x));
  return a;
}

}  // namespace

Json ToJson(const OpenSetStudy& s) {
  Json views = Json::array();
  for (const auto& v : s.views) {
    Json held = Json::array();
    for (const auto& h : v.held_out) {
      Json roc = Json::array();
      for (const auto& [fpr, tpr] : h.roc) roc.push_back(Json::array({fpr, tpr}));
      held.push_back(Json{{"terrain", h.terrain},
                          {"known_runs", h.known_runs},
                          {"unknown_runs", h.unknown_runs},
                          {"known_windows", h.known_windows},
                          {"unknown_windows", h.unknown_windows},
                          {"auroc", h.auroc},
                          {"false_alarm", h.false_alarm},
                          {"flagged", h.flagged},
                          {"known_accuracy", h.known_accuracy},
                          {"smallest_p_value", h.smallest_p_value},
                          {"learning",
                           {{"runs", h.learning_runs},
                            {"recall", Numbers(h.learned_recall)},
                            {"recall_rest_of_learning_run", Numbers(h.learned_recall_same_run)},
                            {"known_accuracy_before", Numbers(h.known_accuracy_before)},
                            {"known_accuracy_after", Numbers(h.known_accuracy_after)}}},
                          {"roc", roc}});
    }
    Json j{{"name", v.name}, {"streams", v.streams}, {"runs", v.runs}, {"windows", v.windows}};
    if (!v.skipped.empty()) {
      j["skipped"] = v.skipped;
    } else {
      j["mean_auroc"] = v.mean_auroc;
      j["mean_false_alarm"] = v.mean_false_alarm;
      j["mean_flagged"] = v.mean_flagged;
      j["mean_learning"] = {{"recall", Numbers(v.mean_learned_recall)},
                            {"recall_rest_of_learning_run", Numbers(v.mean_learned_recall_same_run)},
                            {"known_accuracy_before", Numbers(v.mean_known_accuracy_before)},
                            {"known_accuracy_after", Numbers(v.mean_known_accuracy_after)}};
      j["held_out"] = held;
    }
    views.push_back(std::move(j));
  }
  return Json{
      {"type", "recipe_open_set"},
      {"recipe", s.recipe_name},
      {"recipe_file", s.recipe_path},
      {"data", s.data_dir},
      {"model", s.model},
      {"classes", s.classes},
      {"folds", s.folds},
      {"unknown",
       {{"alpha", s.alpha}, {"smoothing_windows", s.smoothing_windows}, {"reference_windows", s.reference_windows}}},
      {"alphas", s.alphas},
      {"learn_s", s.learn_s},
      {"quick", s.quick},
      {"views", views},
      {"seconds", s.seconds}};
}

namespace {

/// When the calibration is too small for an alpha: no window can get a p-value below
/// 1 / (calibration windows + 1), so that alpha flags nothing.
std::string SmallestPNote(const OpenSetStudy& s, const OpenSetView& v) {
  double smallest = 0.0;
  for (const auto& h : v.held_out) smallest = std::max(smallest, h.smallest_p_value);
  std::vector<std::string> below;
  for (const double a : s.alphas) {
    if (a < smallest) below.push_back(fmt::format("{:g} %", 100 * a));
  }
  if (below.empty()) return {};
  return fmt::format(
      "note: the calibration holds so few windows that the smallest p-value a window can get is {:.4f}: at alpha = {} "
      "nothing can be flagged (more calibration windows, or a larger alpha)\n",
      smallest, fmt::join(below, ", "));
}

}  // namespace

std::string FormatOpenSet(const OpenSetStudy& s) {
  std::string out;
  auto it = std::back_inserter(out);
  fmt::format_to(it,
                 "Open set: recipe {} on {}\nmodel: {}; each class in turn never seen in training; {} folds grouped by "
                 "run over the known classes; unknown score smoothed over {} windows\n",
                 s.recipe_name, s.data_dir, s.model, s.folds, s.smoothing_windows);
  for (const auto& v : s.views) {
    if (v.streams.empty())
      fmt::format_to(it, "\n{}: {} runs, {} windows\n", v.name, v.runs, v.windows);
    else
      fmt::format_to(it, "\n{} view ({}): {} runs, {} windows\n", v.name, fmt::join(v.streams, " + "), v.runs,
                     v.windows);
    if (!v.skipped.empty()) {
      fmt::format_to(it, "  not studied: {}\n", v.skipped);
      continue;
    }
    fmt::format_to(it, "{:<14} {:>6}", "never seen", "AUROC");
    for (const double a : s.alphas) fmt::format_to(it, "  {:>9} {:>9}", fmt::format("FA@{:g}%", 100 * a), "flagged");
    fmt::format_to(it, "  {:>9}  runs known/unknown\n", "known acc");
    for (const auto& h : v.held_out) {
      fmt::format_to(it, "{:<14} {:>6.3f}", h.terrain, h.auroc);
      for (std::size_t a = 0; a < s.alphas.size(); ++a)
        fmt::format_to(it, "  {:>8.1f}% {:>8.1f}%", 100 * h.false_alarm[a], 100 * h.flagged[a]);
      fmt::format_to(it, "  {:>8.1f}%  {}/{}\n", 100 * h.known_accuracy, h.known_runs, h.unknown_runs);
    }
    fmt::format_to(it, "{:<14} {:>6.3f}", "mean", v.mean_auroc);
    for (std::size_t a = 0; a < s.alphas.size(); ++a)
      fmt::format_to(it, "  {:>8.1f}% {:>8.1f}%", 100 * v.mean_false_alarm[a], 100 * v.mean_flagged[a]);
    out += '\n';
    out += SmallestPNote(s, v);
    if (s.learn_s.empty()) continue;
    fmt::format_to(it,
                   "learning it from T s of one of its runs: its other runs' recall; known accuracy before -> after\n");
    fmt::format_to(it, "{:<14}", "learned");
    for (const double t : s.learn_s) fmt::format_to(it, "  {:>22}", fmt::format("T = {:g} s", t));
    out += '\n';
    const auto row = [&](const std::string& name, const std::vector<double>& rec, const std::vector<double>& bef,
                         const std::vector<double>& aft) {
      fmt::format_to(it, "{:<14}", name);
      for (std::size_t t = 0; t < s.learn_s.size(); ++t) {
        if (std::isnan(rec[t]))
          fmt::format_to(it, "  {:>22}", "(one run: none)");
        else
          fmt::format_to(it, "  {:>22}",
                         fmt::format("{:.1f}%; {:.1f}->{:.1f}%", 100 * rec[t], 100 * bef[t], 100 * aft[t]));
      }
      out += '\n';
    };
    for (const auto& h : v.held_out) row(h.terrain, h.learned_recall, h.known_accuracy_before, h.known_accuracy_after);
    row("mean", v.mean_learned_recall, v.mean_known_accuracy_before, v.mean_known_accuracy_after);
    fmt::format_to(it, "{:<14}", "(rest of run)");
    for (const double r : v.mean_learned_recall_same_run)
      fmt::format_to(it, "  {:>22}", fmt::format("{:.1f}%", 100 * r));
    fmt::format_to(it, "  <- recall on the learning run after the learned seconds (not a test: the same run)\n");
  }
  fmt::format_to(it,
                 "\nAUROC: the chance that a window of the never-seen class scores as less known than a window of a "
                 "known class's held-out run (0.5: no better than chance). FA: known windows flagged unknown (the "
                 "calibration holds when FA is about alpha). flagged: the never-seen class's windows flagged.\n"
                 "time: {:.1f} s\n",
                 s.seconds);
  return out;
}

void WriteOpenSetReport(const fs::path& path, const OpenSetStudy& s) {
  eval::WriteTextFile(path, eval::ReportHead(fmt::format("Underfoot open set: {}", s.recipe_name)) + OpenSetHtml(s) +
                                "</body></html>\n");
}

std::string OpenSetHtml(const OpenSetStudy& s) {
  using eval::HtmlEscape;
  std::string h;
  auto it = std::back_inserter(h);
  fmt::format_to(it,
                 "<p>Recipe <b>{}</b> on {}; model {}. Each class in turn is ground the model never saw: its runs are "
                 "left out of training; the known classes' runs are cross-validated in {} folds grouped by run. The "
                 "unknown score (docs/open_set.md) is calibrated on training runs only and smoothed over {} "
                 "windows.</p>\n",
                 HtmlEscape(s.recipe_name), HtmlEscape(s.data_dir), HtmlEscape(s.model), s.folds, s.smoothing_windows);
  for (const auto& v : s.views) {
    if (v.streams.empty())
      fmt::format_to(it, "<h3>{}</h3>\n", HtmlEscape(v.name));
    else
      fmt::format_to(it, "<h3>{} view ({})</h3>\n", HtmlEscape(v.name),
                     HtmlEscape(fmt::format("{}", fmt::join(v.streams, " + "))));
    if (!v.skipped.empty()) {
      fmt::format_to(it, "<p>Not studied: {}.</p>\n", HtmlEscape(v.skipped));
      continue;
    }
    std::vector<eval::LineSeries> series;
    for (std::size_t i = 0; i < v.held_out.size(); ++i) {
      eval::LineSeries line;
      line.name = fmt::format("{} never seen (AUROC {:.2f})", v.held_out[i].terrain, v.held_out[i].auroc);
      for (const auto& [fpr, tpr] : v.held_out[i].roc) {
        line.x.push_back(fpr);
        line.y.push_back(tpr);
      }
      line.colour = static_cast<int>(i);
      series.push_back(std::move(line));
    }
    eval::LineSeries chance;
    chance.name = "chance";
    chance.x = {0.0, 1.0};
    chance.y = {0.0, 1.0};
    chance.dashed = true;
    chance.colour = 7;
    series.push_back(std::move(chance));
    h += eval::LineChart(fmt::format("ROC of the unknown score, {} view (mean AUROC {:.3f})", v.name, v.mean_auroc),
                         "known windows flagged (false-alarm rate)", "never-seen windows flagged", series, 0.0, 1.0);
    fmt::format_to(it, "<table><tr><th>never seen</th><th>AUROC</th>");
    for (const double a : s.alphas)
      fmt::format_to(it, "<th>false alarms at {:g} %</th><th>flagged at {:g} %</th>", 100 * a, 100 * a);
    fmt::format_to(it, "<th>known accuracy</th><th>runs known / never seen</th></tr>\n");
    for (const auto& r : v.held_out) {
      fmt::format_to(it, "<tr><td>{}</td><td>{:.3f}</td>", HtmlEscape(r.terrain), r.auroc);
      for (std::size_t a = 0; a < s.alphas.size(); ++a)
        fmt::format_to(it, "<td>{:.1f} %</td><td>{:.1f} %</td>", 100 * r.false_alarm[a], 100 * r.flagged[a]);
      fmt::format_to(it, "<td>{:.1f} %</td><td>{} / {}</td></tr>\n", 100 * r.known_accuracy, r.known_runs,
                     r.unknown_runs);
    }
    fmt::format_to(it, "</table>\n");
    if (const auto note = SmallestPNote(s, v); !note.empty()) fmt::format_to(it, "<p>{}</p>\n", HtmlEscape(note));
    if (s.learn_s.empty()) continue;
    fmt::format_to(it,
                   "<p>Learning the never-seen terrain from T seconds of one of its runs (up to 3 runs in turn, every "
                   "fold): the recall on its other runs, and the known held-out windows classified right before and "
                   "after.</p>\n<table><tr><th>learned</th>");
    for (const double t : s.learn_s) fmt::format_to(it, "<th>T = {:g} s: recall</th><th>known before / after</th>", t);
    fmt::format_to(it, "</tr>\n");
    const auto row = [&](const std::string& name, const std::vector<double>& rec, const std::vector<double>& bef,
                         const std::vector<double>& aft) {
      fmt::format_to(it, "<tr><td>{}</td>", HtmlEscape(name));
      for (std::size_t t = 0; t < s.learn_s.size(); ++t) {
        if (std::isnan(rec[t]))
          fmt::format_to(it, "<td>-</td><td>one run: none</td>");
        else
          fmt::format_to(it, "<td>{:.1f} %</td><td>{:.1f} % / {:.1f} %</td>", 100 * rec[t], 100 * bef[t], 100 * aft[t]);
      }
      fmt::format_to(it, "</tr>\n");
    };
    for (const auto& r : v.held_out) row(r.terrain, r.learned_recall, r.known_accuracy_before, r.known_accuracy_after);
    row("mean", v.mean_learned_recall, v.mean_known_accuracy_before, v.mean_known_accuracy_after);
    fmt::format_to(it, "</table>\n");
  }
  return h;
}

}  // namespace underfoot::pipelines
