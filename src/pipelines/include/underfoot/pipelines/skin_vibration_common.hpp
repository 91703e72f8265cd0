#pragma once
/// Building blocks shared by the skin-vibration studies on the simulator and on HapMat
/// (skin_vibration.hpp): descriptor selection, stratified splits, grid search + refit + predict,
/// class-to-cluster scoring and standardised mixtures.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "underfoot/eval/svm_grid_search.hpp"
#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/models/train/gaussian_mixture.hpp"

namespace underfoot::pipelines::skin {

/// The descriptor set of that name (features::kSkinDescriptorSets); throws std::invalid_argument
/// listing the names otherwise.
const features::SkinDescriptorSet& FindSet(const std::string& name);

/// Row-major matrix of the `parts` columns of full[rows[k]] (full vectors of `arms` arms).
std::vector<double> SelectRows(const std::vector<std::vector<double>>& full, std::span<const std::size_t> rows,
                               std::size_t arms, std::uint8_t parts);
/// Row-major matrix of rows_in[rows[k]].
std::vector<double> Gather(const std::vector<std::vector<double>>& rows_in, std::span<const std::size_t> rows);
std::vector<std::int32_t> GatherLabels(std::span<const std::int32_t> y, std::span<const std::size_t> rows);

struct Split {
  std::vector<std::size_t> train, test;  ///< ascending row indices
};
/// Per class, a seeded shuffle; the first round(train_fraction * n_class) rows train.
Split StratifiedSplit(std::span<const std::int32_t> y, double train_fraction, std::uint64_t seed);

struct SvmOutcome {
  double C = 0.0, gamma = 0.0;
  double cv_accuracy = 0.0;  ///< % of the chosen cell
  std::vector<eval::SvmGridCell> grid;
  std::vector<std::int32_t> predicted;  ///< argmax of the probabilities, per test row
  std::vector<double> confidence;       ///< probability of the predicted label
  std::size_t vote_disagreements = 0;   ///< test rows where the one-vs-one vote names another class
};
/// eval::SvmGridSearch on the training rows over `assignments`, a refit with the chosen (C, gamma)
/// and Platt probabilities on all of them, and the predictions of the test rows.
SvmOutcome SearchFitPredict(std::span<const double> x_train, std::span<const std::int32_t> y_train,
                            std::span<const double> x_test, std::size_t dim, std::size_t num_classes,
                            const eval::SvmGrid& grid, const std::vector<std::vector<std::size_t>>& assignments,
                            std::uint64_t seed, std::size_t threads);

/// Class-to-cluster accuracy (%): every cluster takes the class most of its members have (ties to
/// the smaller class), and a member counts as right when its class is that one (Witten & Frank,
/// "Data Mining", the WEKA "classes to clusters" evaluation the method uses). `majority`, if given,
/// receives each cluster's class (-1 for an empty cluster).
double ClassToClusterAccuracy(std::span<const std::int32_t> truth, std::span<const std::int32_t> cluster,
                              std::size_t num_classes, std::size_t num_clusters,
                              std::vector<std::int32_t>* majority = nullptr);

/// z-scores with the fitted rows' mean and population standard deviation (a constant column: 1).
struct Standardiser {
  std::vector<double> mean, scale;
  static Standardiser Fit(std::span<const double> x, std::size_t rows, std::size_t dim);
  [[nodiscard]] std::vector<double> Apply(std::span<const double> x) const;
};

struct MixtureOutcome {
  Standardiser scaler;
  models::train::GaussianMixtureModel model;
  std::vector<std::int32_t> majority;  ///< class of each component
  double accuracy = 0.0;               ///< class-to-cluster (%)
  double log_likelihood = 0.0;         ///< mean per row, standardised space
};
/// Standardises x (unsupervised: its own rows), fits the mixture and scores it class-to-cluster.
MixtureOutcome ClusterRecords(std::span<const double> x, std::size_t rows, std::size_t dim,
                              std::span<const std::int32_t> truth, std::size_t num_classes,
                              const models::train::GaussianMixtureParams& params);

struct MeanSd {
  double mean = 0.0, sd = 0.0;  ///< population sd
};
MeanSd MeanAndSd(std::span<const double> v);

}  // namespace underfoot::pipelines::skin
