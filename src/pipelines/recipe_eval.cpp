#include "underfoot/pipelines/recipe_eval.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <numeric>
#include <set>

#include "underfoot/eval/folds.hpp"
#include "underfoot/eval/metrics_json.hpp"
#include "underfoot/eval/parallel.hpp"
#include "underfoot/io/crc32.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {
namespace fs = std::filesystem;
using models::train::Classifier;

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

models::train::ModelSpec RecipeModelSpec(const Recipe& recipe, const RecipeEvalOptions& o, std::uint64_t seed_offset) {
  models::train::ModelSpec spec = recipe.model;
  if (o.model_type) {
    const auto named = models::train::DefaultModelSpec(*o.model_type);
    if (!named) {
      throw std::invalid_argument(
          fmt::format("--model {}: not one of {}", *o.model_type, fmt::join(models::train::kClassifierKinds, ", ")));
    }
    spec = *named;
  }
  if (auto* rf = std::get_if<models::train::RandomForestParams>(&spec)) {
    if (o.quick) rf->num_trees = std::min<std::size_t>(rf->num_trees, 20);
    rf->seed += seed_offset;
    rf->threads = std::max<std::size_t>(o.threads, 1);
  }
  if (auto* svm = std::get_if<models::train::SvmParams>(&spec)) svm->seed += seed_offset;
  if (auto* mlp = std::get_if<models::train::MlpParams>(&spec)) {
    if (o.quick) mlp->epochs = std::min<std::size_t>(mlp->epochs, 50);
    mlp->seed += seed_offset;
  }
  if (auto* tree = std::get_if<models::train::DecisionTreeParams>(&spec)) tree->seed += seed_offset;
  if (auto* xgb = std::get_if<models::train::XgboostParams>(&spec)) {
    if (o.quick) xgb->num_rounds = std::min<std::size_t>(xgb->num_rounds, 20);
    xgb->seed += seed_offset;
  }
  return spec;
}

std::string DescribeModelSpec(const models::train::ModelSpec& spec) {
  if (const auto* rf = std::get_if<models::train::RandomForestParams>(&spec)) {
    return fmt::format("random forest, {} trees, max_features {}, min_samples_leaf {}", rf->num_trees,
                       rf->max_features == 0 ? std::string("sqrt") : std::to_string(rf->max_features),
                       rf->min_samples_leaf);
  }
  if (const auto* nb = std::get_if<models::train::GaussianNbParams>(&spec)) {
    return fmt::format("Gaussian naive Bayes, var_smoothing {:g}", nb->var_smoothing);
  }
  if (const auto* svm = std::get_if<models::train::SvmParams>(&spec)) {
    return fmt::format("RBF SVM (libsvm), C {:g}, gamma {}{}{}", svm->C,
                       svm->gamma > 0.0 ? fmt::format("{:g}", svm->gamma) : std::string("scale"),
                       svm->standardize ? ", standardised" : "", svm->probability ? ", Platt probabilities" : "");
  }
  if (const auto* mlp = std::get_if<models::train::MlpParams>(&spec)) {
    return fmt::format("MLP, hidden [{}], ReLU, dropout {:g}, Adam lr {:g}, alpha {:g}, batch {}, {} epochs{}",
                       fmt::join(mlp->hidden, ", "), mlp->dropout, mlp->learning_rate, mlp->alpha, mlp->batch_size,
                       mlp->epochs, mlp->standardize ? ", standardised" : "");
  }
  if (const auto* lr = std::get_if<models::train::LogisticRegressionParams>(&spec)) {
    return fmt::format("multinomial logistic regression (L-BFGS), C {:g}{}", lr->C,
                       lr->standardize ? ", standardised" : "");
  }
  if (const auto* dt = std::get_if<models::train::DecisionTreeParams>(&spec)) {
    return fmt::format("decision tree (CART), max_depth {}, min_samples_leaf {}",
                       dt->max_depth == 0 ? std::string("unlimited") : std::to_string(dt->max_depth),
                       dt->min_samples_leaf);
  }
  if (const auto* xgb = std::get_if<models::train::XgboostParams>(&spec)) {
    return fmt::format("xgboost (libxgboost), {} rounds, max_depth {}, eta {:g}, subsample {:g}, colsample {:g}",
                       xgb->num_rounds, xgb->max_depth, xgb->eta, xgb->subsample, xgb->colsample);
  }
  if (const auto* vote = std::get_if<models::train::KnnVoteParams>(&spec)) {
    return fmt::format("kNN vote (one kNN per {}, fused as the foot-force method), k = {}{}{}{}",
                       vote->vote_by == "given" ? std::string("given group") : vote->vote_by, vote->k,
                       vote->standardize ? ", standardised" : "", vote->precision == "float" ? ", float32" : "",
                       vote->references == "class_means" ? ", against class means" : "");
  }
  const auto& k = std::get<models::train::KnnParams>(spec);
  return fmt::format("kNN, k = {}{}{}{}", k.k, k.standardize ? ", standardised" : "",
                     k.precision == "float" ? ", float32" : "",
                     k.references == "class_means" ? ", against class means" : "");
}

std::string DescribeSmoothing(const SmoothingSpec& s) {
  switch (s.type) {
    case SmoothingSpec::Type::kNone:
      return "none";
    case SmoothingSpec::Type::kEma:
      return fmt::format("exponential moving average, alpha {:g}", s.alpha);
    case SmoothingSpec::Type::kHmm:
      return fmt::format("HMM forward filter, switch probability {:g} per window", s.switch_probability);
  }
  return "";
}

