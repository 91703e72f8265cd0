#pragma once
/// The impact-pad setup end to end (issue 4, docs/impact_pad.md): the simulated protocol (10
/// terrains x 5 trials x 4 sets x 25 impacts), the 81 features of every impact, and the studies
/// of the method: the model comparison (kNN k = 1, Gaussian NB, RBF SVM, random forest, random
/// forest + memory function), the memory forms, accuracy against the number of terrain changes,
/// every sensor subset, corrupted test points, and PCA to 18 dimensions.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "underfoot/eval/metrics.hpp"
#include "underfoot/features/impact_pad_features.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/pipelines/recipe_open_set.hpp"
#include "underfoot/sim/impact_pad_sim.hpp"

namespace underfoot::pipelines {

/// (done, total) of a long step.
using ImpactPadProgress = std::function<void(const std::string& step, std::size_t done, std::size_t total)>;

struct ImpactPadDatasetOptions {
  sim::ImpactPadSimConfig sim{.tail_s = 0.5};  ///< tail_s: the last impact keeps its 0.5 s margin
  features::ImpactPadFeatureConfig features{};
  int trials = sim::kImpactPadTrials;
  int sets = sim::kImpactPadSets;
  std::size_t threads = 2;
  /// Also compute, per impact, every sensor's features with that sensor replaced by white noise
  /// and by zeros (the corruption study).
  bool corrupted_variants = true;
  ImpactPadProgress progress;
};

/// Where an impact came from. group = run index = (terrain * trials + trial) * sets + set.
struct ImpactPadPoint {
  int terrain = 0, trial = 0, set = 0, impact = 0, group = 0;
  double onset_s = 0;
};

struct ImpactPadDataset {
  std::vector<std::string> classes;  ///< sim::kImpactPadTerrains
  std::vector<std::string> feature_names;
  std::vector<double> X;  ///< rows x 81, row-major
  std::vector<std::int32_t> y;
  std::vector<ImpactPadPoint> points;
  std::size_t num_groups = 0;
  /// corrupted[kind][sensor] (kind 0 = white noise, 1 = zeros): rows x 81, where only that
  /// sensor's feature block is filled (the rest are the clean values). Empty if not computed.
  std::array<std::array<std::vector<double>, features::kImpactSensorCount>, 2> corrupted;
  /// Segmentation counters summed over the runs, and the ground-truth contacts of the simulator.
  features::ImpactPadStreamCounters counters;
  std::size_t true_contacts = 0;
  /// Impacts matched to a ground-truth contact (onset within 0.2 s), for the report.
  std::size_t matched_contacts = 0;
  /// Thread time of the simulation, of the segmentation + clean feature extraction, and of the
  /// corrupted variants (summed over the threads).
  double simulate_s = 0, extract_s = 0, corrupt_s = 0;
  [[nodiscard]] std::size_t rows() const { return y.size(); }
  [[nodiscard]] std::span<const double> Row(std::size_t i) const {
    return {X.data() + i * features::kImpactPadFeatureCount, features::kImpactPadFeatureCount};
  }
};

/// Simulates every run and extracts its impacts (runs in parallel, results in run order).
ImpactPadDataset BuildImpactPadDataset(const ImpactPadDatasetOptions& options);

/// The feature matrix as CSV: run,terrain,trial,set,impact,group,label, then the 81 features.
void WriteImpactPadFeaturesCsv(const std::filesystem::path& path, const ImpactPadDataset& data);

/// Reads a matrix written by WriteImpactPadFeaturesCsv back (without corrupted variants or
/// segmentation counters), to rerun the studies without simulating. Throws std::invalid_argument
/// naming file:line:column for a wrong header, a missing or non-finite value, an unknown terrain.
ImpactPadDataset ReadImpactPadFeaturesCsv(const std::filesystem::path& path);

struct ImpactPadStudyOptions {
  /// Repetitions of the grouped split for the comparison and the change-frequency study
  /// (published: 100), and for the sensor-subset, corruption and PCA studies.
  std::size_t repetitions = 100;
  std::size_t study_repetitions = 20;
  /// Test groups per terrain in each repetition (4 of 20: 160 train / 40 test groups).
  std::size_t test_groups_per_class = 4;
  std::size_t trees = 100;
  std::size_t threads = 2;
  std::uint64_t seed = 1;
  /// SVM: RBF, C and gamma (0 = 1 / number of features on standardised features).
  double svm_c = 10.0;
  double svm_gamma = 0.0;
  models::MemoryFunctionConfig memory{};
  /// The published range is 10..500; the rates beyond it locate the crossover when memory still pays at 500.
  std::vector<int> changes_per_1000 = {10,  20,  50,  100, 150, 200, 250, 300, 350,
                                       400, 450, 500, 600, 700, 800, 900, 999};
  std::vector<double> corruption_ratios = {0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  std::size_t pca_dims = 18;
  /// Which studies to run: "compare", "changes", "sensors", "corruption", "pca", "trials",
  /// "open_set" (empty = all).
  std::vector<std::string> studies;
  ImpactPadProgress progress;
};

struct MeanSd {
  double mean = 0, sd = 0;
};

struct ImpactPadResults {
  ImpactPadStudyOptions options;
  std::vector<std::string> classes, feature_names;
  std::size_t rows = 0, groups = 0;
  features::ImpactPadStreamCounters counters;
  std::size_t true_contacts = 0, matched_contacts = 0;
  double simulate_s = 0, extract_s = 0, corrupt_s = 0;

