#pragma once
/// The recipe runtime (docs/recipes.md, "From a recipe to the robot"): a model trained on every
/// window of a recipe's dataset, kept with the recipe it was trained under in one self-describing,
/// versioned, checksummed model file (kind "recipe_model", docs/formats.md), and predicting on new
/// recordings. The blocks are the recipe pipeline's own: the clock and resampling of recipe_data,
/// the feature plan of recipe_features, the classifiers of models/train and the temporal smoothing
/// of models/temporal_smoothing; batch prediction here and the live recognizer (recipe_live.hpp)
/// share RecipeWindowClassifier, so that one window gives the same bits in both.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_features.hpp"

namespace underfoot::pipelines {

inline constexpr const char* kRecipeModelKind = "recipe_model";
/// The payload's own version (the envelope has io::kModelFormatVersion).
inline constexpr int kRecipeModelVersion = 1;
/// Classes a recipe model smooths over (kMaxRecipeClasses).
inline constexpr std::size_t kRecipeSmootherClasses = kMaxRecipeClasses;

/// The recipe's temporal smoothing ([smoothing]: none, EMA or the HMM forward filter) over
/// consecutive windows, with the training class shares as the HMM's priors.
class RecipeSmoother {
 public:
  RecipeSmoother(const SmoothingSpec& spec, std::span<const double> priors);
  void Reset();
  void Step(std::span<const double> p, std::span<double> out);

 private:
  SmoothingSpec::Type type_;
  models::EmaSmoother<kRecipeSmootherClasses> ema_;
  models::HmmForwardFilter<kRecipeSmootherClasses> hmm_;
};

/// One classifier of a recipe model: the "full" view (every stream) or the "required" view (the
/// required streams only, used when an optional stream is missing or silent).
struct RecipeModelView {
  std::string name;
  std::uint32_t streams = 0;         ///< bit set over Recipe::streams
  std::vector<std::size_t> columns;  ///< into the feature plan: FeaturePlan::Columns(streams)
  std::unique_ptr<models::train::Classifier> classifier;
  std::vector<double> priors;                    ///< class shares of the training windows
  std::vector<double> feature_min, feature_max;  ///< per column, over the training windows
  std::size_t training_windows = 0, training_runs = 0;
  /// The calibrated unknown score (docs/open_set.md); absent when the recipe turns it off, when
  /// the view had fewer than 2 runs to calibrate on, or in a file written before it existed.
  std::optional<models::train::UnknownDetector> unknown;
  std::string unknown_note;  ///< why `unknown` is absent ("" when present)
};

class RecipeModel {
 public:
  /// A model over `recipe_text` (parsed again here; `name` is used in its messages).
  RecipeModel(const std::string& recipe_text, const std::string& name);
  RecipeModel(RecipeModel&&) noexcept = default;
  RecipeModel& operator=(RecipeModel&&) noexcept = default;

  [[nodiscard]] const Recipe& recipe() const { return *recipe_; }
  [[nodiscard]] const FeaturePlan& plan() const { return *plan_; }
  [[nodiscard]] const std::string& recipe_text() const { return recipe_text_; }
  /// The recipe's classes, then those learned in the field (LearnClass, docs/open_set.md).
  [[nodiscard]] const std::vector<std::string>& classes() const { return classes_; }
  [[nodiscard]] std::size_t learned_classes() const { return classes_.size() - recipe_->classes.size(); }
  /// Appends a learned class name / removes learned class c (the views are LearnClass's to change).
  void AddClassName(const std::string& name) { classes_.push_back(name); }
  void RemoveClassName(std::size_t c) { classes_.erase(classes_.begin() + static_cast<std::ptrdiff_t>(c)); }
  /// The view for windows where the streams in `valid` have data: the full view when it exists and
  /// every stream is there, else the required view when it exists and the required streams are;
  /// nullptr when neither.
  [[nodiscard]] const RecipeModelView* ViewFor(std::uint32_t valid) const;
  [[nodiscard]] std::optional<std::size_t> FindView(const std::string& view_name) const;