namespace {

std::int32_t Argmax(std::span<const double> p) {
  return static_cast<std::int32_t>(std::max_element(p.begin(), p.end()) - p.begin());
}

struct ViewData {
  std::vector<std::size_t> rows;         // window rows of the view
  std::vector<std::size_t> columns;      // feature columns of the view
  std::vector<std::uint32_t> runs;       // runs of the view
  std::vector<std::size_t> vote_groups;  // a knn_vote's groups of the columns (FeaturePlan::VoteGroups)
};

// The model spec of one fit of view v: RecipeModelSpec, a knn_vote given the view's groups.
models::train::ModelSpec ViewModelSpec(const Recipe& recipe, const RecipeEvalOptions& o, std::uint64_t seed_offset,
                                       const ViewData& v) {
  models::train::ModelSpec spec = RecipeModelSpec(recipe, o, seed_offset);
  if (auto* vote = std::get_if<models::train::KnnVoteParams>(&spec); vote != nullptr && vote->vote_by != "given")
    vote->groups = v.vote_groups;
  return spec;
}

/// Row-major copy of rows x columns.
std::vector<double> Gather(const WindowSet& ws, const std::vector<std::size_t>& rows,
                           const std::vector<std::size_t>& cols) {
  std::vector<double> x(rows.size() * cols.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double* src = ws.features.data() + rows[i] * ws.num_features;
    double* dst = x.data() + i * cols.size();
    for (std::size_t j = 0; j < cols.size(); ++j) dst[j] = src[cols[j]];
  }
  return x;
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}
double SampleSd(const std::vector<double>& v) {
  if (v.size() < 2) return 0.0;
  const double m = Mean(v);
  double s = 0;
  for (const double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / static_cast<double>(v.size() - 1));
}

/// Cross-validates one protocol of one view; fills `r` and the per-row folds of repetition 0.
void CrossValidate(const Recipe& recipe, const RecipeEvalOptions& o, const WindowSet& ws, const ViewData& v,
                   bool by_run, ProtocolResult& r, std::vector<std::size_t>& folds_rep0,
                   std::vector<double>* importances, const std::string& stage) {
  const std::size_t C = recipe.classes.size(), K = recipe.evaluation.folds;
  const std::size_t reps = o.quick ? 1 : recipe.evaluation.repetitions;
  r.confusion = eval::ConfusionMatrix(C);
  r.smoothed_confusion = eval::ConfusionMatrix(C);
  const std::size_t D = v.columns.size();
  const std::size_t total_fits = reps * K;
  std::size_t fits_done = 0;
  std::vector<std::size_t> run_windows(v.runs.empty() ? 0 : v.runs.back() + 1, 0);  // v.runs is sorted
  for (const std::size_t row : v.rows) ++run_windows[ws.run[row]];
  std::set<std::uint32_t> leaked;
  r.run_windows.assign(v.runs.size(), 0);
  r.run_correct.assign(v.runs.size(), 0);
  r.run_correct_smoothed.assign(v.runs.size(), 0);
  for (std::size_t rep = 0; rep < reps; ++rep) {
    const std::uint64_t seed = recipe.evaluation.seed + rep;
    // Fold of each view row, through its group (partition or run).
    std::vector<std::size_t> row_fold(v.rows.size());
    // Index of a row's run within the view (v.runs is sorted).
    const auto run_index = [&](std::size_t row) {
      return static_cast<std::size_t>(std::lower_bound(v.runs.begin(), v.runs.end(), ws.run[row]) - v.runs.begin());
    };
    if (by_run) {
      std::vector<std::int32_t> labels(v.runs.size(), 0);  // a run without windows: any class, no rows
      std::vector<std::size_t> sizes;
      for (const auto run : v.runs) sizes.push_back(run_windows[run]);
      // A run's class: that of most of its windows (all of them, unless labels are per sample).
      std::vector<std::size_t> votes(v.runs.size() * C, 0);
      for (const std::size_t row : v.rows) ++votes[run_index(row) * C + static_cast<std::size_t>(ws.label[row])];
      for (std::size_t i = 0; i < v.runs.size(); ++i) {
        const auto first = votes.begin() + static_cast<std::ptrdiff_t>(i * C);
        labels[i] = static_cast<std::int32_t>(std::max_element(first, first + static_cast<std::ptrdiff_t>(C)) - first);
      }
      for (std::size_t c = 0; c < C; ++c) {
        const auto n = std::count(labels.begin(), labels.end(), static_cast<std::int32_t>(c));
        if (n < 2) {
          throw DataError(
              fmt::format("{}: protocol (b) needs at least 2 runs of every class, {} has {}; remove \"b\" from "
                          "evaluation.protocols in {}",
                          stage, recipe.classes[c], n, recipe.source.string()));
        }
      }
      const auto run_fold = eval::BalancedGroupFolds(labels, sizes, K, seed);
      for (std::size_t i = 0; i < v.rows.size(); ++i) row_fold[i] = run_fold[run_index(v.rows[i])];
    } else {
      // Partitions of the view's runs, in id order.
      std::vector<std::uint32_t> parts;
      for (const std::size_t row : v.rows) {
        if (parts.empty() || parts.back() != ws.partition[row]) parts.push_back(ws.partition[row]);
      }
      std::vector<std::int32_t> labels;
      for (const auto p : parts) labels.push_back(ws.partition_label[p]);
      const auto part_fold = eval::StratifiedGroupFolds(labels, K, seed);
      for (std::size_t i = 0; i < v.rows.size(); ++i) {
        const auto it = std::lower_bound(parts.begin(), parts.end(), ws.partition[v.rows[i]]);
        row_fold[i] = part_fold[static_cast<std::size_t>(it - parts.begin())];
      }
    }
    if (rep == 0) folds_rep0 = row_fold;

    std::vector<double> proba(v.rows.size() * C, 0.0);
    // Each test window's label as its classifier gives it (a knn_vote's fusion rule can differ
    // from the argmax of its probabilities; every other kind's label is that argmax).
    std::vector<std::int32_t> labels(v.rows.size(), 0);
    std::size_t correct = 0, correct_s = 0, scored = 0;
    for (std::size_t k = 0; k < K; ++k) {
      std::vector<std::size_t> train_rows, test_idx;
      std::set<std::uint32_t> train_runs;
      for (std::size_t i = 0; i < v.rows.size(); ++i) {
        if (row_fold[i] == k) {
          test_idx.push_back(i);
        } else {
          train_rows.push_back(v.rows[i]);
          train_runs.insert(ws.run[v.rows[i]]);
        }
      }
      for (const std::size_t i : test_idx) {
        if (train_runs.count(ws.run[v.rows[i]]) != 0) leaked.insert(ws.run[v.rows[i]]);
      }
      if (test_idx.empty()) {  // more folds than groups of some class: nothing to test in this one
        ++fits_done;
        if (o.progress) o.progress(stage, fits_done, total_fits);
        continue;
      }
      const auto x = Gather(ws, train_rows, v.columns);
      std::vector<std::int32_t> y;
      for (const auto row : train_rows) y.push_back(ws.label[row]);
      auto model = models::train::MakeClassifier(ViewModelSpec(recipe, o, rep * 1000 + k, v));
      const auto t0 = std::chrono::steady_clock::now();
      model->Fit(x, train_rows.size(), D, y, C);
      r.fit_seconds += Seconds(t0);
      if (importances != nullptr && rep == 0) {
        const auto imp = model->FeatureImportances();
        if (!imp.empty()) {
          importances->resize(D, 0.0);
          for (std::size_t j = 0; j < D; ++j) (*importances)[j] += imp[j] / static_cast<double>(K);
        }
      }
      std::vector<double> q(D);
      for (const std::size_t i : test_idx) {
        const double* src = ws.features.data() + v.rows[i] * ws.num_features;
        for (std::size_t j = 0; j < D; ++j) q[j] = src[v.columns[j]];
        labels[i] = model->PredictProba(q, std::span<double>(proba.data() + i * C, C));
      }
      // Smoothing over consecutive test windows of one run (reset when they are further apart
      // than one partition: a jump over training data in (a)). Priors from the training labels.
      std::vector<double> priors(C, 0.0);
      for (const auto l : y) priors[static_cast<std::size_t>(l)] += 1.0 / static_cast<double>(y.size());
      RecipeSmoother smoother(recipe.smoothing, priors);
      std::vector<double> s(C);
      std::size_t prev = SIZE_MAX;
      for (const std::size_t i : test_idx) {
        const std::size_t row = v.rows[i];
        if (prev == SIZE_MAX || ws.run[prev] != ws.run[row] ||
            ws.start[row] > ws.start[prev] + recipe.partition_samples) {
          smoother.Reset();
        }
        prev = row;
        const std::span<const double> p(proba.data() + i * C, C);
        smoother.Step(p, s);
        const std::int32_t truth = ws.label[row];
        const std::int32_t raw = labels[i], sm = Argmax(s);
        r.confusion.Add(truth, raw);
        r.smoothed_confusion.Add(truth, sm);
        correct += raw == truth ? 1 : 0;
        correct_s += sm == truth ? 1 : 0;
        ++scored;
        const std::size_t ri = run_index(row);
        ++r.run_windows[ri];
        r.run_correct[ri] += raw == truth ? 1 : 0;
        r.run_correct_smoothed[ri] += sm == truth ? 1 : 0;
      }
      ++fits_done;
      if (o.progress) o.progress(stage, fits_done, total_fits);
    }
    r.accuracy_per_rep.push_back(scored == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(scored));
    r.smoothed_per_rep.push_back(scored == 0 ? 0.0 : static_cast<double>(correct_s) / static_cast<double>(scored));
  }
  r.accuracy = Mean(r.accuracy_per_rep);
  r.accuracy_sd = SampleSd(r.accuracy_per_rep);
  r.smoothed_accuracy = Mean(r.smoothed_per_rep);
  r.smoothed_sd = SampleSd(r.smoothed_per_rep);
  r.runs_in_train_and_test = leaked.size();
}

}  // namespace

