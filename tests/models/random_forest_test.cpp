// Random forest: hand-computed splits and votes, the documented rules (midpoint thresholds, <= goes
// left, ties to the smallest class, stopping rules), determinism across thread counts, float32
// models, and accuracy parity with scikit-learn's RandomForestClassifier on
// tests/fixtures/forest_nb_sklearn.json (tools/make_forest_fixture.py).
#include "underfoot/models/random_forest.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::models {
namespace {

using train::RandomForestModel;
using train::RandomForestParams;
using train::TrainRandomForest;

// A seeded problem: 3 classes, feature 0 carries the class, features 1.. are noise.
struct Problem {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  std::size_t rows = 0, dim = 0;
};
Problem MakeProblem(std::size_t rows, std::size_t dim, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  Problem p{{}, {}, rows, dim};
  for (std::size_t r = 0; r < rows; ++r) {
    const auto c = static_cast<std::int32_t>(rng.UniformIndex(3));
    p.y.push_back(c);
    p.x.push_back(static_cast<double>(c) + 0.8 * rng.Uniform());
    for (std::size_t j = 1; j < dim; ++j) p.x.push_back(rng.Uniform() * 10.0 - 5.0);
  }
  return p;
}

// One tree, no bootstrap, one feature: x = 1 2 3 | 10 11 12 with classes 0 0 0 | 1 1 1.
// The only useful split is between 3 and 10, at their midpoint 6.5; x <= 6.5 goes left.
TEST(RandomForestHandComputed, OneDimensionalTwoClassSplitAtTheMidpoint) {
  const std::vector<double> x = {1, 2, 3, 10, 11, 12};
  const std::vector<std::int32_t> y = {0, 0, 0, 1, 1, 1};
  const RandomForestModel m =
      TrainRandomForest(x, 6, 1, y, 2, RandomForestParams{.num_trees = 1, .bootstrap = false, .threads = 1});
  ASSERT_EQ(m.nodes.size(), 3U);
  ASSERT_EQ(m.tree_roots.size(), 1U);
  EXPECT_EQ(m.nodes[0].feature, 0);
  EXPECT_EQ(m.nodes[0].threshold, 6.5);
  const ForestNode& left = m.nodes[static_cast<std::size_t>(m.nodes[0].left)];
  const ForestNode& right = m.nodes[static_cast<std::size_t>(m.nodes[0].right)];
  EXPECT_TRUE(left.IsLeaf());
  EXPECT_TRUE(right.IsLeaf());
  EXPECT_EQ(left.value, 0);
  EXPECT_EQ(right.value, 1);
  ASSERT_TRUE(ValidateForest(m.View()).has_value());
  std::array<double, 2> proba{};
  const std::array<double, 1> at = {6.5};
  EXPECT_EQ(ForestPredictProba(m.View(), at, proba), 0);  // <= goes left
  EXPECT_EQ(proba[0], 1.0);
  EXPECT_EQ(proba[1], 0.0);
  const std::array<double, 1> above = {std::nextafter(6.5, 7.0)};
  EXPECT_EQ(ForestPredictProba(m.View(), above, proba), 1);
  EXPECT_EQ(proba[1], 1.0);
  ASSERT_EQ(m.feature_importances.size(), 1U);
  EXPECT_EQ(m.feature_importances[0], 1.0);
}

// Hand-built forest of three stumps over 2 features and 3 classes:
//   tree 0: x0 <= 0.5 ? class 2 : class 1       tree 1: x1 <= 0 ? class 1 : class 0
//   tree 2: a single leaf, class 0
// x = (0, 1):  votes 2, 0, 0   -> class 0, proba (2/3, 0, 1/3)
// x = (1, -1): votes 1, 1, 0   -> class 1, proba (1/3, 2/3, 0)
// x = (0, -1): votes 2, 1, 0   -> three-way tie -> class 0, proba (1/3, 1/3, 1/3)
template <class T>
void CheckHandBuiltForest() {
  const std::vector<BasicForestNode<T>> nodes = {
      {T(0.5), 0, 1, 2, 0},        {0, kForestLeaf, -1, -1, 2}, {0, kForestLeaf, -1, -1, 1}, {T(0), 1, 4, 5, 0},
      {0, kForestLeaf, -1, -1, 1}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 0}};
  const std::vector<std::uint32_t> roots = {0, 3, 6};
  const BasicForestView<T> f{nodes, roots, 2, 3};
  ASSERT_TRUE(ValidateForest(f).has_value());
  std::array<double, 3> p{};
  const std::array<T, 2> a = {0, 1}, b = {1, -1}, c = {0, -1};
  EXPECT_EQ(ForestPredictProba(f, a, p), 0);
  EXPECT_DOUBLE_EQ(p[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(p[1], 0.0);
  EXPECT_DOUBLE_EQ(p[2], 1.0 / 3.0);
  EXPECT_EQ(ForestPredictProba(f, b, p), 1);
  EXPECT_DOUBLE_EQ(p[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(p[1], 2.0 / 3.0);
  EXPECT_EQ(ForestPredictProba(f, c, p), 0);
  for (const double v : p) EXPECT_DOUBLE_EQ(v, 1.0 / 3.0);
}
TEST(RandomForestHandComputed, VoteSharesAndTiesToTheSmallestClassDouble) { CheckHandBuiltForest<double>(); }
TEST(RandomForestHandComputed, VoteSharesAndTiesToTheSmallestClassFloat) { CheckHandBuiltForest<float>(); }

TEST(RandomForestView, ValidateRefusesBadIndices) {
  std::vector<ForestNode> nodes = {{0.5, 0, 1, 2, 0}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 1}};
  const std::vector<std::uint32_t> roots = {0};
  EXPECT_TRUE(ValidateForest(ForestView{nodes, roots, 1, 2}).has_value());
  nodes[0].left = 0;  // a cycle
  EXPECT_FALSE(ValidateForest(ForestView{nodes, roots, 1, 2}).has_value());
  nodes[0].left = 3;  // out of range
  EXPECT_FALSE(ValidateForest(ForestView{nodes, roots, 1, 2}).has_value());
  nodes[0].left = 1;
  nodes[0].feature = 1;  // feature >= dim
  EXPECT_FALSE(ValidateForest(ForestView{nodes, roots, 1, 2}).has_value());
  nodes[0].feature = 0;
  nodes[2].value = 2;  // class >= num_classes
  EXPECT_FALSE(ValidateForest(ForestView{nodes, roots, 1, 2}).has_value());
}

void ExpectSameForest(const RandomForestModel& a, const RandomForestModel& b) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  EXPECT_EQ(a.tree_roots, b.tree_roots);
  for (std::size_t i = 0; i < a.nodes.size(); ++i) {
    ASSERT_EQ(a.nodes[i].feature, b.nodes[i].feature) << "node " << i;
    ASSERT_EQ(a.nodes[i].threshold, b.nodes[i].threshold) << "node " << i;
    ASSERT_EQ(a.nodes[i].left, b.nodes[i].left) << "node " << i;
    ASSERT_EQ(a.nodes[i].right, b.nodes[i].right) << "node " << i;
    ASSERT_EQ(a.nodes[i].value, b.nodes[i].value) << "node " << i;
  }
  EXPECT_EQ(a.feature_importances, b.feature_importances);
}

TEST(RandomForestTraining, IdenticalForAnyThreadCountAndSeedDependent) {
  const Problem p = MakeProblem(400, 6, 5);
  for (const std::size_t bins : {std::size_t{256}, std::size_t{0}, std::size_t{16}}) {
    RandomForestParams params{.num_trees = 13, .seed = 42, .threads = 1, .max_bins = bins};
    const RandomForestModel one = TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, params);
    for (const std::size_t threads : {2U, 3U, 8U}) {
      params.threads = threads;
      ExpectSameForest(one, TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, params));
    }
    params.seed = 43;
    const RandomForestModel other = TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, params);
    EXPECT_NE(one.nodes.size() == other.nodes.size() && one.feature_importances == other.feature_importances, true);
  }
}

