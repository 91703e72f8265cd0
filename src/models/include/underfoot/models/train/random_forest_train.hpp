#pragma once
/// Host-side random-forest training (Breiman 2001, "Random Forests"): CART trees (Breiman et al.
/// 1984) grown on bootstrap samples with Gini impurity, trying max_features features chosen at
/// random without replacement at each split, as scikit-learn's RandomForestClassifier does
/// (sklearn/tree/_splitter.pyx BestSplitter, sklearn/tree/_tree.pyx DepthFirstTreeBuilder).
///
/// - Split quality: the Gini decrease w_node G_node - w_left G_left - w_right G_right with
///   G = 1 - sum_c p_c^2 over bootstrap-weighted class counts; the best split maximises it
///   (computed exactly in integers as sum_c n_Lc^2 / n_L + sum_c n_Rc^2 / n_R).
/// - Candidate thresholds: between adjacent distinct values of the node, at their midpoint (the
///   sklearn rule), computed in float and moved to the lower value if rounding reaches the upper
///   one. Training sees the features in float32, as sklearn's trees do, so every threshold is a
///   float value and a float32 model makes exactly the decisions of the double one.
/// - Histogram mode (max_bins > 0, the default 256): a feature with more than max_bins distinct
///   values is cut into max_bins quantile bins first (the edges are midpoints between the
///   adjacent distinct values nearest the 1/max_bins quantiles) and splits are searched between
///   bins; the threshold is then the bin edge. Features with at most max_bins distinct values
///   stay exact. max_bins = 0: exact everywhere, like sklearn.
/// - Features tried: sklearn's rule, max_features draws without replacement, continuing past
///   max_features only while every feature drawn so far was constant in the node.
/// - Stopping: a node is a leaf if it is pure, has fewer than min_samples_split (distinct) rows,
///   fewer than 2 min_samples_leaf rows, is at max_depth (0 = unlimited), or has no split leaving
///   min_samples_leaf rows on each side. A leaf's class is the weighted majority (ties to the
///   smallest class index). A class with no training rows is never a leaf's class.
/// - Randomness: tree t draws from SplitMix64 seeded by (seed, t) alone, and the trees are
///   concatenated in index order, so a forest depends on the seed only, never on the threads.
/// - Importances: mean decrease in impurity (sklearn feature_importances_): per tree the summed
///   weighted Gini decreases of each feature normalised to sum 1, averaged over the trees with at
///   least one split, normalised to sum 1 (all zero if no tree splits).
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "underfoot/models/random_forest.hpp"

namespace underfoot::models::train {

/// Called after each finished tree with (trees done, trees in total). Calls come from the worker
/// threads but never at the same time (they are serialised), in increasing `done` order. An
/// exception thrown by the callback stops the training and is rethrown by the trainer.
using FitProgress = std::function<void(std::size_t done, std::size_t total)>;

struct RandomForestParams {
  std::size_t num_trees = 100;
  /// Largest tree depth (root = depth 0); 0 = unlimited.
  std::size_t max_depth = 0;
  /// A node with fewer rows (distinct bootstrap rows, as sklearn counts them) is a leaf; >= 2.
  std::size_t min_samples_split = 2;
  /// Each child of a split keeps at least this many rows; >= 1.
  std::size_t min_samples_leaf = 1;
  /// Features tried per split; 0 = floor(sqrt(dim)) (sklearn 'sqrt'), at most dim.
  std::size_t max_features = 0;
  /// Grow each tree on a bootstrap sample of rows (n draws with replacement); false = all rows.
  bool bootstrap = true;
  std::uint64_t seed = 1;
  /// Worker threads; 0 = std::thread::hardware_concurrency().
  std::size_t threads = 2;
  /// Histogram mode: at most this many quantile bins per feature (2..65536); 0 = exact splits.
  std::size_t max_bins = 256;

  bool operator==(const RandomForestParams&) const = default;
};

/// A trained forest: owning arrays behind the plain-data ForestView.
struct RandomForestModel {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  std::vector<ForestNode> nodes;
  std::vector<std::uint32_t> tree_roots;
  /// Mean decrease in impurity per feature, summing to 1 (or all 0 if no tree has a split).
  std::vector<double> feature_importances;

  [[nodiscard]] ForestView View() const { return {nodes, tree_roots, dim, num_classes}; }
  /// The nodes with float thresholds (exact: training puts every threshold on a float value), for
  /// a ForestViewF32 over the same tree_roots.
  [[nodiscard]] std::vector<ForestNodeF32> NodesF32() const;
};

/// Trains a forest on the row-major X (rows x dim) with labels y in 0..num_classes-1. Throws
/// std::invalid_argument on bad input (train::ValidateFitInput) or parameters, naming them.
RandomForestModel TrainRandomForest(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                    std::span<const std::int32_t> y, std::size_t num_classes,
                                    const RandomForestParams& params = {}, const FitProgress& progress = {});

}  // namespace underfoot::models::train
