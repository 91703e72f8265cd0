#pragma once
/// The impact pad's trained recognizer (issue 4, docs/impact_pad.md, docs/formats.md): the model
/// file of kind "impact_pad", its training on the simulated protocol, simulated multi-rate
/// recordings for the stream, and the live recognizer that turns frame lines
/// (io/impact_pad_csv.hpp) into one recognition per impact.
///
/// Live and batch compute the same numbers: the recognizer feeds the parsed frames to a
/// features::ImpactPadStream, the mechanism features::ExtractImpacts runs in training, and the
/// model keeps every feature setting it was trained with.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/features/impact_pad_features.hpp"
#include "underfoot/io/impact_pad_csv.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/models/train/unknown_detector.hpp"
#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/sim/impact_pad_sim.hpp"

namespace underfoot::pipelines {

inline constexpr const char* kImpactPadModelKind = "impact_pad";

/// A trained impact-pad recognizer: everything the stream needs to reproduce training's features
/// and the classifier's decision.
struct ImpactPadModel {
  std::vector<std::string> classes;  ///< terrain names, label order
  features::ImpactPadFeatureConfig features{};
  models::MemoryFunctionConfig memory{};
  /// Fitted, Dim() == 81, NumClasses() == classes.size(). Shared so that a model can be copied.
  std::shared_ptr<const models::train::Classifier> classifier;
  std::size_t training_rows = 0;
  std::string training_source;
  /// The calibrated unknown score of every recipe model (docs/open_set.md), on the 81 features:
  /// calibrated cross-conformally over the training runs, smoothed over consecutive impacts of a
  /// session. Absent in a model file written before it existed (unknown_note says so).
  std::optional<models::train::UnknownDetector> unknown;
  std::string unknown_note;
  /// Classes trained on the protocol; those after them were learned in the field (LearnImpactPadClass).
  std::size_t trained_classes = 0;
};

struct ImpactPadTrainOptions {
  /// The published method: a random forest of 100 trees.
  models::train::ModelSpec model = models::train::RandomForestParams{.num_trees = 100, .threads = 2};
  models::MemoryFunctionConfig memory{};
  /// The unknown score's parameters (the recipe pipeline's defaults: alpha 1 %, 10 impacts), its
  /// calibration folds (grouped by run) and seed; enabled = false: none (no extra fits).
  models::train::UnknownParams unknown{};
  std::size_t unknown_folds = 5;
  std::uint64_t unknown_seed = 1;
  bool unknown_enabled = true;
  ImpactPadProgress progress;
};

/// Fits the classifier on every row of `data` (all impacts of all runs); `features` is the config
/// the dataset was extracted with (ImpactPadDatasetOptions::features), stored in the model.
ImpactPadModel TrainImpactPadModel(const ImpactPadDataset& data, const features::ImpactPadFeatureConfig& features,
                                   const ImpactPadTrainOptions& options);

/// The one check of an impact-pad model, used by training, SaveImpactPadModel, the loader (hence
/// `stream`) and `export`. Throws io::ModelFileError "name: field 'F': problem". The rule: 2..32
/// terrain names (io::CheckName, valid UTF-8, no duplicates); the feature config as
/// features::ValidateImpactPadFeatureConfig takes it; a memory function for that many classes; a
/// fitted classifier over the 81 features and the classes. The classifier itself is checked by
/// its loader (io::ClassifierFromPayload, with its bounds) when read or saved.
void ValidateImpactPadModel(const ImpactPadModel& model, const std::string& name);

// ---- Learning a terrain in the field (docs/open_set.md, "Learning a new terrain")

/// Adds terrain `name` (CheckClassName: a new name, at most models::kMaxClasses in all) from `n`
/// impacts (rows x 81 features, row-major): they join the unknown score's reservoir of reference
/// impacts, and the classifier takes the class, incrementally (kNN, naive Bayes) or refitted on the
/// reservoir (the forest). Returns how. Throws std::invalid_argument for a bad name, a model
/// without the reservoir (written before the unknown score), no impact or a non-finite feature.
std::string LearnImpactPadClass(ImpactPadModel& model, const std::string& name, std::span<const double> rows,
                                std::size_t n, std::uint64_t seed = 1);
/// Drops a learned terrain (a trained one is refused: retrain without it). Returns how.
std::string ForgetImpactPadClass(ImpactPadModel& model, const std::string& name);
/// The impacts of a frame recording (`simulate impact_pad`'s format), found as `stream` finds them,
/// those ending within `first_seconds` of its first frame when given: rows x 81 features; `n`
/// receives their count. Throws std::invalid_argument naming the file and line of a bad line.
std::vector<double> ImpactPadRecordingFeatures(const ImpactPadModel& model, const std::filesystem::path& csv,
                                               std::optional<double> first_seconds, std::size_t& n);

/// The payload (docs/formats.md, "impact_pad model").
nlohmann::json ImpactPadModelToJson(const ImpactPadModel& model);
/// Rebuilds and validates a model; throws io::ModelFileError "name: field 'path': problem".
ImpactPadModel ImpactPadModelFromJson(const nlohmann::json& payload, const std::string& name);
void SaveImpactPadModel(const std::filesystem::path& path, const ImpactPadModel& model);
/// Throws io::ModelFileError naming the file: envelope damage (CRC, truncation, kind, version) or
/// the payload field that is missing, mistyped or inconsistent.
ImpactPadModel LoadImpactPadModel(const std::filesystem::path& path);

// ---- Simulated recordings for the stream (`underfoot simulate impact_pad`)

struct ImpactPadSessionPlan {
  /// The training protocol's simulator settings (ImpactPadDatasetOptions), so the recording is of
  /// the same pad; only the run indices differ.
  sim::ImpactPadSimConfig sim = ImpactPadDatasetOptions{}.sim;
  /// Terrain indices (into sim::kImpactPadTerrains), one run each, in this order.
  std::vector<int> terrains;
  /// Trial and set of every run. Trial 5 is the first beyond the protocol's 0..4, so training
  /// (which simulates trials 0..4) has never seen these runs.
  int trial = sim::kImpactPadTrials;
  int set = 0;
  /// Silence between consecutive runs (s): each run is its own recording (the pad re-seated, another
  /// day's ambient pressure), and a gap tells the stream to restart its segmentation.
  double gap_s = 1.0;
  std::size_t threads = 2;
};

/// Ground truth of one simulated impact (the simulator's contact, times in the session's clock).
struct ImpactPadTruth {
  std::size_t run = 0;  ///< index into plan.terrains
  int terrain = 0, trial = 0, set = 0;
  std::size_t impact = 0;  ///< within the run
  double start_s = 0, end_s = 0, peak_force_n = 0;
};

struct ImpactPadSession {
  io::ImpactPadFrames frames;
  std::vector<ImpactPadTruth> truth;
  /// [first frame, last frame] time of each run.
  std::vector<std::array<double, 2>> run_spans;
};

/// Simulates the runs and concatenates them in time (run k starts gap_s after run k-1's last
/// frame). Throws std::invalid_argument for an unknown terrain index.
ImpactPadSession SimulateImpactPadSession(const ImpactPadSessionPlan& plan, const ImpactPadProgress& progress = {});

/// "run,terrain,trial,set,impact,start_s,end_s,peak_force_n", terrain by name.
void WriteImpactPadTruthCsv(const std::filesystem::path& path, const ImpactPadSession& session);

// ---- Live recognition (`underfoot stream` with an impact_pad model)

struct ImpactPadStreamConfig {
  /// Signal kept by the segmenter (s), as in training (features::ExtractImpacts).
  double history_s = 8.0;
  /// A frame more than this after the previous frame of either clock starts a new session: the
  /// segmentation restarts (an impact in progress is dropped and counted as truncated; the resting
  /// levels are learned again). The memory function carries on across sessions.
  double max_gap_s = 0.25;
};

struct ImpactPadRecognition {
  std::size_t impact = 0;          ///< 1-based over the whole stream
  std::size_t line = 0;            ///< input line (1-based) whose frame completed the impact
  std::size_t session = 0;         ///< 1-based
  features::ImpactPadImpact data;  ///< segment times and the 81 features
  std::int32_t label = 0, memory_label = 0;
  /// The classifier's probabilities (random forest: vote shares) and the memory function's
  /// smoothed ones; the first classes.size() entries are used.
  std::array<double, models::kMaxClasses> probabilities{}, memory_probabilities{};
  /// The unknown score's p-value (NaN when the model has none) and whether it is below alpha.
  double p_value = std::numeric_limits<double>::quiet_NaN();
  bool unknown = false;
  /// Wall time of the segmentation step that emitted the impact (its features) + predict + memory.
  double latency_us = 0;
};

struct ImpactPadLiveCounters {
  std::size_t lines = 0, slow_frames = 0, fast_frames = 0, comment_lines = 0, bad_lines = 0;
  std::size_t sessions = 0, impacts = 0;
  /// Segmentation counters summed over the sessions (the current one included).
  features::ImpactPadStreamCounters segmentation;
};

enum class ImpactPadLineOutcome : std::uint8_t {
  kFrame,    ///< a frame, no impact completed
  kImpact,   ///< a frame that completed an impact: recognition()
  kComment,  ///< a comment or the header
  kBad,      ///< refused (blank lines too): error(); nothing changed
};

class ImpactPadRecognizer {
 public:
  /// Throws std::invalid_argument if the model is incomplete.
  explicit ImpactPadRecognizer(const ImpactPadModel& model, const ImpactPadStreamConfig& options = {});
  ImpactPadRecognizer(const ImpactPadRecognizer&) = delete;
  ImpactPadRecognizer& operator=(const ImpactPadRecognizer&) = delete;

