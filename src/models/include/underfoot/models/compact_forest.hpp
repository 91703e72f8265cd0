#pragma once
/// Random-forest inference in the microcontroller layout that `underfoot export` writes (issue 7,
/// docs/mcu.md), heap-free: the same trees and the same hard vote as models/random_forest.hpp
/// (Breiman 2001; CART trees), with the leaves taken out of the node array.
///
/// Layout. Only internal nodes are stored. A child reference c (left, right, or a tree's root) is
///   c >= 0: internal node c of the same tree, counted from the tree's first node (tree_offset[t]);
///   c <  0: the leaf voting for class -c - 1.
/// So all the leaves of one class, in every tree, are one shared leaf that costs no storage (the
/// layout of emlearn's trees, Nordby 2019, where identical leaves are de-duplicated). A tree that
/// is a single leaf has a negative root. Indices are 16-bit, relative to the tree: a tree may hold
/// up to 32767 internal nodes whatever the forest's size.
///
/// Scalars. T is float (thresholds and features as the host's float model: the trainer puts every
/// threshold on a float value, so float decisions equal the double forest's on float inputs) or
/// std::int16_t (fixed point): feature j is quantised as
///   q_j(x) = clamp(floor((x - offset_j) * scale_j), -32768, 32767)
/// and a threshold t as q_j(t), computed in float on both sides. The decision x <= t becomes
/// q_j(x) <= q_j(t): it is exact except when x and t fall in the same quantisation step with x > t
/// (a step is 1 / scale_j wide; the export reports how often that changes a label).
///
/// Probabilities are the vote shares votes_c / num_trees; the label is the class with the most
/// votes, a tie going to the smallest index (as ForestPredictProba).
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

template <class T>
struct CompactForestNode {
  T threshold = 0;
  std::int16_t feature = 0;
  std::int16_t left = -1;
  std::int16_t right = -1;
};

/// The class a negative child reference votes for.
constexpr std::int32_t CompactLeafClass(std::int32_t child) { return -child - 1; }
/// The reference to the shared leaf of class c.
constexpr std::int16_t CompactLeafRef(std::int32_t c) { return static_cast<std::int16_t>(-c - 1); }

template <class T>
struct CompactForestView {
  static_assert(std::is_same_v<T, float> || std::is_same_v<T, std::int16_t>,
                "compact forests hold float or int16 thresholds");
  std::span<const CompactForestNode<T>> nodes;
  /// First node of each tree, and its root reference (0, or a leaf reference for a one-leaf tree).
  std::span<const std::uint32_t> tree_offset;
  std::span<const std::int16_t> tree_root;
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  /// int16 only: per-feature quantisation, dim values each.
  std::span<const float> quant_offset;
  std::span<const float> quant_scale;
  [[nodiscard]] std::size_t num_trees() const { return tree_offset.size(); }
  [[nodiscard]] std::size_t TreeEnd(std::size_t t) const {
    return t + 1 < tree_offset.size() ? tree_offset[t + 1] : nodes.size();
  }
};

/// q_j(x) of the file comment (float arithmetic, as on the device). NaN maps to the lowest value.
inline std::int16_t QuantiseForestFeature(float x, float offset, float scale) {
  const float v = std::floor((x - offset) * scale);
  if (!(v > -32768.0F)) return -32768;
  if (v >= 32767.0F) return 32767;
  return static_cast<std::int16_t>(v);
}