TEST(RandomForestTraining, ImportancesSumToOneAndFindTheInformativeFeature) {
  const Problem p = MakeProblem(600, 5, 9);
  const RandomForestModel m = TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 30});
  ASSERT_EQ(m.feature_importances.size(), 5U);
  double sum = 0;
  for (const double v : m.feature_importances) sum += v;
  EXPECT_NEAR(sum, 1.0, 1e-12);
  EXPECT_EQ(
      std::max_element(m.feature_importances.begin(), m.feature_importances.end()) - m.feature_importances.begin(), 0);
  EXPECT_GT(m.feature_importances[0], 0.5);
}

// Walks training row x from the root of tree t, returning (leaf index, depth).
std::pair<std::size_t, std::size_t> Walk(const RandomForestModel& m, std::size_t t, const double* x) {
  std::size_t i = m.tree_roots[t], depth = 0;
  while (!m.nodes[i].IsLeaf()) {
    const ForestNode& n = m.nodes[i];
    i = static_cast<std::size_t>(x[n.feature] <= n.threshold ? n.left : n.right);
    ++depth;
  }
  return {i, depth};
}

TEST(RandomForestTraining, MinSamplesLeafAndMaxDepthAreRespected) {
  const Problem p = MakeProblem(300, 4, 3);
  for (const std::size_t bins : {std::size_t{256}, std::size_t{0}}) {
    const RandomForestModel m = TrainRandomForest(
        p.x, p.rows, p.dim, p.y, 3,
        RandomForestParams{.num_trees = 5, .min_samples_leaf = 7, .bootstrap = false, .max_bins = bins});
    for (std::size_t t = 0; t < 5; ++t) {
      std::vector<std::size_t> rows_in(m.nodes.size(), 0);
      for (std::size_t r = 0; r < p.rows; ++r) ++rows_in[Walk(m, t, p.x.data() + r * p.dim).first];
      for (std::size_t i = m.tree_roots[t]; i < (t + 1 < 5 ? m.tree_roots[t + 1] : m.nodes.size()); ++i) {
        if (m.nodes[i].IsLeaf()) {
          EXPECT_GE(rows_in[i], 7U) << "leaf " << i;
        }
      }
    }
    const RandomForestModel shallow =
        TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 5, .max_depth = 2});
    for (std::size_t t = 0; t < 5; ++t) {
      for (std::size_t r = 0; r < p.rows; ++r) EXPECT_LE(Walk(shallow, t, p.x.data() + r * p.dim).second, 2U);
    }
    // Fully grown without bootstrap: every training row lands in a leaf of its own class (the
    // rows are distinct).
    const RandomForestModel full = TrainRandomForest(
        p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 3, .bootstrap = false, .max_bins = 0});
    for (std::size_t r = 0; r < p.rows; ++r) {
      EXPECT_EQ(full.nodes[Walk(full, 0, p.x.data() + r * p.dim).first].value, p.y[r]) << "row " << r;
    }
  }
}

