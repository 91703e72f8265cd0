#pragma once
/// The skin-vibration setup end to end (issue 6, docs/skin_vibration.md), after Kaboli et al.,
/// Humanoids 2015: records of sim::SkinSlide (two forearms of 7 skin cells holding an object),
/// the tactile descriptors of features/skin_descriptors.hpp, and the method's five studies:
///   texture      multi-class RBF SVM per descriptor set; 70/30 stratified split; C and gamma by
///                10-fold CV repeated 10 times over a 49-setting grid on the training part; refit
///                with probabilities on the whole training part; scored on the test part
///   weight       per texture, a binary SVM (500 g / 1500 g), 80/20 split, the same grid search
///   categories   per texture (and pooled), EM Gaussian mixtures of 2 components on the unlabelled
///                sliding descriptors, scored class-to-cluster; records of unseen weights assigned
///                to the nearest (most probable) cluster
///   hardness     SVM on descriptors of the total normal force of the grip behaviour, 5-fold CV
///                repeated 100 times (C and gamma chosen inside each training fold)
///   pairs        EM clustering (2 components) of the grip records of every pair of textures, among
///                objects of one weight (the holding force scales with the weight) and pooled
/// Splits are repeated (split_repeats) and reported as mean and standard deviation with the
/// confusion matrix summed over repeats: 45 test records give steps of 2.2 points.
///
/// The real-data study (RunHapMatStudy) applies the same descriptors and SVM to HapMat (a
/// hand-swiped IMU stick over 5 materials, one 60 s recording each): 1 s windows, split by
/// contiguous time blocks so that neighbouring windows never straddle training and test.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "underfoot/eval/metrics.hpp"
#include "underfoot/eval/svm_grid_search.hpp"
#include "underfoot/models/train/gaussian_mixture.hpp"
#include "underfoot/pipelines/recipe_open_set.hpp"
#include "underfoot/sim/skin_slide_sim.hpp"

namespace underfoot::pipelines {

/// (step, done, total) of a long step.
using SkinProgress = std::function<void(const std::string& step, std::size_t done, std::size_t total)>;

struct SkinVibrationOptions {
  sim::SkinSlideConfig sim{};
  /// Trials per (texture, weight, behaviour): the method's 15.
  int trials = sim::kSkinTrials;
  /// Seeds the splits, the CV folds and the mixtures' starts.
  std::uint64_t seed = 1;

  double texture_train_fraction = 0.7;
  double weight_train_fraction = 0.8;
  std::size_t cv_folds = 10, cv_repeats = 10;
  eval::SvmGrid grid = eval::SvmGrid::Default();
  /// Independent stratified splits of the texture and weight studies (each with its own search).
  std::size_t split_repeats = 5;

  /// The descriptor set of the weight, category and unseen-weight studies (the published best).
  std::string weight_descriptor = "mobility+correlation";
  /// The mixtures of the pairwise study (and the start settings of the category study, which fits
  /// both covariance types). The protocol: diagonal covariance (WEKA's EM, the method's tool,
  /// models attributes as independent normals within a cluster), 10 k-means++ starts.
  models::train::GaussianMixtureParams mixture{.covariance = models::train::CovarianceType::kDiagonal, .n_init = 10};
  /// Weights of fresh trials (sim trials 1000.., never clustered) assigned to the nearest category
  /// (kg): unseen weights, and the two protocol weights for the held-out accuracy of the categories.
  std::vector<double> unseen_weights_kg = {0.3, 0.5, 0.7, 1.0, 1.2, 1.5, 1.8};

  std::size_t hardness_folds = 5, hardness_repeats = 100;
  /// Inner folds of the grid search inside each hardness training fold.
  std::size_t hardness_inner_folds = 3;

  /// Trees of the open_set block's random forest.
  std::size_t open_set_trees = 100;

  /// The study blocks to run (texture, weight, categories, hardness, pairs, open_set; empty = all).
  std::vector<std::string> studies;

