#pragma once
/// Builds the microcontroller layout of a trained random forest (models/compact_forest.hpp,
/// issue 7): internal nodes only, every leaf replaced by the shared leaf of its class, indices
/// relative to each tree, thresholds in float and, optionally, in int16 fixed point.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "underfoot/models/compact_forest.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace underfoot::models::train {

struct CompactForest {
  std::size_t dim = 0, num_classes = 0;
  std::vector<CompactForestNode<float>> nodes_f32;
  std::vector<CompactForestNode<std::int16_t>> nodes_i16;  ///< the same nodes, thresholds quantised
  std::vector<std::uint32_t> tree_offset;
  std::vector<std::int16_t> tree_root;
  std::vector<float> quant_offset, quant_scale;     ///< per feature, for nodes_i16
  std::size_t source_nodes = 0, source_leaves = 0;  ///< of the forest it was built from

  [[nodiscard]] CompactForestView<float> ViewF32() const {
    return {nodes_f32, tree_offset, tree_root, dim, num_classes, {}, {}};
  }
  [[nodiscard]] CompactForestView<std::int16_t> ViewI16() const {
    return {nodes_i16, tree_offset, tree_root, dim, num_classes, quant_offset, quant_scale};
  }
  /// x quantised for ViewI16 (dim values).
  [[nodiscard]] std::vector<std::int16_t> Quantise(const std::vector<float>& x) const;
};

/// The compact layout of `forest` (validated). Quantisation of feature j maps the range of its
/// thresholds [lo, hi] onto -30000..30000 (a feature with one threshold t: the step |t| / 30000,
/// or 1 / 30000 for t = 0; a feature no node splits on: offset 0, scale 1). Throws
/// std::invalid_argument naming the tree if one tree holds more than 32767 internal nodes, or if
/// dim or the number of classes exceeds 32767.
CompactForest BuildCompactForest(const RandomForestModel& forest);

}  // namespace underfoot::models::train
