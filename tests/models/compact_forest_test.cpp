// The microcontroller's forest layout (models/compact_forest.hpp, models/train/compact_forest_build.hpp):
// a hand-checked compaction (shared leaves, relative indices, one-leaf trees), the same votes as
// the host forest on every row of a trained one (float), the int16 fixed point's exactness away
// from the thresholds, and validation of damaged layouts.
#include "underfoot/models/compact_forest.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/compact_forest_build.hpp"

namespace underfoot::models {
namespace {

using train::BuildCompactForest;
using train::RandomForestModel;

// The hand-built forest of random_forest_test: tree 0: x0 <= 0.5 ? 2 : 1; tree 1: x1 <= 0 ? 1 : 0;
// tree 2: a single leaf of class 0. Compact: tree 0 = node 0 {x0, 0.5, leaf 2, leaf 1}, tree 1 =
// node 1 {x1, 0, leaf 1, leaf 0}, tree 2 = no node, root = leaf 0.
RandomForestModel HandForest() {
  RandomForestModel m;
  m.dim = 2;
  m.num_classes = 3;
  m.nodes = {{0.5, 0, 1, 2, 0},           {0, kForestLeaf, -1, -1, 2}, {0, kForestLeaf, -1, -1, 1}, {0, 1, 4, 5, 0},
             {0, kForestLeaf, -1, -1, 1}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 0}};
  m.tree_roots = {0, 3, 6};
  return m;
}

TEST(CompactForest, HandBuiltLayoutSharesTheLeaves) {
  const auto c = BuildCompactForest(HandForest());
  ASSERT_EQ(c.nodes_f32.size(), 2U);  // 7 nodes, 5 of them leaves
  EXPECT_EQ(c.source_nodes, 7U);
  EXPECT_EQ(c.source_leaves, 5U);
  EXPECT_EQ(c.tree_offset, (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(c.tree_root, (std::vector<std::int16_t>{0, 0, CompactLeafRef(0)}));
  EXPECT_EQ(c.nodes_f32[0].feature, 0);
  EXPECT_EQ(c.nodes_f32[0].threshold, 0.5F);
  EXPECT_EQ(c.nodes_f32[0].left, CompactLeafRef(2));
  EXPECT_EQ(c.nodes_f32[0].right, CompactLeafRef(1));
  EXPECT_EQ(c.nodes_f32[1].left, CompactLeafRef(1));
  EXPECT_EQ(c.nodes_f32[1].right, CompactLeafRef(0));
  EXPECT_EQ(CompactLeafClass(CompactLeafRef(2)), 2);
  // The votes of random_forest_test's hand computation.
  std::array<float, 3> p{};
  const std::array<float, 2> a = {0, 1}, b = {1, -1}, tie = {0, -1};
  EXPECT_EQ((CompactForestPredictProba<float, float>(c.ViewF32(), a, p)), 0);
  EXPECT_FLOAT_EQ(p[0], 2.0F / 3.0F);
  EXPECT_FLOAT_EQ(p[2], 1.0F / 3.0F);
  EXPECT_EQ((CompactForestPredictProba<float, float>(c.ViewF32(), b, p)), 1);
  EXPECT_FLOAT_EQ(p[1], 2.0F / 3.0F);
  EXPECT_EQ((CompactForestPredictProba<float, float>(c.ViewF32(), tie, p)), 0);  // three-way tie
  // Feature 0 has one threshold, 0.5: the step is 0.5 / 30000; feature 1's is 0 -> 1 / 30000.
  EXPECT_FLOAT_EQ(c.quant_offset[0], 0.5F);
  EXPECT_FLOAT_EQ(c.quant_scale[0], 60000.0F);
  EXPECT_FLOAT_EQ(c.quant_scale[1], 30000.0F);
  EXPECT_EQ(c.nodes_i16[0].threshold, 0);
  const auto qa = c.Quantise({0.0F, 1.0F});
  EXPECT_EQ((CompactForestPredictProba<std::int16_t, float>(c.ViewI16(), qa, p)), 0);
  const auto qb = c.Quantise({1.0F, -1.0F});
  EXPECT_EQ((CompactForestPredictProba<std::int16_t, float>(c.ViewI16(), qb, p)), 1);
}

TEST(CompactForest, TrainedForestVotesExactlyAsTheHostForest) {
  core::SplitMix64 rng(11);
  const std::size_t rows = 600, dim = 8;
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (std::size_t r = 0; r < rows; ++r) {
    const auto cls = static_cast<std::int32_t>(rng.UniformIndex(4));
    y.push_back(cls);
    for (std::size_t j = 0; j < dim; ++j)
      x.push_back(static_cast<double>(static_cast<float>((j < 3 ? cls * 0.7 : 0.0) + rng.Uniform() * 2.0 - 1.0)));
  }
  const auto forest =
      train::TrainRandomForest(x, rows, dim, y, 4, train::RandomForestParams{.num_trees = 25, .threads = 2});
  const auto c = BuildCompactForest(forest);
  EXPECT_LT(c.nodes_f32.size() * 2, forest.nodes.size() + 1);  // leaves are about half the nodes
  const auto f32_nodes = forest.NodesF32();
  const ForestViewF32 host{f32_nodes, forest.tree_roots, dim, 4};
  std::size_t same16 = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    std::vector<float> xf(dim);
    for (std::size_t j = 0; j < dim; ++j) xf[j] = static_cast<float>(x[r * dim + j]);
    std::array<double, 4> want{};
    std::array<float, 4> got{}, got16{};
    const auto lw = ForestPredictProba(host, xf, want);
    ASSERT_EQ((CompactForestPredictProba<float, float>(c.ViewF32(), xf, got)), lw) << "row " << r;
    for (std::size_t k = 0; k < 4; ++k) ASSERT_FLOAT_EQ(got[k], static_cast<float>(want[k]));
    const auto q = c.Quantise(xf);
    if (CompactForestPredictProba<std::int16_t, float>(c.ViewI16(), q, got16) == lw) ++same16;
  }
  // Training rows sit exactly where thresholds were placed (midpoints between them): the only
  // disagreements are rows within one quantisation step of a threshold.
  EXPECT_GE(same16, rows * 97 / 100);
}

TEST(CompactForest, ValidationRefusesDamagedLayouts) {
  const auto good = BuildCompactForest(HandForest());
  ASSERT_TRUE(ValidateCompactForest(good.ViewF32()).has_value());
  auto bad = good;
  bad.nodes_f32[0].left = 5;  // beyond its tree
  EXPECT_FALSE(ValidateCompactForest(bad.ViewF32()).has_value());
  bad = good;
  bad.nodes_f32[1].right = CompactLeafRef(3);  // class 3 of 3
  EXPECT_FALSE(ValidateCompactForest(bad.ViewF32()).has_value());
  bad = good;
  bad.nodes_f32[0].feature = 2;
  EXPECT_FALSE(ValidateCompactForest(bad.ViewF32()).has_value());
  bad = good;
  bad.nodes_f32[0].threshold = std::nanf("");
  EXPECT_FALSE(ValidateCompactForest(bad.ViewF32()).has_value());
  bad = good;
  bad.tree_root[2] = 0;  // a root node in a tree without nodes
  EXPECT_FALSE(ValidateCompactForest(bad.ViewF32()).has_value());
  bad = good;
  bad.quant_scale[1] = 0.0F;
  EXPECT_FALSE(ValidateCompactForest(bad.ViewI16()).has_value());
  EXPECT_EQ(QuantiseForestFeature(std::nanf(""), 0.0F, 1.0F), -32768);
  EXPECT_EQ(QuantiseForestFeature(1e30F, 0.0F, 1.0F), 32767);
}

}  // namespace
}  // namespace underfoot::models
