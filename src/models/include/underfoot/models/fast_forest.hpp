#pragma once
/// Random-forest inference in a layout made for speed (issue 26, docs/models.md "Fast forest"): the
/// same trees, the same decisions, the same hard vote and so the same labels and probabilities, bit for
/// bit, as ForestPredictProba (models/random_forest.hpp; Breiman 2001, CART trees), heap-free.
///
/// Thresholds in float32. Every threshold of an Underfoot forest is a float32 value (the trainer puts
/// it there, models/train/random_forest_train.hpp; bench/sklearn_forest.py does the same for a
/// scikit-learn forest; BuildFastForest refuses a forest where one is not), so a node keeps it in 4
/// bytes, and the walk widens it to the query's type: on double queries each decision x <= t is the
/// double forest's exactly, on float queries the float32 forest's (a conversion float -> double is
/// exact). (Rounding the query to float32 instead, towards +infinity, would keep the decisions too,
/// but cost more per query than the widening on the nodes one walk visits: measured slower for 10
/// trees.)
///
/// Layout. Each tree's nodes in depth-first order (a node's left child is the next node), 8 bytes a
/// node: the float32 threshold, the feature (uint16) and the right child (uint16, counted from the
/// tree's first node); a leaf's feature is dim (and its right child itself). The nodes' classes are a
/// separate byte-wide array, read once a tree. 8 bytes instead of the 24 of a ForestNode<double>:
/// 100 full-depth trees of the impact-pad features (11432 nodes) take 89 KiB of nodes (101 KiB with the
/// classes and tree offsets) instead of 268 KiB.
///
/// Walk. One tree after the other, and the direction is a branch, not a select: going left needs no
/// load (the next node), and on rows that follow each other, as a robot's impacts do, the branches are
/// predicted, so the walk runs ahead of its loads. Measured (docs/models.md), walking 16 trees in
/// lockstep without branches was slower on that data (1.4x ForestPredictProba's time), the branchy
/// walk over this layout faster.
#include <algorithm>
#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"
#include "underfoot/models/random_forest.hpp"

/// The walk keeps its branches: GCC's if-conversion would turn the direction into a select, which waits
/// for every load.
#if defined(__GNUC__) && !defined(__clang__)
#define UNDERFOOT_FOREST_BRANCHES __attribute__((optimize("no-if-conversion", "no-if-conversion2")))
#else
#define UNDERFOOT_FOREST_BRANCHES
#endif