  /// One input line (without '\n').
  ImpactPadLineOutcome Step(std::string_view line);
  /// The last recognition (after kImpact).
  [[nodiscard]] const ImpactPadRecognition& recognition() const { return recognition_; }
  /// Why the last kBad line was refused (line, column, field, message).
  [[nodiscard]] const io::ImpactPadLineError& error() const { return error_; }
  /// End of input: closes the current session (an impact without its trailing margin is counted
  /// as truncated, as in batch extraction).
  void Finish();
  [[nodiscard]] ImpactPadLiveCounters counters() const;
  [[nodiscard]] const ImpactPadModel& model() const { return model_; }
  /// The time of the first frame (either clock), NaN before it.
  [[nodiscard]] double first_frame_s() const { return first_frame_s_; }
  /// The time of the last frame, NaN before the first.
  [[nodiscard]] double last_frame_s() const {
    return counters_.sessions == 0 ? std::numeric_limits<double>::quiet_NaN() : last_time_s_;
  }
  /// The model learned or forgot a terrain (LearnImpactPadClass, ForgetImpactPadClass): the next
  /// impacts are classified over its classes; the segmentation goes on, the memory function starts
  /// again (its classes changed). Throws std::invalid_argument for a model with other features.
  void ModelChanged(const ImpactPadModel& model);

 private:
  void CheckGap(double time_s);

  ImpactPadModel model_;
  ImpactPadStreamConfig options_;
  io::ImpactPadLineParser parser_;
  features::ImpactPadStream stream_;
  models::MemoryFunction<models::kMaxClasses> memory_;
  models::train::UnknownSmoother unknown_smoother_;  ///< restarted at each session, as per run in calibration
  ImpactPadLiveCounters counters_;
  features::ImpactPadStreamCounters closed_sessions_{};
  bool session_open_ = false;
  double last_time_s_ = 0;
  double first_frame_s_ = std::numeric_limits<double>::quiet_NaN();
  ImpactPadRecognition recognition_;
  io::ImpactPadLineError error_;
};

}  // namespace underfoot::pipelines