namespace {

void ExportWindowsCsv(const fs::path& path, const Recipe& recipe, const FeaturePlan& plan, const WindowSet& ws,
                      const std::vector<ExtractedRun>& runs, const std::vector<ViewData>& views,
                      const std::vector<std::vector<std::size_t>>& folds_a,
                      const std::vector<std::vector<std::size_t>>& folds_b) {
  // Atomic (a failed or interrupted export leaves the old file or none), every write checked.
  io::AtomicOutputFile file(path);
  std::ostream& out = file.stream();
  // Per view, the fold of each window row (-1 outside the view).
  std::vector<std::vector<long>> fa(2, std::vector<long>(ws.rows(), -1)), fb(2, std::vector<long>(ws.rows(), -1));
  for (std::size_t v = 0; v < views.size() && v < 2; ++v) {
    for (std::size_t i = 0; i < views[v].rows.size(); ++i) {
      if (!folds_a[v].empty()) fa[v][views[v].rows[i]] = static_cast<long>(folds_a[v][i]);
      if (!folds_b[v].empty()) fb[v][views[v].rows[i]] = static_cast<long>(folds_b[v][i]);
    }
  }
  std::string line =
      "run,label,partition,start_s,end_s,all_streams,fold_a_full,fold_b_full,fold_a_required,fold_b_required";
  for (const auto& n : plan.names()) line += "," + io::CsvField(n);
  out << line << '\n';
  const std::uint32_t all = recipe.AllStreams();
  for (std::size_t w = 0; w < ws.rows(); ++w) {
    const auto& run = runs[ws.run[w]];
    line = fmt::format("{},{},{},{:.17g},{:.17g},{},{},{},{},{}", io::CsvField(run.info.name),
                       io::CsvField(recipe.classes[static_cast<std::size_t>(ws.label[w])]), ws.partition[w],
                       run.Time(ws.start[w]), run.Time(ws.start[w] + ws.length[w] - 1),
                       run.summary.streams_present == all ? 1 : 0, fa[0][w], fb[0][w], fa[1][w], fb[1][w]);
    for (const double v : ws.Row(w)) {
      line += ',';
      if (!std::isnan(v)) line += fmt::format("{:.17g}", v);
    }
    out << line << '\n';
  }
  file.Commit();
}

/// Protocol (c): the model trained on every window of the view, streamed over the mixed run.
MixedResult RunMixed(const Recipe& recipe, const fs::path& data_dir, const RecipeEvalOptions& o,
                     const FeaturePlan& plan, const WindowSet& ws, const std::vector<ViewData>& views,
                     const std::vector<ViewResult>& results) {
  MixedResult m;
  const auto& spec = recipe.evaluation.mixed;
  const RunInfo info = FindRun(recipe, data_dir, spec.folder, spec.run);
  const RunSignals run = LoadRun(recipe, info, &spec.label_column);
  m.run = info.name;
  // The view whose features this run has: full if it has every stream, else the required view.
  std::size_t view = SIZE_MAX;
  for (std::size_t v = 0; v < results.size(); ++v) {
    const std::uint32_t need = results[v].name == "full" ? recipe.AllStreams() : recipe.RequiredStreams();
    if ((run.streams_present & need) == need) {
      view = v;
      break;
    }
  }
  if (view == SIZE_MAX) {
    m.note = fmt::format("run {} lacks an optional stream and missing_streams = \"skip\": not evaluated", info.name);
    return m;
  }
  m.view = results[view].name;
  const ViewData& vd = views[view];
  const std::size_t C = recipe.classes.size(), D = vd.columns.size();
  const auto x = Gather(ws, vd.rows, vd.columns);
  std::vector<std::int32_t> y;
  for (const auto row : vd.rows) y.push_back(ws.label[row]);
  auto model = models::train::MakeClassifier(ViewModelSpec(recipe, o, 777, vd));
  if (o.progress) o.progress("(c) train on all runs", 0, 1);
  model->Fit(x, vd.rows.size(), D, y, C);
  if (o.progress) o.progress("(c) train on all runs", 1, 1);
  std::vector<double> priors(C, 0.0);
  for (const auto l : y) priors[static_cast<std::size_t>(l)] += 1.0 / static_cast<double>(y.size());
  RecipeSmoother smoother(recipe.smoothing, priors);

  WindowStreamer streamer(recipe, plan, run.streams_present);
  std::vector<double> sample(recipe.channel_names.size(), 0.0), feats(plan.size()), q(D), p(C), s(C);
  for (std::size_t k = 0; k < run.length; ++k) {
    for (std::size_t c = 0; c < sample.size(); ++c) sample[c] = run.channels[c].empty() ? 0.0 : run.channels[c][k];
    if (!streamer.Step(sample, run.valid[k] != 0, feats)) continue;
    for (std::size_t j = 0; j < D; ++j) q[j] = feats[vd.columns[j]];
    const std::int32_t raw = model->PredictProba(q, p);
    smoother.Step(p, s);
    m.time_s.push_back(run.Time(k));
    m.truth.push_back(run.labels[k]);
    m.raw.push_back(raw);
    m.smoothed.push_back(Argmax(s));
  }
  std::size_t cr = 0, cs = 0;
  for (std::size_t i = 0; i < m.truth.size(); ++i) {
    if (m.truth[i] < 0) continue;
    ++m.labelled;
    cr += m.raw[i] == m.truth[i] ? 1 : 0;
    cs += m.smoothed[i] == m.truth[i] ? 1 : 0;
  }
  m.accuracy_raw = m.labelled == 0 ? 0.0 : static_cast<double>(cr) / static_cast<double>(m.labelled);
  m.accuracy_smoothed = m.labelled == 0 ? 0.0 : static_cast<double>(cs) / static_cast<double>(m.labelled);
  // Terrain changes: the first labelled clock sample whose label differs from the previous label.
  std::int32_t last = -1;
  std::vector<std::pair<std::size_t, std::int32_t>> changes;
  for (std::size_t k = 0; k < run.length; ++k) {
    const std::int32_t l = run.labels[k];
    if (l < 0) continue;
    if (last >= 0 && l != last) changes.emplace_back(k, l);
    last = l;
  }
  std::vector<double> found;
  for (std::size_t c = 0; c < changes.size(); ++c) {
    const double t = run.Time(changes[c].first);
    const double until = c + 1 < changes.size() ? run.Time(changes[c + 1].first) : INFINITY;
    double delay = -1.0;
    for (std::size_t i = 0; i < m.time_s.size(); ++i) {
      if (m.time_s[i] < t) continue;
      if (m.time_s[i] >= until) break;
      if (m.smoothed[i] == changes[c].second) {
        delay = m.time_s[i] - t;
        break;
      }
    }
    m.change_time_s.push_back(t);
    m.delay_s.push_back(delay);
    if (delay >= 0) {
      found.push_back(delay);
    } else {
      ++m.undetected;
    }
  }
  if (!found.empty()) {
    std::sort(found.begin(), found.end());
    const std::size_t h = found.size() / 2;
    m.median_delay_s = found.size() % 2 == 1 ? found[h] : (found[h - 1] + found[h]) / 2;
  }
  m.done = true;
  m.note = fmt::format("model trained on every window of the {} view ({} windows); {} windows streamed", m.view,
                       vd.rows.size(), m.time_s.size());
  return m;
}

}  // namespace

