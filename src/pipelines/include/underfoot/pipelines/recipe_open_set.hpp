#pragma once
/// The open-set study of a recipe (docs/open_set.md): each class in turn is ground the model has
/// never seen. Its runs are left out of training; the other classes' runs are cross-validated in
/// folds grouped by run, and in each fold a model with its calibrated unknown score (the one
/// `train --recipe` makes, FitUnknownDetector calibrating it on the training runs only) scores the
/// fold's known runs and every run of the held-out class. Reported per view and held-out class:
/// the AUROC of the unknown score, the false-alarm rate on the known runs and the share of the
/// unknown class's windows flagged at each alpha, and the ROC curve.
#include <cstddef>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_features.hpp"

namespace underfoot::pipelines {

struct OpenSetOptions {
  bool quick = false;  ///< at most 20 trees (as evaluate --quick)
  std::size_t threads = 2;
  std::optional<std::string> model_type;
  /// The rates at which false alarms and detections are read off the p-values.
  std::vector<double> alphas = {0.01, 0.05};
  /// Seconds of one run of the never-seen class it then learns from (empty: no learning curve).
  std::vector<double> learn_s = {5.0, 10.0, 30.0};
  /// Runs of the never-seen class each fold learns from in turn (the first ones, in run order).
  std::size_t learning_runs = 3;
  std::function<void(const std::string&, std::size_t, std::size_t)> progress;
};

struct HeldOutResult {
  std::string terrain;
  std::size_t known_runs = 0, unknown_runs = 0;
  /// Windows scored: every known window once (by the fold that holds it out); every window of the
  /// held-out class once per fold (each fold's model scores all of them).
  std::size_t known_windows = 0, unknown_windows = 0;
  double auroc = 0.0;
  std::vector<double> false_alarm, flagged;  ///< per OpenSetOptions::alphas
  double known_accuracy = 0.0;               ///< the known runs' windows classified right
  /// The smallest p-value a window could get, 1 / (calibration windows + 1), largest over the
  /// folds: an alpha below it flags nothing, however unlike the window is.
  double smallest_p_value = 0.0;
  std::vector<std::pair<double, double>> roc;
  /// The learning curve (docs/open_set.md, "Learning a new terrain"): per OpenSetOptions::learn_s,
  /// after the class was learned (LearnClass's AddClassToView) from that many seconds of one of its
  /// runs, the share of its other runs' windows classified as it (mean over the folds and learning
  /// runs), and the known held-out windows classified right before and after (pooled over the same
  /// folds and learning runs). NaN when the class has a single run (nothing to test it on).
  std::vector<double> learned_recall, known_accuracy_before, known_accuracy_after;
  /// The same recall on the rest of the learning run (windows after the learned seconds): not a
  /// test of the class (the same run), what learning reaches at best.
  std::vector<double> learned_recall_same_run;
  std::size_t learning_runs = 0;
};

struct OpenSetView {
  std::string name;  ///< "full" or "required"
  std::vector<std::string> streams;
  std::size_t runs = 0, windows = 0;
  std::vector<HeldOutResult> held_out;  ///< classes with runs in the view, in class order
  std::string skipped;                  ///< why the view was not studied ("" when it was)
  double mean_auroc = 0.0;
  std::vector<double> mean_false_alarm, mean_flagged;
  std::vector<double> mean_learned_recall, mean_learned_recall_same_run, mean_known_accuracy_before,
      mean_known_accuracy_after;  ///< per learn_s
};

struct OpenSetStudy {
  std::string recipe_name, recipe_path, data_dir, model;
  std::vector<std::string> classes;
  std::vector<double> alphas, learn_s;
  std::size_t folds = 0, smoothing_windows = 0, reference_windows = 0;
  double alpha = 0.0;  ///< the recipe's own [unknown] alpha
  bool quick = false;
  std::vector<OpenSetView> views;
  double seconds = 0.0;
};

/// Runs the study over the runs DiscoverRuns finds in `data_dir`. Throws RecipeError, DataError
/// or std::invalid_argument naming the problem (fewer than 3 classes: nothing is left to know).
OpenSetStudy RunOpenSetStudy(const Recipe& recipe, const std::filesystem::path& data_dir,
                             const OpenSetOptions& options);

/// The same study on windows made elsewhere (a setup's own features: the impact pad's impacts,
/// the skin's slides), as one view named `view_name` over every feature of `ws`. `recipe` gives the
/// classes (ws.label indexes them), clock_rate_hz (ws.start and ws.length count its samples: the
/// learning curve's seconds), evaluation.folds and .seed, and [unknown]; `spec` is the model;
/// `source` says where the windows come from (the report's "data").
OpenSetStudy RunOpenSetOnWindows(const Recipe& recipe, const WindowSet& ws, const models::train::ModelSpec& spec,
                                 const std::string& source, const std::string& view_name, const OpenSetOptions& o);

nlohmann::ordered_json ToJson(const OpenSetStudy& s);
/// The printed table: per view and held-out class, AUROC, false alarms and flagged share per alpha.
std::string FormatOpenSet(const OpenSetStudy& s);
/// The HTML report: the table and a ROC-curve figure per view.
void WriteOpenSetReport(const std::filesystem::path& path, const OpenSetStudy& s);
/// Its body (the paragraph, then per view a heading, the ROC figure and the tables), for a
/// setup's own report.
std::string OpenSetHtml(const OpenSetStudy& s);

}  // namespace underfoot::pipelines