namespace underfoot::models {

/// Largest number of features.
inline constexpr std::size_t kFastForestMaxDim = 1024;
/// Largest number of classes (a leaf's class is one byte).
inline constexpr std::size_t kFastForestMaxClasses = 256;
/// Largest number of nodes a tree (16-bit child references).
inline constexpr std::size_t kFastForestMaxTreeNodes = 65535;
/// Largest tree depth (the validation's stack).
inline constexpr std::size_t kFastForestMaxDepth = 256;

struct FastForestNode {
  float threshold = 0;
  std::uint16_t feature = 0;
  /// The right child, counted from the tree's first node; a leaf's is itself.
  std::uint16_t right = 0;
};
static_assert(sizeof(FastForestNode) == 8);

/// A fast forest as plain numbers (views over arrays owned elsewhere: train::FastForestStorage on the
/// host, models/train/fast_forest_build.hpp; a constexpr header on a microcontroller).
struct FastForestView {
  /// Every tree's nodes, tree by tree in the order of tree_offset.
  std::span<const FastForestNode> nodes;
  /// The class of each node (only leaves' are read), nodes.size() values.
  std::span<const std::uint8_t> node_class;
  /// First node of each tree.
  std::span<const std::uint32_t> tree_offset;
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  [[nodiscard]] std::size_t num_trees() const { return tree_offset.size(); }
};

/// Checks a fast forest once (sizes, features, classes, each tree a proper depth-first tree), so that
/// prediction can run unchecked. Heap-free:
/// the walk over each tree keeps its pending right children in a stack of kFastForestMaxDepth.
inline core::Expected<FastForestView> ValidateFastForest(const FastForestView& f) {
  if (f.dim == 0 || f.dim > kFastForestMaxDim) return core::Error{"fast forest: dim must be in 1..kFastForestMaxDim"};
  if (f.num_classes == 0 || f.num_classes > kFastForestMaxClasses)
    return core::Error{"fast forest: num_classes must be in 1..kFastForestMaxClasses"};
  if (f.tree_offset.empty()) return core::Error{"fast forest: no trees"};
  if (f.node_class.size() != f.nodes.size()) return core::Error{"fast forest: one class per node"};
  if (f.tree_offset[0] != 0) return core::Error{"fast forest: tree_offset[0] must be 0"};
  struct Pending {  // a right child still to visit, and its depth
    std::uint16_t node, depth;
  };
  std::array<Pending, kFastForestMaxDepth> stack{};
  for (std::size_t t = 0; t < f.num_trees(); ++t) {
    const std::size_t begin = f.tree_offset[t];
    const std::size_t end = t + 1 < f.num_trees() ? f.tree_offset[t + 1] : f.nodes.size();
    if (end <= begin || end > f.nodes.size() || end - begin > kFastForestMaxTreeNodes)
      return core::Error{"fast forest: tree offsets must increase, stay within the nodes and hold <= 65535 nodes"};
    const std::size_t size = end - begin;
    // Depth-first from the root: node i + 1 must be the left child of an internal node i, or the
    // pending right child on top of the stack after a leaf, so every node is reached once, in order.
    std::size_t pending = 0, depth = 0;
    for (std::size_t i = 0;;) {
      const FastForestNode& n = f.nodes[begin + i];
      if (f.node_class[begin + i] >= f.num_classes) return core::Error{"fast forest: node class out of range"};
      if (n.feature > f.dim) return core::Error{"fast forest: node feature out of 0..dim"};
      if (n.feature == f.dim) {  // a leaf
        if (n.right != i || !(n.threshold == 0.0F)) return core::Error{"fast forest: a leaf must refer to itself"};
        if (pending == 0) {
          if (i + 1 != size) return core::Error{"fast forest: a tree holds nodes its root does not reach"};
          break;
        }
        --pending;
        if (stack[pending].node != i + 1) return core::Error{"fast forest: nodes are not in depth-first order"};
        depth = stack[pending].depth;
        ++i;
        continue;
      }
      if (!(n.threshold == n.threshold)) return core::Error{"fast forest: threshold is NaN"};
      if (i + 1 >= size || n.right <= i + 1 || n.right >= size)
        return core::Error{"fast forest: a child is not a later node of its tree"};
      if (pending == stack.size() || depth + 1 >= kFastForestMaxDepth)
        return core::Error{"fast forest: a tree is deeper than kFastForestMaxDepth"};
      stack[pending++] = Pending{n.right, static_cast<std::uint16_t>(depth + 1)};
      ++depth;
      ++i;
    }
  }
  return f;
}

namespace detail {

/// Adds the vote of every tree for the query q (dim values, double or float) to votes; a node's float
/// threshold is widened to the query's type, exactly. The direction is a
/// branch, not a select (if-conversion is off here): on rows that follow each other, as a robot's
/// do, the branches are predicted and the walk runs ahead of its loads (docs/models.md).
template <class Q, class P>
UNDERFOOT_FOREST_BRANCHES inline void FastForestVote(const FastForestView& f, const Q* q, P* votes) {
  const FastForestNode* nodes = f.nodes.data();
  const std::uint8_t* cls = f.node_class.data();
  const std::uint32_t* offset = f.tree_offset.data();
  const std::size_t trees = f.num_trees();
  const std::uint16_t leaf = static_cast<std::uint16_t>(f.dim);
  for (std::size_t t = 0; t < trees; ++t) {
    const FastForestNode* tree = nodes + offset[t];
    std::uint32_t at = 0;
    for (;;) {
      const FastForestNode n = tree[at];
      if (n.feature == leaf) break;
      if (q[n.feature] <= static_cast<Q>(n.threshold))
        at = at + 1;
      else
        at = n.right;
    }
    votes[cls[offset[t] + at]] += 1;
  }
}

template <class P>
inline std::int32_t FinishVotes(std::size_t num_classes, std::size_t num_trees, P* proba) {
  std::size_t best = 0;
  for (std::size_t c = 1; c < num_classes; ++c)
    if (proba[c] > proba[best]) best = c;  // exact integer counts: ties go to the smaller index
  const auto n = static_cast<P>(num_trees);
  for (std::size_t c = 0; c < num_classes; ++c) proba[c] /= n;
  return static_cast<std::int32_t>(best);
}

}  // namespace detail

/// Predicts the class of x (dim values) and writes the vote shares (num_classes values) into proba:
/// the label and the probabilities of ForestPredictProba on the forest it was built from, bit for bit.
/// No allocation.
template <class P = double>
std::int32_t FastForestPredictProba(const FastForestView& f, std::span<const double> x,
                                    std::type_identity_t<std::span<P>> proba) {
  assert(x.size() == f.dim && proba.size() >= f.num_classes);
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] = 0;
  detail::FastForestVote(f, x.data(), proba.data());
  return detail::FinishVotes(f.num_classes, f.num_trees(), proba.data());
}

/// The same on float features (a microcontroller's, or the host's float32 path): the labels and
/// probabilities of ForestPredictProba on the forest's float32 copy (ForestViewF32).
template <class P = double>
std::int32_t FastForestPredictProba(const FastForestView& f, std::span<const float> x,
                                    std::type_identity_t<std::span<P>> proba) {
  assert(x.size() == f.dim && proba.size() >= f.num_classes);
  for (std::size_t c = 0; c < f.num_classes; ++c) proba[c] = 0;
  detail::FastForestVote(f, x.data(), proba.data());
  return detail::FinishVotes(f.num_classes, f.num_trees(), proba.data());
}

/// Batch prediction: rows rows of x (row-major, rows x dim) into proba (rows x num_classes) and, if
/// given, labels (rows values); each row exactly as FastForestPredictProba. No allocation.
template <class P = double>
void FastForestPredictProbaBatch(const FastForestView& f, std::span<const double> x, std::size_t rows,
                                 std::type_identity_t<std::span<P>> proba, std::span<std::int32_t> labels = {}) {
  assert(x.size() >= rows * f.dim && proba.size() >= rows * f.num_classes);
  assert(labels.empty() || labels.size() >= rows);
  for (std::size_t r = 0; r < rows; ++r) {
    const std::int32_t label =
        FastForestPredictProba<P>(f, x.subspan(r * f.dim, f.dim), proba.subspan(r * f.num_classes, f.num_classes));
    if (!labels.empty()) labels[r] = label;
  }
}

}  // namespace underfoot::models