namespace {

/// The key DiscoverRuns sorts by: class index, then run id.
bool RunBefore(const RunInfo& a, const RunInfo& b) { return a.label != b.label ? a.label < b.label : a.id < b.id; }

/// Refuses parts that cannot be merged into EvaluateRecipe's numbers (see EvaluateExtracted).
void CheckExtracted(const Recipe& recipe, const FeaturePlan& plan, const std::vector<ExtractedRun>& runs) {
  if (runs.empty())
    throw std::invalid_argument(fmt::format("{}: no extracted runs to evaluate", recipe.source.string()));
  const std::uint32_t fingerprint = ExtractionFingerprint(recipe);
  const auto C = static_cast<std::int32_t>(recipe.classes.size());
  for (std::size_t i = 0; i < runs.size(); ++i) {
    const ExtractedRun& r = runs[i];
    const WindowSet& w = r.windows;
    const auto bad = [&](const std::string& what) {
      return std::invalid_argument(fmt::format("extracted run {} (#{} of {}): {}", r.info.name, i, runs.size(), what));
    };
    if (r.fingerprint != fingerprint) {
      throw bad(
          fmt::format("extracted with other extraction settings than {} (fingerprint {:08x}, the recipe gives {:08x}); "
                      "extract it again with this recipe",
                      recipe.source.string(), r.fingerprint, fingerprint));
    }
    if (i > 0 && !RunBefore(runs[i - 1].info, r.info)) {
      throw bad(RunBefore(r.info, runs[i - 1].info)
                    ? fmt::format("comes after {}; give the runs in the order of DiscoverRuns (class, then id)",
                                  runs[i - 1].info.name)
                    : fmt::format("repeats {}", runs[i - 1].info.name));
    }
    if (r.info.files.size() != recipe.streams.size() || r.summary.measured_rate_hz.size() != recipe.streams.size() ||
        r.summary.streams_present != r.info.StreamsPresent() || r.summary.name != r.info.name ||
        r.summary.label != r.info.label || r.info.label < -1 || r.info.label >= C || !(r.rate_hz > 0.0)) {
      throw bad(fmt::format("its run description does not fit the recipe's {} streams and {} classes",
                            recipe.streams.size(), C));
    }
    if (w.num_features != plan.size() || w.features.size() != w.rows() * w.num_features || w.run.size() != w.rows() ||
        w.partition.size() != w.rows() || w.start.size() != w.rows() || w.length.size() != w.rows() ||
        r.summary.windows != w.rows()) {
      throw bad(fmt::format("inconsistent windows ({} rows of {} features; the recipe has {} features)", w.rows(),
                            w.num_features, plan.size()));
    }
    for (std::size_t row = 0; row < w.rows(); ++row) {
      if (w.run[row] != 0 || w.partition[row] >= w.partition_label.size() || w.label[row] < 0 || w.label[row] >= C ||
          w.length[row] < 2 || w.length[row] > recipe.window_samples || w.start[row] + w.length[row] > r.length) {
        throw bad(fmt::format("window {} is out of range (run, partition, class, start or length)", row));
      }
    }
    for (const auto l : w.partition_label) {
      if (l < 0 || l >= C) throw bad(fmt::format("a partition's class {} is out of range", l));
    }
  }
}

}  // namespace