TEST(RandomForestTraining, ThresholdsAreFloatValuesSoTheFloatModelDecidesAlike) {
  const Problem p = MakeProblem(500, 4, 21);
  const RandomForestModel m =
      TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 20, .max_bins = 0});
  for (const ForestNode& n : m.nodes) EXPECT_EQ(static_cast<double>(static_cast<float>(n.threshold)), n.threshold);
  const std::vector<ForestNodeF32> nodes32 = m.NodesF32();
  const ForestViewF32 f32{nodes32, m.tree_roots, m.dim, m.num_classes};
  ASSERT_TRUE(ValidateForest(f32).has_value());
  core::SplitMix64 rng(77);
  for (std::size_t q = 0; q < 300; ++q) {
    std::array<float, 4> xf{};
    std::array<double, 4> xd{};
    for (std::size_t j = 0; j < 4; ++j) {
      xf[j] = static_cast<float>(rng.Uniform() * 12.0 - 6.0);
      xd[j] = xf[j];
    }
    std::array<double, 3> pd{}, pf{};
    EXPECT_EQ(ForestPredictProba(m.View(), xd, pd), ForestPredictProba(f32, xf, pf));
    EXPECT_EQ(pd, pf);
  }
}

TEST(RandomForestTraining, ProgressCountsEveryTreeInOrder) {
  const Problem p = MakeProblem(200, 3, 1);
  std::vector<std::size_t> seen;
  TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 17, .threads = 3},
                    [&](std::size_t done, std::size_t total) {
                      EXPECT_EQ(total, 17U);
                      seen.push_back(done);
                    });
  ASSERT_EQ(seen.size(), 17U);
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_EQ(seen[i], i + 1);
  // An exception from the callback stops training and reaches the caller.
  EXPECT_THROW(TrainRandomForest(p.x, p.rows, p.dim, p.y, 3, RandomForestParams{.num_trees = 17},
                                 [](std::size_t, std::size_t) { throw std::runtime_error("cancelled"); }),
               std::runtime_error);
}