  struct ModelRow {
    std::string name;
    MeanSd accuracy;
    double published = 0;  ///< the published accuracy (%), 0 if none
  };
  std::vector<ModelRow> comparison;  ///< kNN, NB, SVM, RF, RF + memory (exp), + linear, polynomial
  eval::ConfusionMatrix rf_confusion, memory_confusion;
  std::vector<double> importances;  ///< mean decrease in impurity, averaged over the repetitions
  double rf_fit_s = 0;              ///< mean wall time of one forest fit

  struct ChangeRow {
    int changes = 0;
    MeanSd rf, memory;
  };
  std::vector<ChangeRow> changes;
  double crossover = -1;  ///< changes per 1000 where memory stops paying (interpolated), -1 if never

  struct SubsetRow {
    std::string name;
    std::vector<std::size_t> sensors;
    MeanSd accuracy;
  };
  std::vector<SubsetRow> sensors;

  struct CorruptionRow {
    double ratio = 0;
    MeanSd rf, memory;
  };
  std::array<std::vector<CorruptionRow>, 3> corruption;  ///< white noise, zeros, both

  /// Whole trials held out (study_repetitions splits): forest and forest + memory.
  MeanSd trial_rf, trial_memory;
  MeanSd pca_accuracy, full_accuracy_same_splits;
  double pca_explained = 0;  ///< share of the variance the pca_dims components keep (mean)
  std::size_t pca_dims = 0;
  /// The open_set block: each terrain never seen in turn (docs/open_set.md).
  std::optional<OpenSetStudy> open_set;
  std::vector<std::string> studies_run;
  double studies_s = 0;
};

/// One repetition's grouped split: for every terrain, `test_per_class` of its groups (runs) at
/// random go to the test side, the rest train. `test` lists the test rows in the order the memory
/// function sees them: the test groups in random order, each group's impacts in order.
struct ImpactPadSplit {
  std::vector<std::size_t> train, test;
};
ImpactPadSplit MakeImpactPadSplit(const ImpactPadDataset& data, std::size_t test_per_class, std::uint64_t seed);
/// With whole_trials: for every terrain, all the runs (sets) of one of its trials at random go to
/// the test side instead (with 5 trials x 4 sets: the same 160 / 40 groups), so no test run's
/// trial is in training; test_per_class is then unused.
ImpactPadSplit MakeImpactPadSplit(const ImpactPadDataset& data, std::size_t test_per_class, std::uint64_t seed,
                                  bool whole_trials);

/// A test sequence of `length` positions with exactly min(changes, length - 1) terrain changes at
/// random places: each stretch takes a terrain other than the previous one and draws that
/// terrain's entries of `pool` (pool[c] = positions of class c, in order), cycling. Every pool
/// entry must be non-empty.
std::vector<std::size_t> MakeChangeSequence(const std::vector<std::vector<std::size_t>>& pool, std::size_t length,
                                            std::size_t changes, std::uint64_t seed);

ImpactPadResults RunImpactPadStudies(const ImpactPadDataset& data, const ImpactPadStudyOptions& options);

nlohmann::json ToJson(const ImpactPadResults& results);
std::string FormatImpactPadTables(const ImpactPadResults& results);
void WriteImpactPadReport(const std::filesystem::path& path, const ImpactPadResults& results);

}  // namespace underfoot::pipelines