std::uint32_t ExtractionFingerprint(const Recipe& recipe) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it, "label {} {}\nclasses {}\n", static_cast<int>(recipe.label), recipe.label_column,
                 fmt::join(recipe.classes, "|"));
  for (const auto& st : recipe.streams) {
    fmt::format_to(it, "stream {} {} {} [{}] {} {}\n", st.name, st.file_pattern, st.time_column,
                   fmt::join(st.channels, "|"),
                   st.rate_hz ? fmt::format("{:.17g}", *st.rate_hz) : std::string("measure"), st.required ? 1 : 0);
    // Added only when not the default, so that recipes written before these keys keep their fingerprint.
    if (st.time_unit != "s") fmt::format_to(it, "time_unit {}\n", st.time_unit);
    if (st.trailing_delimiter) fmt::format_to(it, "trailing_delimiter\n");
    if (st.delimiter != ',') fmt::format_to(it, "delimiter {:d}\n", static_cast<int>(st.delimiter));
    if (!st.columns.empty()) fmt::format_to(it, "columns [{}]\n", fmt::join(st.columns, "|"));
    if (st.skip_missing_rows) fmt::format_to(it, "missing skip_row\n");
  }
  fmt::format_to(it, "clock {:.17g} {}\n", recipe.clock_rate_hz, static_cast<int>(recipe.clock_method));
  for (const auto& d : recipe.derived) fmt::format_to(it, "derived {} = {}\n", d.name, d.text);
  fmt::format_to(it, "windows {:.17g} {} {} {}\n", recipe.window_s, recipe.window_samples, recipe.hop_samples,
                 recipe.partition_samples);
  // Added only for strides and contacts, so that recipes of fixed windows keep their fingerprint.
  if (const auto& g = recipe.segments; !g.windows()) {
    const auto& st = g.config.strides;
    const auto& ct = g.config.contacts;
    fmt::format_to(it, "segments {} {} {:.17g} {:.17g} {} {} {} {:.17g} {:.17g} {:.17g} {} {} {}\n",
                   static_cast<int>(g.config.type), g.key, st.on_threshold, st.off_threshold, st.min_stride_samples,
                   st.max_stride_samples, st.warmup_strides, st.steady_tolerance, ct.on_threshold, ct.off_threshold,
                   ct.min_contact_samples, ct.max_contact_samples, ct.margin_samples);
  }
  for (const auto& b : recipe.features) {
    fmt::format_to(it, "features {} [{}] [", static_cast<int>(b.kind), fmt::join(b.channels, ","));
    for (const auto st : b.stats) fmt::format_to(it, "{},", static_cast<int>(st));
    fmt::format_to(it, "] [");
    for (const auto& [lo, hi] : b.bands_hz) fmt::format_to(it, "{:.17g}:{:.17g},", lo, hi);
    fmt::format_to(it, "] {} {} {} [", b.nfft, b.log ? 1 : 0, b.hann ? 1 : 0);
    for (const auto& [a, c] : b.pairs) fmt::format_to(it, "{}:{},", a, c);
    fmt::format_to(it, "]\n");
    // Added only for curve blocks, so that other recipes keep their fingerprint.
    if (b.kind == FeatureBlock::Kind::kCurves) {
      fmt::format_to(it, "curves [");
      for (const auto d : b.curves) fmt::format_to(it, "{},", static_cast<int>(d));
      fmt::format_to(it, "] {} {}\n", b.curve_window, b.curve_points);
    }
  }
  return io::Crc32(s);
}

ExtractedRun ExtractRun(const Recipe& recipe, const RunInfo& run) {
  return ExtractRun(recipe, FeaturePlan(recipe), run);
}

namespace {

/// The windows of an evaluation, all runs together, hold at most kMaxWindowFeatureValues features.
[[noreturn]] void TooManyWindowValues(const Recipe& recipe, const std::string& run, std::size_t values) {
  throw DataError(fmt::format(
      "run {}: the windows of the runs up to this one hold {} feature values, more than the {} an evaluation "
      "may hold (windows.hop_s = {} s and the [[features]] of {}; docs/recipes.md, Bounds)",
      run, values, kMaxWindowFeatureValues, recipe.hop_s, recipe.source.string()));
}

}  // namespace

