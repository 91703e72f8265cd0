// FastForest (models/fast_forest.hpp): a hand-built forest's layout and votes, bit-identical labels and probabilities
// to ForestPredictProba over trained forests of every shape (full depth, max_depth, min_samples_leaf, one-leaf trees)
// on queries at, just above and just below every threshold and on NaN / infinite / huge values, batch equal to single
// rows, and the checks of the builder and of ValidateFastForest.
#include "underfoot/models/fast_forest.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace underfoot::models {
namespace {

using train::BuildFastForest;
using train::FastForestStorage;
using train::RandomForestModel;
using train::RandomForestParams;
using train::TrainRandomForest;

// Tree 0: x0 <= 0.5 ? (class 2) : (x1 <= 0 ? class 1 : class 0). Tree 1: a leaf of class 0.
TEST(FastForestHandBuilt, LayoutAndVotes) {
  const std::vector<ForestNode> nodes = {
      {0.5, 0, 1, 2, 0},           {0, kForestLeaf, -1, -1, 2}, {0, 1, 3, 4, 0},
      {0, kForestLeaf, -1, -1, 1}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 0}};
  const std::vector<std::uint32_t> roots = {0, 5};
  const ForestView f{nodes, roots, 2, 3};
  ASSERT_TRUE(ValidateForest(f).has_value());
  const FastForestStorage s = BuildFastForest(f);
  // Depth first, left first: root, leaf 2, node (x1), leaf 1, leaf 0 | leaf 0.
  ASSERT_EQ(s.nodes.size(), 6U);
  EXPECT_EQ(s.tree_offset, (std::vector<std::uint32_t>{0, 5}));
  EXPECT_EQ(s.nodes[0].feature, 0);
  EXPECT_EQ(s.nodes[0].threshold, 0.5F);
  EXPECT_EQ(s.nodes[0].right, 2);
  EXPECT_EQ(s.nodes[1].feature, 2);  // a leaf: feature = dim, right = itself
  EXPECT_EQ(s.nodes[1].right, 1);
  EXPECT_EQ(s.nodes[2].right, 4);
  EXPECT_EQ(s.node_class, (std::vector<std::uint8_t>{0, 2, 0, 1, 0, 0}));
  EXPECT_EQ(s.Bytes(), 6U * 8U + 6U + 2U * 4U);
  const auto v = ValidateFastForest(s.View());
  ASSERT_TRUE(v.has_value());
  std::vector<double> p(3);
  // x0 = 0.5 goes left (<=): class 2 and class 0 tie at one vote: the smaller index, 0.
  EXPECT_EQ(FastForestPredictProba(*v, std::vector<double>{0.5, 9.0}, p), 0);
  EXPECT_EQ(p, (std::vector<double>{0.5, 0.0, 0.5}));
  EXPECT_EQ(FastForestPredictProba(*v, std::vector<double>{0.75, 0.0}, p), 0);
  EXPECT_EQ(p, (std::vector<double>{0.5, 0.5, 0.0}));
  EXPECT_EQ(FastForestPredictProba(*v, std::vector<double>{0.75, 1e-300}, p), 0);  // just above 0: right
  EXPECT_EQ(p, (std::vector<double>{1.0, 0.0, 0.0}));
}

struct Problem {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  std::size_t rows = 0, dim = 0;
};

Problem MakeProblem(std::size_t rows, std::size_t dim, std::size_t classes, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  Problem p{{}, {}, rows, dim};
  for (std::size_t r = 0; r < rows; ++r) {
    const auto c = static_cast<std::int32_t>(rng.UniformIndex(classes));
    p.y.push_back(c);
    for (std::size_t j = 0; j < dim; ++j)
      p.x.push_back(j % 2 == 0 ? static_cast<double>(c) * 0.7 + rng.Uniform() : rng.Uniform() * 10.0 - 5.0);
  }
  return p;
}

// Queries: the training rows, then for every threshold of the forest a row with that feature at the
// threshold, at the double just above and just below (other features from a training row), and
// rows of NaN, infinities and huge values.
std::vector<double> Queries(const Problem& p, const RandomForestModel& m) {
  std::vector<double> q = p.x;
  std::size_t k = 0;
  for (const ForestNode& n : m.nodes) {
    if (n.IsLeaf()) continue;
    for (const double v : {n.threshold, std::nextafter(n.threshold, 1e300), std::nextafter(n.threshold, -1e300)}) {
      const std::size_t r = k++ % p.rows;
      for (std::size_t j = 0; j < p.dim; ++j)
        q.push_back(j == static_cast<std::size_t>(n.feature) ? v : p.x[r * p.dim + j]);
    }
  }
  const double specials[] = {std::nan(""),
                             std::numeric_limits<double>::infinity(),
                             -std::numeric_limits<double>::infinity(),
                             1e300,
                             -1e300,
                             0.0,
                             -0.0};
  for (const double s : specials)
    for (std::size_t j = 0; j < p.dim; ++j) q.push_back(j % 2 == 0 ? s : p.x[j]);
  return q;
}