  /// Per recipe stream: the rate (Hz) its samples are checked against (the gap rule and the window
  /// check): the recipe's stated rate, or the median measured over the training runs.
  std::vector<double> stream_rate_hz;
  std::vector<RecipeModelView> views;  ///< "full" first, then "required"
  /// What it was trained on (informational): the recipe file, the data folder, runs, the model.
  std::string recipe_file, data_dir, model_description;
  std::size_t runs = 0;

 private:
  std::string recipe_text_;
  std::unique_ptr<Recipe> recipe_;
  std::unique_ptr<FeaturePlan> plan_;
  std::vector<std::string> classes_;
};

struct RecipeTrainOptions {
  /// "full", "required" or "both"; empty = "both" when the recipe has an optional stream and
  /// missing_streams = "fallback", else "full".
  std::string view;
  /// Replace the recipe's model (as evaluate --model), with default parameters.
  std::optional<std::string> model_type;
  bool quick = false;  ///< at most 20 trees (as evaluate --quick)
  std::size_t threads = 2;
  std::function<void(const std::string&, std::size_t, std::size_t)> progress;
};

/// Throws std::invalid_argument unless `name` can be a new class next to `existing`: 1 to 64
/// letters, digits, '_', '-' or '.', not one of them, and at most kMaxRecipeClasses in all.
void CheckClassName(const std::string& name, const std::vector<std::string>& existing);

/// Split-conformal calibration of the unknown score of a model of `spec` over rows x dim features
/// `x` with labels `y` (0..num_classes-1) from recordings `group` (rows of one group in time order):
/// cross-conformal over `folds` folds of whole groups (eval::BalancedGroupFolds, seeded): for each
/// fold, a model of `spec` and the reference windows of the other folds' rows score the fold's
/// windows, so that no calibration score comes from a model fitted on its own recording; the
/// returned detector's reference windows are those of all rows, its tables those scores'.
/// `progress(done, total)` after each fold. Throws DataError when fewer than 2 groups have rows.
models::train::UnknownDetector FitUnknownDetector(const models::train::ModelSpec& spec,
                                                  const models::train::UnknownParams& params, std::span<const double> x,
                                                  std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
                                                  std::size_t num_classes, std::span<const std::uint32_t> group,
                                                  std::size_t folds, std::uint64_t seed,
                                                  const std::function<void(std::size_t, std::size_t)>& progress = {});

/// Trains on every window of the view(s), over the runs DiscoverRuns finds in `data_dir`. The
/// recipe is `recipe_text` (read from `recipe_file`, named in messages). Throws RecipeError,
/// DataError or std::invalid_argument naming the problem.
RecipeModel TrainRecipeModel(const std::string& recipe_text, const std::string& recipe_file,
                             const std::filesystem::path& data_dir, const RecipeTrainOptions& options);

/// The model-file payload (docs/formats.md, "recipe_model").
nlohmann::json RecipeModelToJson(const RecipeModel& model);
/// Rebuilds a model from its payload, checking every field (the recipe text parses and matches its
/// description, classes, features, views, classifiers, priors, ranges, rates); `name` is used in
/// every message (an io::ModelFileError).
RecipeModel RecipeModelFromJson(const nlohmann::json& payload, const std::string& name);
/// The loader's checks on a model before it is written (throws io::ModelFileError naming `name`).
void ValidateRecipeModel(const RecipeModel& model, const std::string& name);
void SaveRecipeModel(const std::filesystem::path& path, const RecipeModel& model);
RecipeModel LoadRecipeModel(const std::filesystem::path& path);

/// One classified window, as predict and stream write it (docs/formats.md, "Recipe predictions").
struct WindowPrediction {
  std::uint64_t window = 0;    ///< window number from the clock's start: it ends at clock sample L-1 + window x hop
  std::size_t end_sample = 0;  ///< its last clock sample
  double start_s = 0.0, end_s = 0.0;  ///< times of its first and last clock samples (the recording's time, seconds)
  std::size_t view = 0;               ///< index into RecipeModel::views
  std::int32_t label = -1, smoothed_label = -1;
  std::vector<double> probabilities, smoothed;
  std::int32_t truth = -1;       ///< from the folder or the label column; -1 when unknown
  std::vector<double> features;  ///< every plan feature (NaN for those of streams the view lacks); only when asked for
  /// The unknown score (docs/open_set.md): p_value NaN when the view has no detector.
  double unknown_score = 0.0, p_value = std::numeric_limits<double>::quiet_NaN();
  bool unknown = false;
  double latency_us = 0.0;  ///< live only: from the sample that completed the window to its record
};

/// Features, classifier and smoothing of one window: the one code path of batch and live
/// prediction.
class RecipeWindowClassifier {
 public:
  explicit RecipeWindowClassifier(const RecipeModel& model);
  /// `window[c]` is channel c's L values (empty for a channel of a stream the view lacks).
  void Classify(std::span<const std::span<const double>> window, std::size_t view, WindowPrediction& out,
                bool keep_features);
  /// Starts the smoothing over (a new recording, a clock reset).
  void Reset() {
    smoother_.Reset();
    for (auto& u : unknown_) u.Reset();
  }
  /// The model took or dropped a class (LearnClassFromWindows, ForgetClass): the probability
  /// vectors and the smoothing are sized to its classes again, and start over.
  void ModelChanged();