ExtractedRun ExtractRun(const Recipe& recipe, const FeaturePlan& plan, const RunInfo& run) {
  ExtractedRun out;
  auto t0 = std::chrono::steady_clock::now();
  const std::string* label_column = recipe.label == LabelSource::kColumn ? &recipe.label_column : nullptr;
  const RunSignals signals = LoadRun(recipe, run, label_column);
  out.read_s = Seconds(t0);
  t0 = std::chrono::steady_clock::now();
  out.windows = ExtractRunWindows(recipe, plan, signals);
  out.features_s = Seconds(t0);
  out.info = signals.info;
  out.t0 = signals.t0;
  out.rate_hz = signals.rate_hz;
  out.length = signals.length;
  out.fingerprint = ExtractionFingerprint(recipe);
  RunSummary& s = out.summary;
  s.name = signals.info.name;
  s.label = signals.info.label;
  s.streams_present = signals.streams_present;
  s.duration_s = static_cast<double>(signals.length - 1) / signals.rate_hz;
  for (const auto& st : signals.streams) {
    s.measured_rate_hz.push_back(st.measured_rate_hz);
    out.gaps += st.gaps;
    out.skipped_rows += st.skipped_rows;
  }
  s.windows = out.windows.rows();
  return out;
}

WindowSet MergeExtracted(const Recipe& recipe, const std::vector<ExtractedRun>& runs) {
  const FeaturePlan plan(recipe);
  CheckExtracted(recipe, plan, runs);
  WindowSet ws;
  ws.num_features = plan.size();
  std::size_t values = 0;
  for (const auto& r : runs) {
    values += r.windows.features.size();
    if (values > kMaxWindowFeatureValues) TooManyWindowValues(recipe, r.info.name, values);
  }
  ws.features.reserve(values);
  for (std::size_t ri = 0; ri < runs.size(); ++ri) AppendWindows(ws, runs[ri].windows, static_cast<std::uint32_t>(ri));
  return ws;
}

RecipeEvaluation EvaluateExtracted(const Recipe& recipe, const fs::path& data_dir, std::vector<ExtractedRun> runs,
                                   const RecipeEvalOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  RecipeEvaluation e;
  e.recipe_name = recipe.name;
  e.segments = SegmentsName(recipe);
  e.recipe_path = recipe.source.string();
  e.data_dir = data_dir.string();
  e.classes = recipe.classes;
  for (const auto& s : recipe.streams) e.stream_names.push_back(s.name);
  e.model = DescribeModelSpec(RecipeModelSpec(recipe, o, 0));
  e.smoothing = DescribeSmoothing(recipe.smoothing);
  e.folds = recipe.evaluation.folds;
  e.repetitions = o.quick ? 1 : recipe.evaluation.repetitions;
  e.quick = o.quick;
  e.reference = recipe.evaluation.reference;

  const FeaturePlan plan(recipe);
  const WindowSet ws = MergeExtracted(recipe, runs);
  e.dropped_invalid = ws.dropped_invalid;
  e.dropped_unlabelled = ws.dropped_unlabelled;
  e.dropped_across = ws.dropped_across;
  e.segmenter = ws.segmenter;
  for (auto& r : runs) {
    r.windows = WindowSet{};  // merged into ws
    e.runs.push_back(r.summary);
    e.gaps += r.gaps;
    e.skipped_rows += r.skipped_rows;
    e.timing.read_s += r.read_s;
    e.timing.features_s += r.features_s;
  }

  // Views: runs with every stream on all features; with fallback, all runs on the required ones.
  std::vector<ViewData> views;
  const std::uint32_t all = recipe.AllStreams(), required = recipe.RequiredStreams();
  const auto add_view = [&](const std::string& name, std::uint32_t need) {
    ViewData v;
    v.columns = plan.Columns(need);
    {
      models::train::ModelSpec spec = RecipeModelSpec(recipe, o, 0);
      plan.ResolveModelSpec(spec, v.columns);  // refuses more groups than a vote takes, before any fit
      if (const auto* vote = std::get_if<models::train::KnnVoteParams>(&spec)) v.vote_groups = vote->groups;
    }
    for (std::size_t ri = 0; ri < runs.size(); ++ri) {
      if ((runs[ri].summary.streams_present & need) == need) v.runs.push_back(static_cast<std::uint32_t>(ri));
    }
    for (std::size_t w = 0; w < ws.rows(); ++w) {
      if ((runs[ws.run[w]].summary.streams_present & need) == need) v.rows.push_back(w);
    }
    if (v.rows.empty()) throw DataError(fmt::format("view {}: no run has the streams it needs", name));
    ViewResult res;
    res.name = name;
    for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
      if ((need >> s) & 1U) res.streams.push_back(recipe.streams[s].name);
    }
    res.runs.assign(v.runs.begin(), v.runs.end());
    res.windows = v.rows.size();
    for (const auto c : v.columns) res.feature_names.push_back(plan.names()[c]);
    e.views.push_back(std::move(res));
    views.push_back(std::move(v));
  };
  add_view("full", all);
  if (recipe.evaluation.missing == MissingStreams::kFallback && required != all) add_view("required", required);

  auto t0 = std::chrono::steady_clock::now();
  std::vector<std::vector<std::size_t>> folds_a(views.size()), folds_b(views.size());
  for (std::size_t v = 0; v < views.size(); ++v) {
    auto& res = e.views[v];
    if (recipe.evaluation.protocol_a) {
      ProtocolResult p;
      p.id.assign(1, 'a');  // not = "a": GCC 12 -Wrestrict false positive (PR 105329)
      p.title = "(a) partitions, stratified";
      CrossValidate(recipe, o, ws, views[v], false, p, folds_a[v],
                    recipe.evaluation.protocol_b ? nullptr : &res.importances, fmt::format("CV {} (a)", res.name));
      res.protocols.push_back(std::move(p));
    }
    if (recipe.evaluation.protocol_b) {
      ProtocolResult p;
      p.id.assign(1, 'b');
      p.title = "(b) grouped by run";
      CrossValidate(recipe, o, ws, views[v], true, p, folds_b[v], &res.importances, fmt::format("CV {} (b)", res.name));
      res.protocols.push_back(std::move(p));
    }
  }
  e.timing.cv_s = Seconds(t0);
  if (o.export_windows) ExportWindowsCsv(*o.export_windows, recipe, plan, ws, runs, views, folds_a, folds_b);

  if (recipe.evaluation.mixed.enabled) {
    t0 = std::chrono::steady_clock::now();
    e.mixed = RunMixed(recipe, data_dir, o, plan, ws, views, e.views);
    e.timing.mixed_s = Seconds(t0);
  }
  e.timing.total_s = Seconds(t_start) + e.timing.read_s + e.timing.features_s;
  return e;
}