void ExpectIdentical(const RandomForestModel& m, const Problem& p) {
  const FastForestStorage s = BuildFastForest(m.View());
  const auto v = ValidateFastForest(s.View());
  ASSERT_TRUE(v.has_value()) << v.error().message;
  const std::vector<double> q = Queries(p, m);
  const std::size_t rows = q.size() / p.dim, nc = m.num_classes;
  std::vector<double> want(rows * nc), got(rows * nc), batch(rows * nc);
  std::vector<std::int32_t> batch_labels(rows);
  FastForestPredictProbaBatch(*v, q, rows, batch, batch_labels);
  const std::vector<ForestNodeF32> nodes32 = m.NodesF32();
  const ForestViewF32 view32{nodes32, m.tree_roots, m.dim, m.num_classes};
  std::size_t differ = 0;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::span<const double> x(q.data() + r * p.dim, p.dim);
    const std::int32_t a = ForestPredictProba(m.View(), x, std::span<double>(want.data() + r * nc, nc));
    const std::int32_t b = FastForestPredictProba(*v, x, std::span<double>(got.data() + r * nc, nc));
    EXPECT_EQ(a, b) << "row " << r;
    EXPECT_EQ(a, batch_labels[r]) << "row " << r;
    // On float queries: the float32 forest's votes.
    std::vector<float> xf(x.begin(), x.end());
    std::vector<double> pf(nc), pg(nc);
    EXPECT_EQ(ForestPredictProba(view32, xf, pf), FastForestPredictProba(*v, std::span<const float>(xf), pg));
    EXPECT_EQ(pf, pg);
    differ += pf == std::vector<double>(want.begin() + static_cast<std::ptrdiff_t>(r * nc),
                                        want.begin() + static_cast<std::ptrdiff_t>((r + 1) * nc))
                  ? 0
                  : 1;
  }
  EXPECT_EQ(std::memcmp(want.data(), got.data(), want.size() * sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(want.data(), batch.data(), want.size() * sizeof(double)), 0);
  // The queries just above a threshold are rounded to the threshold in float: the double forest's
  // votes differ there, so the double path is checked on what only double decisions give.
  EXPECT_GT(differ, 0U);
}

TEST(FastForestTrained, IdenticalToForestPredictProbaForEveryShape) {
  const Problem p = MakeProblem(300, 6, 4, 11);
  const RandomForestParams shapes[] = {
      {.num_trees = 20, .seed = 3},
      {.num_trees = 7, .max_depth = 3, .seed = 4},
      {.num_trees = 9, .min_samples_leaf = 20, .seed = 5},
      {.num_trees = 5, .max_depth = 1, .seed = 6, .max_bins = 0},
  };
  for (const RandomForestParams& params : shapes) {
    const RandomForestModel m = TrainRandomForest(p.x, p.rows, p.dim, p.y, 4, params);
    ExpectIdentical(m, p);
  }
  // One-leaf trees: one class only.
  Problem one = p;
  for (auto& y : one.y) y = 2;
  const RandomForestModel m = TrainRandomForest(one.x, one.rows, one.dim, one.y, 4, {.num_trees = 3});
  ASSERT_EQ(m.nodes.size(), 3U);
  const FastForestStorage s = BuildFastForest(m.View());
  const auto v = ValidateFastForest(s.View());
  ASSERT_TRUE(v.has_value());
  std::vector<double> pr(4);
  EXPECT_EQ(FastForestPredictProba(*v, std::span<const double>(p.x.data(), p.dim), pr), 2);
  EXPECT_EQ(pr, (std::vector<double>{0, 0, 1, 0}));
}

TEST(FastForestBuild, RefusesThresholdsThatAreNotFloatValues) {
  const std::vector<ForestNode> nodes = {{0.1, 0, 1, 2, 0}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 1}};
  const std::vector<std::uint32_t> roots = {0};
  EXPECT_THROW(BuildFastForest(ForestView{nodes, roots, 1, 2}), std::invalid_argument);
}

TEST(FastForestValidate, RefusesBrokenLayouts) {
  const std::vector<ForestNode> nodes = {
      {0.5, 0, 1, 2, 0},           {0, kForestLeaf, -1, -1, 2}, {0, 1, 3, 4, 0},
      {0, kForestLeaf, -1, -1, 1}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 0}};
  const std::vector<std::uint32_t> roots = {0, 5};
  const FastForestStorage good = BuildFastForest(ForestView{nodes, roots, 2, 3});
  ASSERT_TRUE(ValidateFastForest(good.View()).has_value());
  const auto refused = [&](auto&& damage) {
    FastForestStorage s = good;
    damage(s);
    return !ValidateFastForest(s.View()).has_value();
  };
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].right = 1; }));    // right child = left child
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].right = 0; }));    // a cycle
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].right = 5; }));    // outside its tree
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].right = 3; }));    // not depth-first
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[1].right = 2; }));    // a leaf going elsewhere
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].feature = 3; }));  // feature > dim
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.node_class[1] = 3; }));     // class out of range
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.nodes[0].threshold = std::nanf(""); }));
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.tree_offset = {0, 4}; }));  // a tree cut short
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.node_class.pop_back(); }));
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.dim = 0; }));
  EXPECT_TRUE(refused([](FastForestStorage& s) { s.tree_offset.clear(); }));
}

}  // namespace
}  // namespace underfoot::models