 private:
  const RecipeModel& model_;
  std::vector<models::train::UnknownSmoother> unknown_;  ///< per view
  FeaturePlan::Scratch scratch_;
  std::vector<double> features_, query_, p_, s_;
  RecipeSmoother smoother_;
};

/// The stream files of a recording: `inputs` is either one folder (holding one run of the recipe's
/// file patterns, in any class or none; its name gives the truth when it is a class name) or
/// "stream=file" pairs. Throws DataError naming what is missing or ambiguous.
RunInfo FindRecording(const RecipeModel& model, const std::vector<std::string>& inputs);
/// The same, or with `run_id` given, run `run_id` of the one run folder `inputs` names (`--run`:
/// a folder holding several runs). Throws std::invalid_argument for --run with anything but one
/// folder, DataError when the folder has no such run.
RunInfo FindRecording(const RecipeModel& model, const std::vector<std::string>& inputs, const std::string& run_id);

struct RecordingPrediction {
  std::string run;
  std::uint32_t streams_present = 0;
  double t0 = 0.0, rate_hz = 0.0;
  std::size_t clock_samples = 0;
  std::vector<WindowPrediction> windows;
  std::size_t skipped_invalid = 0;        ///< window positions over a gap or missing data for every view
  std::vector<std::size_t> view_windows;  ///< per model view
  std::size_t labelled = 0, correct = 0, correct_smoothed = 0;
  std::vector<double> measured_rate_hz;
  std::size_t skipped_rows = 0;  ///< file rows dropped for a missing value (streams.*.missing = "skip_row")
};

/// Batch prediction: LoadRun on the prediction clock with the model's rates, then every window
/// position (one every hop from the clock's start) classified by the view its valid streams allow.
RecordingPrediction PredictRecording(const RecipeModel& model, const RunInfo& run, bool keep_features = false);

nlohmann::ordered_json ToJson(const RecipeModel& model, const RecordingPrediction& p);
/// Per window: time, view, label, probabilities, smoothed probabilities, truth (CSV, one header row).
std::string PredictionCsv(const RecipeModel& model, const RecordingPrediction& p);
/// The summary printed by `predict`.
std::string FormatPrediction(const RecipeModel& model, const RecordingPrediction& p);
/// The HTML report: the terrain over time as a strip of predicted classes shaded by the winner's
/// probability, the smoothed strip, and the truth when known.
void WritePredictionReport(const std::filesystem::path& path, const RecipeModel& model, const RecordingPrediction& p);

}  // namespace underfoot::pipelines
