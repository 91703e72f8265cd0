#pragma once
/// Random-forest inference over a plain-data model, heap-free (Breiman 2001, "Random Forests",
/// Machine Learning 45; the trees are CART trees, Breiman et al. 1984).
///
/// A forest is one flat node array holding every tree, tree t occupying the nodes
/// [tree_roots[t], tree_roots[t + 1]) (the last tree ends at nodes.size()) with its root first.
/// An internal node sends x to `left` if x[feature] <= threshold, else to `right` (the
/// scikit-learn convention); child indices are absolute indices into the node array and always
/// greater than the parent's (so a walk always ends). A leaf has feature = kForestLeaf.
///
/// Prediction is a hard vote: each tree votes for its leaf's class, the probability of class c is
/// votes_c / num_trees, and the label is the class with the most votes, a tie going to the
/// smallest class index. (scikit-learn's RandomForestClassifier averages the leaves' class
/// distributions instead; with fully grown trees the leaves are nearly pure and the two agree
/// closely.)
///
/// The scalar type T of thresholds and queries is double (host) or float (Cortex-M4F). The
/// trainer (models/train/random_forest_train.hpp) puts every threshold on a float value, so a
/// float model built from a double one makes the same decisions on float inputs.
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

/// The `feature` of a leaf node.
inline constexpr std::int32_t kForestLeaf = -1;

/// One node of a CART tree. For a leaf only `value` matters; for an internal node `value` is the
/// majority class of its training rows (unused by prediction).
template <class T>
struct BasicForestNode {
  T threshold = 0;
  std::int32_t feature = kForestLeaf;
  std::int32_t left = -1;
  std::int32_t right = -1;
  std::int32_t value = 0;

  [[nodiscard]] constexpr bool IsLeaf() const { return feature < 0; }
};

/// A random forest as plain numbers (views over arrays owned elsewhere).
template <class T>
struct BasicForestView {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>, "forest thresholds are double or float");
  std::span<const BasicForestNode<T>> nodes;
  std::span<const std::uint32_t> tree_roots;
  std::size_t dim = 0;
  std::size_t num_classes = 0;

  [[nodiscard]] std::size_t num_trees() const { return tree_roots.size(); }
  /// One past the last node of tree t.
  [[nodiscard]] std::size_t TreeEnd(std::size_t t) const {
    return t + 1 < tree_roots.size() ? tree_roots[t + 1] : nodes.size();
  }
};
using ForestNode = BasicForestNode<double>;
using ForestNodeF32 = BasicForestNode<float>;
using ForestView = BasicForestView<double>;
using ForestViewF32 = BasicForestView<float>;

/// Checks a forest once (sizes, child order and range, feature and class indices), so that
/// prediction can run unchecked. Host code that loads files gives more detailed messages
/// (models/train/classifier.hpp).
template <class T>
core::Expected<BasicForestView<T>> ValidateForest(const BasicForestView<T>& f) {
  if (f.dim == 0) return core::Error{"forest: dim must be > 0"};
  if (f.num_classes == 0) return core::Error{"forest: num_classes must be > 0"};
  if (f.tree_roots.empty()) return core::Error{"forest: no trees"};
  if (f.tree_roots[0] != 0) return core::Error{"forest: tree_roots[0] must be 0"};
  for (std::size_t t = 0; t < f.num_trees(); ++t) {
    const std::size_t begin = f.tree_roots[t];
    const std::size_t end = f.TreeEnd(t);
    if (end <= begin || end > f.nodes.size())
      return core::Error{"forest: tree_roots must increase and stay below nodes.size()"};
    for (std::size_t i = begin; i < end; ++i) {
      const BasicForestNode<T>& n = f.nodes[i];
      if (n.value < 0 || static_cast<std::size_t>(n.value) >= f.num_classes)
        return core::Error{"forest: node value out of 0..num_classes-1"};
      if (n.IsLeaf()) continue;
      if (static_cast<std::size_t>(n.feature) >= f.dim) return core::Error{"forest: node feature out of 0..dim-1"};
      if (n.left < 0 || n.right < 0) return core::Error{"forest: child index negative"};
      const auto l = static_cast<std::size_t>(n.left);
      const auto r = static_cast<std::size_t>(n.right);
      if (l <= i || r <= i || l >= end || r >= end)
        return core::Error{"forest: child index not after its parent within its tree"};
      if (!(n.threshold == n.threshold)) return core::Error{"forest: threshold is NaN"};
    }
  }
  return f;
}

/// The leaf that tree t sends x to.
template <class T>
inline const BasicForestNode<T>& ForestLeaf(const BasicForestView<T>& f, std::size_t t, const T* x) {
  const BasicForestNode<T>* nodes = f.nodes.data();
  const BasicForestNode<T>* n = nodes + f.tree_roots[t];
  while (!n->IsLeaf()) n = nodes + (x[n->feature] <= n->threshold ? n->left : n->right);
  return *n;
}

/// Predicts the class of x (dim values) and writes the vote shares (num_classes values) into
/// proba. No allocation: the votes are counted in proba itself.
template <class T>
std::int32_t ForestPredictProba(const BasicForestView<T>& f, std::type_identity_t<std::span<const T>> x,
                                std::span<double> proba) {
  assert(x.size() == f.dim && proba.size() >= f.num_classes);
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] = 0.0;
  for (std::size_t t = 0; t < f.num_trees(); ++t)
    proba[static_cast<std::size_t>(ForestLeaf(f, t, x.data()).value)] += 1.0;
  std::size_t best = 0;
  for (std::size_t c = 1; c < f.num_classes; ++c) {
    if (proba[c] > proba[best]) best = c;  // counts are exact integers: ties go to the smaller index
  }
  const double n = static_cast<double>(f.num_trees());
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] /= n;
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models
