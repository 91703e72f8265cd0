#include "underfoot/models/train/fast_forest_build.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <stdexcept>

namespace underfoot::models::train {

namespace {

/// Appends the subtree of source node `at` depth first (left subtree right after its node), with
/// child references counted from the tree's first stored node `first`.
void AppendSubtree(const ForestView& f, std::size_t tree, std::size_t at, std::size_t depth, std::size_t first,
                   FastForestStorage& out) {
  const ForestNode& n = f.nodes[at];
  const std::size_t local = out.nodes.size() - first;
  if (local >= kFastForestMaxTreeNodes)
    throw std::invalid_argument(
        fmt::format("fast forest: tree {} holds more than {} nodes", tree, kFastForestMaxTreeNodes));
  if (depth >= kFastForestMaxDepth)
    throw std::invalid_argument(fmt::format("fast forest: tree {} is deeper than {}", tree, kFastForestMaxDepth - 1));
  out.node_class.push_back(static_cast<std::uint8_t>(n.value));
  if (n.IsLeaf()) {
    out.nodes.push_back({0.0F, static_cast<std::uint16_t>(f.dim), static_cast<std::uint16_t>(local)});
    return;
  }
  const auto t = static_cast<float>(n.threshold);
  if (static_cast<double>(t) != n.threshold)
    throw std::invalid_argument(
        fmt::format("fast forest: tree {}, node {}: threshold {} is not a float32 value (float decisions would differ)",
                    tree, at, n.threshold));
  out.nodes.push_back({t, static_cast<std::uint16_t>(n.feature), 0});
  AppendSubtree(f, tree, static_cast<std::size_t>(n.left), depth + 1, first, out);
  const std::size_t right_local = out.nodes.size() - first;
  out.nodes[first + local].right = static_cast<std::uint16_t>(right_local);
  AppendSubtree(f, tree, static_cast<std::size_t>(n.right), depth + 1, first, out);
}

}  // namespace

FastForestStorage BuildFastForest(const ForestView& f) {
  if (f.dim > kFastForestMaxDim)
    throw std::invalid_argument(fmt::format("fast forest: {} features, at most {}", f.dim, kFastForestMaxDim));
  if (f.num_classes > kFastForestMaxClasses)
    throw std::invalid_argument(
        fmt::format("fast forest: {} classes, at most {}", f.num_classes, kFastForestMaxClasses));
  FastForestStorage out;
  out.dim = f.dim;
  out.num_classes = f.num_classes;
  out.nodes.reserve(f.nodes.size());
  out.node_class.reserve(f.nodes.size());
  for (std::size_t t = 0; t < f.num_trees(); ++t) {
    const std::size_t first = out.nodes.size();
    out.tree_offset.push_back(static_cast<std::uint32_t>(first));
    AppendSubtree(f, t, f.tree_roots[t], 0, first, out);
  }
  return out;
}

}  // namespace underfoot::models::train