/// Checks a compact forest once (sizes, references inside their tree and after their parent,
/// feature and class indices, quantisation), so that prediction can run unchecked.
template <class T>
core::Expected<CompactForestView<T>> ValidateCompactForest(const CompactForestView<T>& f) {
  if (f.dim == 0 || f.dim > 32767) return core::Error{"compact forest: dim must be in 1..32767"};
  if (f.num_classes == 0 || f.num_classes > 32767)
    return core::Error{"compact forest: num_classes must be in 1..32767"};
  if (f.tree_offset.empty()) return core::Error{"compact forest: no trees"};
  if (f.tree_root.size() != f.tree_offset.size()) return core::Error{"compact forest: one root per tree"};
  if constexpr (std::is_same_v<T, std::int16_t>) {
    if (f.quant_offset.size() != f.dim || f.quant_scale.size() != f.dim)
      return core::Error{"compact forest: int16 thresholds need dim quantisation offsets and scales"};
    for (std::size_t j = 0; j < f.dim; ++j)
      if (!std::isfinite(f.quant_offset[j]) || !(f.quant_scale[j] > 0.0F) || !std::isfinite(f.quant_scale[j]))
        return core::Error{"compact forest: quantisation offsets must be finite and scales > 0"};
  }
  const auto check_ref = [&](std::int32_t ref, std::size_t parent_local, std::size_t tree_size, bool is_root) -> bool {
    if (ref < 0) return static_cast<std::size_t>(CompactLeafClass(ref)) < f.num_classes;
    const auto local = static_cast<std::size_t>(ref);
    if (is_root) return local == 0 && tree_size > 0;
    return local > parent_local && local < tree_size;
  };
  for (std::size_t t = 0; t < f.num_trees(); ++t) {
    const std::size_t begin = f.tree_offset[t];
    const std::size_t end = f.TreeEnd(t);
    if (t == 0 && begin != 0) return core::Error{"compact forest: tree_offset[0] must be 0"};
    if (end < begin || end > f.nodes.size() || end - begin > 32767)
      return core::Error{
          "compact forest: tree offsets must not decrease, stay within the nodes and hold <= 32767 nodes a tree"};
    const std::size_t size = end - begin;
    if (!check_ref(f.tree_root[t], 0, size, true))
      return core::Error{"compact forest: a tree root is neither node 0 nor a leaf of a known class"};
    if (f.tree_root[t] < 0 && size != 0) return core::Error{"compact forest: a one-leaf tree must hold no nodes"};
    for (std::size_t i = 0; i < size; ++i) {
      const CompactForestNode<T>& n = f.nodes[begin + i];
      if (n.feature < 0 || static_cast<std::size_t>(n.feature) >= f.dim)
        return core::Error{"compact forest: node feature out of 0..dim-1"};
      if (!check_ref(n.left, i, size, false) || !check_ref(n.right, i, size, false))
        return core::Error{"compact forest: a child is neither a later node of its tree nor a leaf of a known class"};
      if constexpr (std::is_same_v<T, float>) {
        if (!(n.threshold == n.threshold)) return core::Error{"compact forest: threshold is NaN"};
      }
    }
  }
  return f;
}

/// The class tree t votes for; x holds dim values (already quantised for int16).
template <class T>
inline std::int32_t CompactForestVote(const CompactForestView<T>& f, std::size_t t, const T* x) {
  const CompactForestNode<T>* tree = f.nodes.data() + f.tree_offset[t];
  std::int32_t ref = f.tree_root[t];
  while (ref >= 0) {
    const CompactForestNode<T>& n = tree[ref];
    ref = x[n.feature] <= n.threshold ? n.left : n.right;
  }
  return CompactLeafClass(ref);
}

/// The vote of tree t on double features against float thresholds: the comparison the host forest
/// makes (its thresholds are float values, models/train/random_forest_train.hpp), so the votes are
/// the host's on the host's own features (the recipe front end computes them in double).
inline std::int32_t CompactForestVoteWide(const CompactForestView<float>& f, std::size_t t, const double* x) {
  const CompactForestNode<float>* tree = f.nodes.data() + f.tree_offset[t];
  std::int32_t ref = f.tree_root[t];
  while (ref >= 0) {
    const CompactForestNode<float>& n = tree[ref];
    ref = x[n.feature] <= static_cast<double>(n.threshold) ? n.left : n.right;
  }
  return CompactLeafClass(ref);
}

/// CompactForestPredictProba on double features (CompactForestVoteWide).
template <class P>
std::int32_t CompactForestPredictProbaWide(const CompactForestView<float>& f, std::span<const double> x,
                                           std::span<P> proba) {
  assert(x.size() == f.dim && proba.size() >= f.num_classes);
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] = 0;
  for (std::size_t t = 0; t < f.num_trees(); ++t)
    proba[static_cast<std::size_t>(CompactForestVoteWide(f, t, x.data()))] += 1;
  std::size_t best = 0;
  for (std::size_t c = 1; c < f.num_classes; ++c)
    if (proba[c] > proba[best]) best = c;
  const auto n = static_cast<P>(f.num_trees());
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] /= n;
  return static_cast<std::int32_t>(best);
}

/// Predicts the class of x (dim values, quantised for int16) and writes the vote shares
/// (num_classes values) into proba. No allocation: the votes are counted in proba itself.
template <class T, class P>
std::int32_t CompactForestPredictProba(const CompactForestView<T>& f, std::type_identity_t<std::span<const T>> x,
                                       std::span<P> proba) {
  assert(x.size() == f.dim && proba.size() >= f.num_classes);
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] = 0;
  for (std::size_t t = 0; t < f.num_trees(); ++t)
    proba[static_cast<std::size_t>(CompactForestVote(f, t, x.data()))] += 1;
  std::size_t best = 0;
  for (std::size_t c = 1; c < f.num_classes; ++c)
    if (proba[c] > proba[best]) best = c;  // exact integer counts: ties go to the smaller index
  const auto n = static_cast<P>(f.num_trees());
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] /= n;
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models
