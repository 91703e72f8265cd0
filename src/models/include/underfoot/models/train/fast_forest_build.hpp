#pragma once
/// Builds the fast layout of a random forest (models/fast_forest.hpp, issue 26) on the host.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/random_forest.hpp"

namespace underfoot::models::train {

/// The owning arrays behind a FastForestView.
struct FastForestStorage {
  std::vector<FastForestNode> nodes;
  std::vector<std::uint8_t> node_class;
  std::vector<std::uint32_t> tree_offset;
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  [[nodiscard]] FastForestView View() const { return {nodes, node_class, tree_offset, dim, num_classes}; }
  /// Bytes of the arrays a device holds (nodes, classes, offsets).
  [[nodiscard]] std::size_t Bytes() const {
    return nodes.size() * sizeof(FastForestNode) + node_class.size() + tree_offset.size() * sizeof(std::uint32_t);
  }
};

/// The fast layout of `forest` (ValidateForest must have passed): each tree's nodes depth first, left
/// subtree first, the trees in their order.
/// Throws std::invalid_argument, naming the tree or the node, if a threshold is not a float32 value
/// (float decisions would then differ from the double forest's), or if the forest exceeds the layout's
/// bounds (kFastForestMaxDim features, kFastForestMaxClasses classes, 65535 nodes or depth
/// kFastForestMaxDepth a tree).
FastForestStorage BuildFastForest(const ForestView& forest);

}  // namespace underfoot::models::train