std::vector<ExtractedRun> ExtractRuns(
    const Recipe& recipe, const FeaturePlan& plan, const std::vector<RunInfo>& infos, std::size_t threads,
    const std::function<void(const std::string&, std::size_t, std::size_t)>& progress) {
  std::vector<ExtractedRun> runs(infos.size());
  std::atomic<std::size_t> values{0};  // feature values of the runs extracted so far (kMaxWindowFeatureValues)
  eval::ParallelFor(
      infos.size(), std::max<std::size_t>(threads, 1),
      [&](std::size_t i) {
        runs[i] = ExtractRun(recipe, plan, infos[i]);
        const std::size_t so_far = values += runs[i].windows.features.size();
        if (so_far > kMaxWindowFeatureValues) {
          runs[i] = ExtractedRun{};
          TooManyWindowValues(recipe, infos[i].name, so_far);
        }
      },
      [&progress](std::size_t done, std::size_t total) {
        if (progress) progress("read runs and features", done, total);
      });
  return runs;
}

RecipeEvaluation EvaluateRecipe(const Recipe& recipe, const fs::path& data_dir, const RecipeEvalOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  const FeaturePlan plan(recipe);
  std::vector<ExtractedRun> runs = ExtractRuns(recipe, plan, DiscoverRuns(recipe, data_dir), o.threads, o.progress);
  const double extract_s = Seconds(t_start);
  double read_s = 0, features_s = 0;
  for (const auto& r : runs) {
    read_s += r.read_s;
    features_s += r.features_s;
  }
  RecipeEvaluation e = EvaluateExtracted(recipe, data_dir, std::move(runs), o);
  e.timing.read_s = read_s + features_s > 0 ? extract_s * read_s / (read_s + features_s) : 0.0;
  e.timing.features_s = extract_s - e.timing.read_s;
  e.timing.total_s = Seconds(t_start);
  return e;
}

namespace {

nlohmann::json PerClass(const eval::ConfusionMatrix& m, const std::vector<std::string>& classes) {
  nlohmann::json out = nlohmann::json::array();
  for (std::size_t c = 0; c < classes.size(); ++c) {
    out.push_back({{"class", classes[c]},
                   {"precision", m.Precision(c)},
                   {"recall", m.Recall(c)},
                   {"f1", m.F1(c)},
                   {"support", m.Support(c)}});
  }
  return out;
}

nlohmann::json ProtocolJson(const ProtocolResult& p, const std::vector<std::string>& classes) {
  return {{"title", p.title},
          {"accuracy", p.accuracy},
          {"accuracy_sd", p.accuracy_sd},
          {"accuracy_per_repetition", p.accuracy_per_rep},
          {"smoothed_accuracy", p.smoothed_accuracy},
          {"smoothed_accuracy_sd", p.smoothed_sd},
          {"smoothed_accuracy_per_repetition", p.smoothed_per_rep},
          {"macro_f1",
           [&] {
             double s = 0;
             for (const auto& c : PerClass(p.confusion, classes)) s += c["f1"].get<double>();
             return s / static_cast<double>(classes.size());
           }()},
          {"per_class", PerClass(p.confusion, classes)},
          {"per_class_smoothed", PerClass(p.smoothed_confusion, classes)},
          {"confusion", eval::ConfusionJson(p.confusion)},
          {"confusion_smoothed", eval::ConfusionJson(p.smoothed_confusion)},
          {"runs_in_train_and_test", p.runs_in_train_and_test},
          {"run_windows", p.run_windows},
          {"run_correct", p.run_correct},
          {"run_correct_smoothed", p.run_correct_smoothed},
          {"fit_seconds", p.fit_seconds}};
}

}  // namespace

