#pragma once
/// A single CART tree (Breiman et al. 1984; scikit-learn's DecisionTreeClassifier) grown by the
/// random-forest trainer (random_forest_train.hpp) with one tree, no bootstrap, every feature
/// tried at every split, on one thread: the same split search (Gini decrease, midpoint
/// thresholds in float, sklearn's stopping rules), not a second tree implementation.
///
/// Where it differs from sklearn's DecisionTreeClassifier(criterion="gini"):
///  - Histogram mode (max_bins > 0, default 256): a feature with more than max_bins distinct values
///    is split only at quantile bin edges; max_bins = 0 (or features with <= max_bins distinct
///    values) is exact, as sklearn.
///  - Ties: when two features (or thresholds) give exactly the same Gini decrease, the winner
///    depends on the order features are visited, drawn from SplitMix64(seed) here and from numpy's
///    RNG there; the trees then differ (with equal training fit).
///  - Probabilities: the class fractions of the training rows in the leaf (sklearn's
///    predict_proba), routed with float32 features as training saw them (so every training row
///    lands in its training leaf); the label is their argmax (ties to the smallest class), which is
///    the leaf's majority class.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "underfoot/models/train/random_forest_train.hpp"

namespace underfoot::models::train {

struct DecisionTreeParams {
  /// Largest depth (root = 0); 0 = unlimited.
  std::size_t max_depth = 0;
  /// A node with fewer rows is a leaf; >= 2.
  std::size_t min_samples_split = 2;
  /// Each child keeps at least this many rows; >= 1.
  std::size_t min_samples_leaf = 1;
  /// Quantile bins per feature (2..65536); 0 = exact splits everywhere.
  std::size_t max_bins = 256;
  /// Orders the features visited at each split (matters only for ties).
  std::uint64_t seed = 1;

  bool operator==(const DecisionTreeParams&) const = default;
};

struct DecisionTreeModel {
  /// The tree as a one-tree forest (ForestNode array, tree_roots = {0}, importances).
  RandomForestModel tree;
  /// nodes x num_classes, row-major: the class fractions of the training rows reaching each leaf
  /// (rows of internal nodes are 0).
  std::vector<double> leaf_proba;
};

/// The forest trainer's parameters for this tree.
RandomForestParams DecisionTreeForestParams(const DecisionTreeParams& params, std::size_t dim);

/// Grows the tree on row-major X (rows x dim); errors as TrainRandomForest.
DecisionTreeModel TrainDecisionTree(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                    std::span<const std::int32_t> y, std::size_t num_classes,
                                    const DecisionTreeParams& params = {});

/// The leaf x reaches (x[feature] compared in float: static_cast<float>(x[f]) <= threshold).
std::size_t DecisionTreeLeaf(const RandomForestModel& tree, std::span<const double> x);

/// Writes the leaf's class fractions into out[0..num_classes) and returns their argmax (ties to
/// the smallest class).
std::int32_t DecisionTreePredictProba(const DecisionTreeModel& model, std::span<const double> x, std::span<double> out);

}  // namespace underfoot::models::train
