#include "underfoot/models/train/decision_tree_train.hpp"

#include <algorithm>

namespace underfoot::models::train {

RandomForestParams DecisionTreeForestParams(const DecisionTreeParams& p, std::size_t dim) {
  RandomForestParams f;
  f.num_trees = 1;
  f.max_depth = p.max_depth;
  f.min_samples_split = p.min_samples_split;
  f.min_samples_leaf = p.min_samples_leaf;
  f.max_features = dim;  // every feature at every split
  f.bootstrap = false;
  f.seed = p.seed;
  f.threads = 1;
  f.max_bins = p.max_bins;
  return f;
}

std::size_t DecisionTreeLeaf(const RandomForestModel& tree, std::span<const double> x) {
  std::size_t i = 0;
  while (!tree.nodes[i].IsLeaf()) {
    const ForestNode& n = tree.nodes[i];
    const auto f = static_cast<std::size_t>(n.feature);
    // Thresholds are float values; training compared the float32 feature (as sklearn does).
    i = static_cast<std::size_t>(static_cast<float>(x[f]) <= static_cast<float>(n.threshold) ? n.left : n.right);
  }
  return i;
}

DecisionTreeModel TrainDecisionTree(std::span<const double> X, std::size_t rows, std::size_t dim,
                                    std::span<const std::int32_t> y, std::size_t num_classes,
                                    const DecisionTreeParams& params) {
  DecisionTreeModel m;
  m.tree = TrainRandomForest(X, rows, dim, y, num_classes, DecisionTreeForestParams(params, dim));
  const std::size_t k = num_classes;
  std::vector<double> counts(m.tree.nodes.size() * k, 0.0);
  std::vector<double> totals(m.tree.nodes.size(), 0.0);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t leaf = DecisionTreeLeaf(m.tree, X.subspan(r * dim, dim));
    counts[leaf * k + static_cast<std::size_t>(y[r])] += 1.0;
    totals[leaf] += 1.0;
  }
  for (std::size_t i = 0; i < m.tree.nodes.size(); ++i) {
    if (totals[i] > 0.0) {
      for (std::size_t c = 0; c < k; ++c) counts[i * k + c] /= totals[i];
    } else if (m.tree.nodes[i].IsLeaf()) {
      counts[i * k + static_cast<std::size_t>(m.tree.nodes[i].value)] = 1.0;  // (cannot happen: every leaf holds a row)
    }
  }
  m.leaf_proba = std::move(counts);
  return m;
}

std::int32_t DecisionTreePredictProba(const DecisionTreeModel& m, std::span<const double> x, std::span<double> out) {
  const std::size_t k = m.tree.num_classes;
  const std::size_t leaf = DecisionTreeLeaf(m.tree, x);
  std::size_t best = 0;
  for (std::size_t c = 0; c < k; ++c) {
    out[c] = m.leaf_proba[leaf * k + c];
    if (out[c] > out[best]) best = c;
  }
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models::train