nlohmann::json ToJson(const RecipeEvaluation& e) {
  nlohmann::json j;
  j["recipe"] = {{"name", e.recipe_name}, {"path", e.recipe_path}};
  j["data"] = e.data_dir;
  j["classes"] = e.classes;
  j["model"] = e.model;
  j["smoothing"] = e.smoothing;
  j["reference"] = e.reference;
  j["folds"] = e.folds;
  j["repetitions"] = e.repetitions;
  j["quick"] = e.quick;
  j["windows_dropped_invalid"] = e.dropped_invalid;
  j["windows_dropped_unlabelled"] = e.dropped_unlabelled;
  if (e.segments != "windows") {
    j["segments"] = e.segments;
    j["segments_dropped"] = {{"across_partitions", e.dropped_across},
                             {"warmup", e.segmenter.warmup},
                             {"too_short", e.segmenter.too_short},
                             {"too_long", e.segmenter.too_long},
                             {"truncated", e.segmenter.truncated}};
  }
  j["stream_gaps"] = e.gaps;
  j["stream_rows_skipped"] = e.skipped_rows;
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& r : e.runs) {
    nlohmann::json streams = nlohmann::json::array();
    for (std::size_t s = 0; s < e.stream_names.size(); ++s) {
      if ((r.streams_present >> s) & 1U) streams.push_back(e.stream_names[s]);
    }
    runs.push_back({{"name", r.name},
                    {"class", r.label < 0 ? std::string("(per sample)") : e.classes[static_cast<std::size_t>(r.label)]},
                    {"streams", streams},
                    {"duration_s", r.duration_s},
                    {"measured_rate_hz", r.measured_rate_hz},
                    {"windows", r.windows}});
  }
  j["runs"] = runs;
  nlohmann::json views = nlohmann::json::object();
  for (const auto& v : e.views) {
    nlohmann::json names = nlohmann::json::array();
    for (const auto r : v.runs) names.push_back(e.runs[r].name);
    nlohmann::json protocols = nlohmann::json::object();
    for (const auto& p : v.protocols) protocols[p.id] = ProtocolJson(p, e.classes);
    nlohmann::json imp = nlohmann::json::array();
    for (std::size_t f = 0; f < v.importances.size(); ++f)
      imp.push_back({{"feature", v.feature_names[f]}, {"importance", v.importances[f]}});
    views[v.name] = {{"streams", v.streams},   {"runs", names},
                     {"windows", v.windows},   {"features", v.feature_names.size()},
                     {"protocols", protocols}, {"feature_importances", imp}};
  }
  j["views"] = views;
  const auto& m = e.mixed;
  j["mixed"] = {{"done", m.done},
                {"note", m.note},
                {"run", m.run},
                {"view", m.view},
                {"windows", m.time_s.size()},
                {"labelled_windows", m.labelled},
                {"accuracy_raw", m.accuracy_raw},
                {"accuracy_smoothed", m.accuracy_smoothed},
                {"terrain_changes", m.change_time_s.size()},
                {"change_time_s", m.change_time_s},
                {"delay_s", m.delay_s},
                {"median_delay_s", m.median_delay_s},
                {"undetected_changes", m.undetected}};
  j["timing"] = {{"read_s", e.timing.read_s},
                 {"features_s", e.timing.features_s},
                 {"cv_s", e.timing.cv_s},
                 {"mixed_s", e.timing.mixed_s},
                 {"total_s", e.timing.total_s}};
  return j;
}

std::string FormatRecipeTables(const RecipeEvaluation& e) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it, "Recipe {} on {}\nmodel: {}; smoothing: {}; {} folds x {} repetition{}\n", e.recipe_name,
                 e.data_dir, e.model, e.smoothing, e.folds, e.repetitions, e.repetitions == 1 ? "" : "s");
  if (!e.reference.empty()) fmt::format_to(it, "reference: {}\n", e.reference);
  if (e.skipped_rows > 0)
    fmt::format_to(it, "{} file rows skipped for a missing value (streams.*.missing = \"skip_row\")\n", e.skipped_rows);
  fmt::format_to(
      it, "{} dropped over gaps or invalid values: {}{}{}\n\n", e.segments, e.dropped_invalid,
      e.dropped_unlabelled == 0 ? std::string() : fmt::format(", unlabelled: {}", e.dropped_unlabelled),
      e.segments == "windows"
          ? std::string()
          : fmt::format(
                ", across a partition boundary: {}; by the segmenter: {} warm-up, {} too short, {} too long, {} "
                "without their leading margin",
                e.dropped_across, e.segmenter.warmup, e.segmenter.too_short, e.segmenter.too_long,
                e.segmenter.truncated));
  fmt::format_to(it, "{:<10} {:>5} {:>8} {:>9}  {:<44} {:>9} {:>9} {:>10}\n", "view", "runs", e.segments, "features",
                 "protocol", "accuracy", "smoothed", "leaky runs");
  for (const auto& v : e.views) {
    for (const auto& p : v.protocols) {
      fmt::format_to(it, "{:<10} {:>5} {:>8} {:>9}  {:<44} {:>8.2f}% {:>8.2f}% {:>10}\n", v.name, v.runs.size(),
                     v.windows, v.feature_names.size(), p.title, 100 * p.accuracy, 100 * p.smoothed_accuracy,
                     p.runs_in_train_and_test);
    }
  }
  // The class column as wide as the longest class name; "window by window", "stride by stride".
  std::size_t class_width = 12;
  for (const auto& c : e.classes) class_width = std::max(class_width, c.size());
  const std::string one = e.segments.empty() ? std::string("window") : e.segments.substr(0, e.segments.size() - 1);
  for (const auto& v : e.views) {
    for (const auto& p : v.protocols) {
      fmt::format_to(it, "\n{} view, {} ({} by {}, no smoothing)\n{:<{}} {:>9} {:>9} {:>9} {:>8}\n", v.name, p.title,
                     one, one, "class", class_width, "precision", "recall", "F1", "support");
      for (const auto& c : PerClass(p.confusion, e.classes)) {
        fmt::format_to(it, "{:<{}} {:>8.1f}% {:>8.1f}% {:>8.1f}% {:>8}\n", c["class"].get<std::string>(), class_width,
                       100 * c["precision"].get<double>(), 100 * c["recall"].get<double>(), 100 * c["f1"].get<double>(),
                       c["support"].get<std::size_t>());
      }
    }
  }
  const auto& m = e.mixed;
  if (m.done) {
    fmt::format_to(it,
                   "\n(c) streamed run {} ({} view): accuracy on {} labelled windows {:.1f}% raw, {:.1f}% smoothed; "
                   "{} terrain changes, median delay {:.2f} s, {} never recognised\n",
                   m.run, m.view, m.labelled, 100 * m.accuracy_raw, 100 * m.accuracy_smoothed, m.change_time_s.size(),
                   m.median_delay_s, m.undetected);
  } else if (!m.note.empty()) {
    fmt::format_to(it, "\n(c) {}\n", m.note);
  }
  fmt::format_to(it,
                 "\ntime: read {:.1f} s, features {:.1f} s, cross-validation {:.1f} s, (c) {:.1f} s, total {:.1f} s\n",
                 e.timing.read_s, e.timing.features_s, e.timing.cv_s, e.timing.mixed_s, e.timing.total_s);
  return s;
}

}  // namespace underfoot::pipelines
