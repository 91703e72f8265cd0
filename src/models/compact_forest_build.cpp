#include "underfoot/models/train/compact_forest_build.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace underfoot::models::train {

std::vector<std::int16_t> CompactForest::Quantise(const std::vector<float>& x) const {
  if (x.size() != dim)
    throw std::invalid_argument(fmt::format("compact forest: {} features given, the model takes {}", x.size(), dim));
  std::vector<std::int16_t> q(dim);
  for (std::size_t j = 0; j < dim; ++j) q[j] = QuantiseForestFeature(x[j], quant_offset[j], quant_scale[j]);
  return q;
}

CompactForest BuildCompactForest(const RandomForestModel& forest) {
  const auto valid = ValidateForest(forest.View());
  if (!valid) throw std::invalid_argument(valid.error().message);
  if (forest.dim > 32767 || forest.num_classes > 32767)
    throw std::invalid_argument("compact forest: dim and the number of classes must be <= 32767");
  CompactForest c;
  c.dim = forest.dim;
  c.num_classes = forest.num_classes;
  c.source_nodes = forest.nodes.size();
  const ForestView view = forest.View();
  // Thresholds per feature (for the quantisation), as the float the device compares with.
  std::vector<float> lo(c.dim, std::numeric_limits<float>::infinity()),
      hi(c.dim, -std::numeric_limits<float>::infinity());
  std::vector<std::int32_t> local(forest.nodes.size(), -1);
  for (std::size_t t = 0; t < view.num_trees(); ++t) {
    const std::size_t begin = view.tree_roots[t], end = view.TreeEnd(t);
    std::size_t count = 0;
    for (std::size_t i = begin; i < end; ++i) {
      if (forest.nodes[i].IsLeaf()) {
        ++c.source_leaves;
        continue;
      }
      local[i] = static_cast<std::int32_t>(count++);
    }
    if (count > 32767)
      throw std::invalid_argument(
          fmt::format("compact forest: tree {} has {} internal nodes (at most 32767)", t, count));
    c.tree_offset.push_back(static_cast<std::uint32_t>(c.nodes_f32.size()));
    const auto ref = [&](std::size_t i) -> std::int16_t {
      const ForestNode& n = forest.nodes[i];
      return n.IsLeaf() ? CompactLeafRef(n.value) : static_cast<std::int16_t>(local[i]);
    };
    c.tree_root.push_back(ref(begin));
    for (std::size_t i = begin; i < end; ++i) {
      const ForestNode& n = forest.nodes[i];
      if (n.IsLeaf()) continue;
      CompactForestNode<float> f;
      f.threshold = static_cast<float>(n.threshold);
      f.feature = static_cast<std::int16_t>(n.feature);
      f.left = ref(static_cast<std::size_t>(n.left));
      f.right = ref(static_cast<std::size_t>(n.right));
      c.nodes_f32.push_back(f);
      const auto j = static_cast<std::size_t>(n.feature);
      lo[j] = std::min(lo[j], f.threshold);
      hi[j] = std::max(hi[j], f.threshold);
    }
  }
  c.quant_offset.assign(c.dim, 0.0F);
  c.quant_scale.assign(c.dim, 1.0F);
  constexpr float kHalfRange = 30000.0F;
  for (std::size_t j = 0; j < c.dim; ++j) {
    if (!(lo[j] <= hi[j])) continue;  // no split on this feature
    const float mid = lo[j] + (hi[j] - lo[j]) / 2.0F;
    const float half = (hi[j] - lo[j]) / 2.0F;
    const float step_range = half > 0.0F ? half : (std::fabs(mid) > 0.0F ? std::fabs(mid) : 1.0F);
    c.quant_offset[j] = mid;
    c.quant_scale[j] = kHalfRange / step_range;
  }
  c.nodes_i16.reserve(c.nodes_f32.size());
  for (const auto& f : c.nodes_f32) {
    const auto j = static_cast<std::size_t>(f.feature);
    c.nodes_i16.push_back(
        {QuantiseForestFeature(f.threshold, c.quant_offset[j], c.quant_scale[j]), f.feature, f.left, f.right});
  }
  const auto v32 = ValidateCompactForest(c.ViewF32());
  if (!v32) throw std::logic_error(v32.error().message);
  const auto v16 = ValidateCompactForest(c.ViewI16());
  if (!v16) throw std::logic_error(v16.error().message);
  return c;
}

}  // namespace underfoot::models::train