std::string ErrorOf(const std::vector<double>& x, std::size_t rows, std::size_t dim, const std::vector<std::int32_t>& y,
                    std::size_t k, const RandomForestParams& params = {}) {
  try {
    TrainRandomForest(x, rows, dim, y, k, params);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(RandomForestTraining, RefusesBadInputNamingThePlace) {
  std::vector<double> x = {1, 2, 3, 4, 5, 6};
  const std::vector<std::int32_t> y = {0, 1, 0};
  x[3] = std::nan("");
  EXPECT_NE(ErrorOf(x, 3, 2, y, 2).find("row 1, column 1"), std::string::npos) << ErrorOf(x, 3, 2, y, 2);
  x[3] = 4;
  EXPECT_NE(ErrorOf(x, 3, 2, {0, 2, 0}, 2).find("y[row 1] = 2"), std::string::npos);
  EXPECT_NE(ErrorOf(x, 3, 2, y, 2, {.num_trees = 0}).find("num_trees"), std::string::npos);
  EXPECT_NE(ErrorOf(x, 3, 2, y, 2, {.max_features = 3}).find("max_features"), std::string::npos);
  EXPECT_NE(ErrorOf(x, 3, 2, y, 2, {.min_samples_leaf = 0}).find("min_samples_leaf"), std::string::npos);
  EXPECT_NE(ErrorOf(x, 3, 2, y, 2, {.max_bins = 1}).find("max_bins"), std::string::npos);
  EXPECT_EQ(ErrorOf(x, 3, 2, y, 3), "");  // class 2 has no rows: allowed, never predicted
}

// ---- scikit-learn parity (accuracy: the forests are random, so the mean over several seeds).

TEST(RandomForestSklearnParity, AccuracyWithinOneAndAHalfPointsOfSklearn) {
  const std::string path = std::string(UNDERFOOT_FIXTURE_DIR) + "/forest_nb_sklearn.json";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot open fixture " << path;
  const nlohmann::json j = nlohmann::json::parse(in);
  const auto dim = j.at("dim").get<std::size_t>();
  const auto k = j.at("num_classes").get<std::size_t>();
  std::vector<double> train_x, test_x;
  for (const auto& row : j.at("train_features")) {
    for (const auto& v : row) train_x.push_back(v.get<double>());
  }
  for (const auto& row : j.at("test_features")) {
    for (const auto& v : row) test_x.push_back(v.get<double>());
  }
  const auto train_y = j.at("train_labels").get<std::vector<std::int32_t>>();
  const auto test_y = j.at("test_labels").get<std::vector<std::int32_t>>();
  ASSERT_EQ(train_y.size(), 1500U);
  ASSERT_EQ(test_y.size(), 500U);
  const double sklearn_accuracy = j.at("forest").at("mean_test_accuracy").get<double>();

  for (const std::size_t bins : {std::size_t{256}, std::size_t{0}}) {
    double sum = 0;
    const std::size_t seeds = 5;
    for (std::uint64_t seed = 1; seed <= seeds; ++seed) {
      const RandomForestModel m = TrainRandomForest(train_x, train_y.size(), dim, train_y, k,
                                                    RandomForestParams{.seed = seed, .max_bins = bins});
      std::size_t correct = 0;
      std::vector<double> proba(k);
      for (std::size_t r = 0; r < test_y.size(); ++r) {
        const std::span<const double> x(test_x.data() + r * dim, dim);
        correct += ForestPredictProba(m.View(), x, proba) == test_y[r] ? 1 : 0;
      }
      sum += static_cast<double>(correct) / static_cast<double>(test_y.size());
    }
    const double ours = sum / static_cast<double>(seeds);
    RecordProperty(bins == 0 ? "accuracy_exact" : "accuracy_hist256", std::to_string(ours));
    std::printf("forest parity (max_bins %zu): ours %.4f, sklearn %.4f\n", bins, ours, sklearn_accuracy);
    EXPECT_NEAR(ours, sklearn_accuracy, 0.015) << "max_bins " << bins;
  }
}

}  // namespace
}  // namespace underfoot::models