  std::size_t threads = 2;
  SkinProgress progress;
};

/// The protocol of recipes/skin_vibration.toml (the shipped method recipe), with its [quick] table
/// when `quick` (2 split repeats, 5-fold x 2 CV, hardness 5 x 4): the one statement of both.
SkinVibrationOptions SkinVibrationProtocol(bool quick);

/// The records of the protocol: one descriptor vector per record.
struct SkinDataset {
  /// Sliding records: full descriptor vectors (features::SkinDescriptorLength(2) = 24 values).
  std::vector<std::vector<double>> sliding;
  std::vector<std::int32_t> sliding_texture;
  std::vector<std::int32_t> sliding_weight;  ///< 0 = 500 g, 1 = 1500 g
  /// Grip records: descriptors of the total normal force (SkinForceFeatureNames()).
  std::vector<std::vector<double>> grip;
  std::vector<std::int32_t> grip_texture;
  std::vector<std::int32_t> grip_weight;
};

/// Names of the total-normal-force descriptors of a grip record, in order.
const std::vector<std::string>& SkinForceFeatureNames();
/// Descriptors of the total normal force F(t) = sum over cells and sensors of one record.
std::vector<double> SkinForceFeatures(const sim::SkinRecording& r);
/// The full skin descriptor vector of one record's accelerometers.
std::vector<double> SkinAccelDescriptors(const sim::SkinRecording& r);

/// Simulates and describes every record of the protocol (in parallel, deterministic).
SkinDataset BuildSkinDataset(const SkinVibrationOptions& options);

struct SkinTextureRow {
  std::string descriptor;
  std::size_t dim = 0;
  /// Over the split repeats: test accuracy (%), and the CV accuracy of the chosen setting (%).
  double accuracy_mean = 0.0, accuracy_sd = 0.0, cv_accuracy_mean = 0.0;
  /// The chosen (C, gamma) of each repeat.
  std::vector<double> chosen_C, chosen_gamma;
  /// Mean over test records of the probability of the predicted label (libsvm's Platt coupling).
  double mean_confidence = 0.0;
  /// Test records (over all repeats) whose one-vs-one vote differs from the probabilities' argmax
  /// (the label reported); libsvm's two rules can disagree near a boundary.
  std::size_t vote_disagreements = 0;
  double published = -1.0;          ///< Kaboli 2015, -1 where the paper gives none
  eval::ConfusionMatrix confusion;  ///< summed over repeats
};

struct SkinWeightRow {
  std::string descriptor;
  /// Per texture: test accuracy (%) mean over repeats.
  std::vector<double> accuracy;
  double mean = 0.0;
};

struct SkinCategoryRow {
  std::string texture;          ///< a texture, or "all textures"
  std::string covariance;       ///< "full" or "diagonal"
  double accuracy = 0.0;        ///< class-to-cluster (%)
  double log_likelihood = 0.0;  ///< mean per record
  /// Share of the records of each unseen weight assigned to the 1500 g category (%).
  std::vector<double> heavy_share;
};

struct SkinHardnessResult {
  double accuracy_mean = 0.0, accuracy_sd = 0.0;
  eval::ConfusionMatrix confusion;
  std::size_t folds = 0, repeats = 0;
};

struct SkinPairRow {
  int a = 0, b = 0;
  /// Class-to-cluster accuracy (%) among the records of one weight, per weight, and their mean.
  std::vector<double> per_weight;
  double accuracy = 0.0;
  /// The same with both weights pooled (the cluster may follow the weight instead).
  double pooled_accuracy = 0.0;
  double published = -1.0;
};

struct SkinVibrationResults {
  SkinVibrationOptions options;
  std::vector<std::string> textures;
  std::vector<SkinTextureRow> texture;
  std::vector<SkinWeightRow> weight;
  std::vector<SkinCategoryRow> categories;
  SkinHardnessResult hardness;
  std::vector<SkinPairRow> pairs;
  /// The CV accuracy grid (%) of the first split's search for the weight descriptor set
  /// (C-major), for the report's heatmap.
  std::vector<eval::SvmGridCell> texture_grid;
  /// The open_set block: each texture never seen in turn (docs/open_set.md).
  std::optional<OpenSetStudy> open_set;
  double seconds = 0.0;
};

SkinVibrationResults RunSkinVibrationStudies(const SkinVibrationOptions& options);
nlohmann::json ToJson(const SkinVibrationResults& r);
std::string FormatSkinVibrationTables(const SkinVibrationResults& r);
void WriteSkinVibrationHtml(const SkinVibrationResults& r, const std::filesystem::path& path);

// ---- HapMat (real data)

struct HapMatOptions {
  double window_s = 1.0;
  /// Contiguous time blocks per recording; each block is the test part of one fold.
  std::size_t blocks = 5;
  /// Windows dropped on each side of the test block (the guard against neighbours straddling).
  std::size_t guard_windows = 1;
  eval::SvmGrid grid = eval::SvmGrid::Default();
  std::uint64_t seed = 1;
  std::size_t threads = 2;
  SkinProgress progress;
};

struct HapMatRow {
  std::string sensors;  ///< "accel" or "accel+gyro"
  std::string descriptor;
  double block_accuracy = 0.0;  ///< mean over the blocks (%)
  double block_sd = 0.0;
  double shuffled_accuracy = 0.0;  ///< the same with a random stratified 5-fold split (leaky, for comparison)
};

struct HapMatResults {
  HapMatOptions options;
  std::filesystem::path dir;
  std::vector<std::string> materials;
  std::size_t windows_per_material = 0;
  double rate_hz = 0.0;
  std::vector<HapMatRow> rows;
  eval::ConfusionMatrix best_confusion;  ///< block split, the best descriptor row
  std::string best_label;
  double seconds = 0.0;
};

/// Reads <dir>/<Material>_1.csv for Fabric, Leather, Metal, Paper, Wood (header
/// time,accel_x..z,gyro_x..z,rota_x..z, 100 Hz) and runs the study. Throws std::runtime_error
/// naming file:line:column for a malformed file, a missing column, a non-finite value or a time
/// gap.
HapMatResults RunHapMatStudy(const std::filesystem::path& dir, const HapMatOptions& options);
nlohmann::json ToJson(const HapMatResults& r);
std::string FormatHapMatTables(const HapMatResults& r);
void WriteHapMatHtml(const HapMatResults& r, const std::filesystem::path& path);

}  // namespace underfoot::pipelines
