#pragma once
/// The evaluation a recipe describes (docs/recipes.md, [evaluation]): runs loaded and windowed, a
/// model cross-validated under (a) the published partition-stratified protocol and (b) folds
/// grouped by run, for the view of runs with every stream and (fallback) the view of all runs on
/// the required streams only; (c) a run with per-sample labels streamed through features, model
/// and smoothing.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "underfoot/eval/metrics.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_features.hpp"

namespace underfoot::pipelines {

struct RecipeEvalOptions {
  /// CI mode: 20 trees (random forest) and one repetition.
  bool quick = false;
  std::size_t threads = 2;
  /// Replace the recipe's model (e.g. gaussian_nb for the parity check), with default parameters.
  std::optional<std::string> model_type;
  /// Write every window with folds and features (docs/recipes.md, exported windows).
  std::optional<std::filesystem::path> export_windows;
  std::function<void(const std::string&, std::size_t, std::size_t)> progress;
};

struct ProtocolResult {
  std::string id;     ///< "a" or "b"
  std::string title;  ///< "(a) partitions, stratified" ...
  std::vector<double> accuracy_per_rep, smoothed_per_rep;
  double accuracy = 0, accuracy_sd = 0, smoothed_accuracy = 0, smoothed_sd = 0;
  eval::ConfusionMatrix confusion, smoothed_confusion;  ///< summed over repetitions
  /// Runs with windows in both the training and the test set of some fold (0 by construction in (b)).
  std::size_t runs_in_train_and_test = 0;
  double fit_seconds = 0;  ///< total model fitting time
  /// Per run of the view (ViewResult::runs order), over all repetitions: windows and correct ones.
  std::vector<std::size_t> run_windows, run_correct, run_correct_smoothed;
};

struct ViewResult {
  std::string name;  ///< "full" or "required"
  std::vector<std::string> streams;
  std::vector<std::size_t> runs;  ///< indices into RecipeEvaluation::runs
  std::size_t windows = 0;
  std::vector<std::string> feature_names;
  std::vector<ProtocolResult> protocols;  ///< those the recipe asks for, (a) before (b)
  std::vector<double> importances;        ///< random forest, mean over the folds of the last protocol; else empty
  /// The protocol with this id ("a", "b"), or nullptr when it was not run.
  [[nodiscard]] const ProtocolResult* Find(const std::string& id) const {
    for (const auto& p : protocols) {
      if (p.id == id) return &p;
    }
    return nullptr;
  }
};

struct MixedResult {
  bool done = false;
  std::string note;  ///< why not done, or which view it used
  std::string run, view;
  std::vector<double> time_s;  ///< window end times
  std::vector<std::int32_t> truth, raw, smoothed;
  std::size_t labelled = 0;
  double accuracy_raw = 0, accuracy_smoothed = 0;
  std::vector<double> change_time_s, delay_s;  ///< per terrain change; delay < 0 = never recognised
  double median_delay_s = 0;
  std::size_t undetected = 0;
};

struct RunSummary {
  std::string name;
  std::int32_t label = -1;
  std::uint32_t streams_present = 0;
  double duration_s = 0;
  std::vector<double> measured_rate_hz;
  std::size_t windows = 0;
};

struct RecipeEvaluation {
  std::string recipe_name, recipe_path, data_dir, model, smoothing;
  std::string segments = "windows";  ///< SegmentsName: windows, strides or contacts
  std::string reference;             ///< published results to compare with (recipe evaluation.reference)
  std::vector<std::string> classes, stream_names;
  std::vector<RunSummary> runs;
  std::vector<ViewResult> views;
  MixedResult mixed;
  std::size_t dropped_invalid = 0, dropped_unlabelled = 0, gaps = 0;
  std::size_t skipped_rows = 0;         ///< file rows dropped for a missing value (streams.*.missing = "skip_row")
  std::size_t dropped_across = 0;       ///< strides or contacts across a partition boundary
  core::SegmenterCounters segmenter{};  ///< strides or contacts the segmenter dropped, all runs
  std::size_t folds = 0, repetitions = 0;
  bool quick = false;
  struct {
    double read_s = 0, features_s = 0, cv_s = 0, mixed_s = 0, total_s = 0;
  } timing;
};

/// One run's part of an evaluation (phase 1, ExtractRun): everything the views, the cross-validation,
/// the exported windows and the run table need from that run, without its signals. It depends on
/// no other run, so the parts can be made anywhere (threads, processes, a Dask cluster) and merged
/// in run order by EvaluateExtracted.
struct ExtractedRun {
  RunInfo info;
  RunSummary summary;            ///< its row of RecipeEvaluation::runs (windows = windows.rows())
  std::size_t gaps = 0;          ///< stream gaps (StreamStats::gaps), summed over its streams
  std::size_t skipped_rows = 0;  ///< rows dropped for a missing value (StreamStats::skipped_rows), summed
  /// Its clock (RunSignals::t0, rate_hz, length): clock sample k is at Time(k), run time, seconds.
  double t0 = 0.0, rate_hz = 0.0;
  std::size_t length = 0;
  /// Its windows and features, numbered as the run's own: run index 0, partition ids from 0.
  WindowSet windows;
  /// ExtractionFingerprint of the recipe it was extracted with (EvaluateExtracted refuses others).
  std::uint32_t fingerprint = 0;
  double read_s = 0.0, features_s = 0.0;  ///< seconds spent reading the run and computing its windows
  [[nodiscard]] double Time(std::size_t k) const { return t0 + static_cast<double>(k) / rate_hz; }
};

/// CRC-32 (io::Crc32) of everything in the recipe that shapes extracted windows: dataset labelling
/// and classes, streams, clock, derived channels, window, hop and partition lengths, and the feature
/// blocks. The model, smoothing and other evaluation keys do not enter it: a part serves any of them.
std::uint32_t ExtractionFingerprint(const Recipe& recipe);

/// Phase 1 for one run: reads it (LoadRun, with the recipe's label column when labels are per
/// sample), cuts its windows and computes their features (ExtractRunWindows), and summarises it.
/// Throws DataError naming the file or run, as EvaluateRecipe does.
ExtractedRun ExtractRun(const Recipe& recipe, const RunInfo& run);
/// The same with the recipe's feature plan already built (FeaturePlan(recipe)).
ExtractedRun ExtractRun(const Recipe& recipe, const FeaturePlan& plan, const RunInfo& run);

/// ExtractRun of every run of `infos` on `threads` threads (progress stage "read runs and features",
/// one step per run), in their order; throws DataError naming the run once the windows' feature
/// values pass kMaxWindowFeatureValues. The one extraction of evaluate, train and the open-set study.
std::vector<ExtractedRun> ExtractRuns(
    const Recipe& recipe, const FeaturePlan& plan, const std::vector<RunInfo>& infos, std::size_t threads,
    const std::function<void(const std::string&, std::size_t, std::size_t)>& progress);

/// Phase 2: views, cross-validation (a) and (b), the exported windows and (c), over parts made by
/// ExtractRun with this recipe. `runs` must be in the order DiscoverRuns gives (class, then id; a
/// subset is allowed): their position is their run index, and their partitions are numbered in this
/// order, so that the parts of every discovered run give exactly EvaluateRecipe's numbers. `data_dir`
/// is where (c) finds its run. Throws std::invalid_argument naming the run for parts out of order,
/// repeated, extracted with another recipe (fingerprint) or inconsistent (damaged on the way).
/// Timing: read_s and features_s are the parts' own seconds summed over runs (one thread's worth);
/// total_s adds this call's time to them.
RecipeEvaluation EvaluateExtracted(const Recipe& recipe, const std::filesystem::path& data_dir,
                                   std::vector<ExtractedRun> runs, const RecipeEvalOptions& options);

/// The merged windows of the parts, as EvaluateExtracted uses them: part i's windows get run index
/// i, partitions are numbered in part order. The parts are checked as by EvaluateExtracted.
WindowSet MergeExtracted(const Recipe& recipe, const std::vector<ExtractedRun>& runs);

/// DiscoverRuns, then ExtractRun of every run on `options.threads` threads (progress stage "read runs
/// and features", one step per run), then EvaluateExtracted. Timing: read_s and features_s share the
/// wall-clock time of the extraction in proportion to the runs' own seconds; total_s is the whole call.
RecipeEvaluation EvaluateRecipe(const Recipe& recipe, const std::filesystem::path& data_dir,
                                const RecipeEvalOptions& options);

/// The recipe's model with the options' overrides (model_type, quick) and `seed_offset` added to
/// its seed: the model every fit of the evaluation, and `train --recipe`, makes.
models::train::ModelSpec RecipeModelSpec(const Recipe& recipe, const RecipeEvalOptions& options,
                                         std::uint64_t seed_offset);
/// "random forest, 100 trees, max_features sqrt, min_samples_leaf 1" and the like.
std::string DescribeModelSpec(const models::train::ModelSpec& spec);
std::string DescribeSmoothing(const SmoothingSpec& smoothing);

nlohmann::json ToJson(const RecipeEvaluation& e);
/// The printed tables: accuracy per view and protocol, per-class precision / recall / F1, (c).
std::string FormatRecipeTables(const RecipeEvaluation& e);
/// The HTML report: confusion heatmaps, per-class bars, feature importances, the (c) timeline.
void WriteRecipeReport(const std::filesystem::path& path, const RecipeEvaluation& e);

}  // namespace underfoot::pipelines
