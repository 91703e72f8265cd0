// train::DecisionTreeClassifier (one CART tree grown by the random-forest trainer) against
// scikit-learn's DecisionTreeClassifier on integer features with 6 distinct values each, so the
// trainer's binning is exact (tools/make_detector_fixture.py).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>
#include <vector>

#include "detector_fixture.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

using detector_testing::Fixture;

// Depth 4: identical predictions and leaf probabilities on every test row. Unlimited depth: both
// trees fit the training set identically (same predictions on every training row), but below
// the top levels nodes are small and equal-Gini ties between features are frequent; the winner
// of a tie depends on the order features are visited (SplitMix64 here, numpy's RNG there), so
// held-out predictions may differ: the agreement is reported and required >= 85 %.
TEST(DecisionTreeSklearnParity, PredictionsMatch) {
  const auto& tj = Fixture().at("tree_problem");
  const auto d = detector_testing::LoadData(tj);
  for (const auto& cs : tj.at("trees")) {
    const auto max_depth = cs.at("max_depth").get<std::size_t>();
    SCOPED_TRACE("max_depth = " + std::to_string(max_depth));
    DecisionTreeClassifier c(DecisionTreeParams{.max_depth = max_depth});
    c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
    const auto train_ref = cs.at("predict_train").get<std::vector<std::int32_t>>();
    std::size_t train_equal = 0;
    for (std::size_t r = 0; r < d.TrainRows(); ++r) {
      train_equal += c.Predict(std::span<const double>(d.train_x.data() + r * d.dim, d.dim)) == train_ref[r] ? 1 : 0;
    }
    const auto test_ref = cs.at("predict_test").get<std::vector<std::int32_t>>();
    std::size_t test_equal = 0, proba_equal = 0;
    std::vector<double> p(3);
    for (std::size_t r = 0; r < d.TestRows(); ++r) {
      test_equal += c.PredictProba(d.TestRow(r), p) == test_ref[r] ? 1 : 0;
      bool same = true;
      for (std::size_t k = 0; k < 3; ++k)
        same = same && std::abs(p[k] - cs.at("proba_test")[r][k].get<double>()) <= 1e-12;
      proba_equal += same ? 1 : 0;
    }
    std::cout << "[ decision_tree max_depth=" << max_depth << " ] nodes " << c.model().tree.nodes.size() << " (sklearn "
              << cs.at("node_count").get<int>() << "); train predictions equal " << train_equal << "/" << d.TrainRows()
              << ", test predictions equal " << test_equal << "/" << d.TestRows() << ", test probabilities equal "
              << proba_equal << "/" << d.TestRows() << "\n";
    RecordProperty("test_equal_depth" + std::to_string(max_depth), std::to_string(test_equal));
    EXPECT_EQ(train_equal, d.TrainRows());
    if (max_depth != 0) {
      EXPECT_EQ(static_cast<int>(c.model().tree.nodes.size()), cs.at("node_count").get<int>());
      EXPECT_EQ(test_equal, d.TestRows());
      EXPECT_EQ(proba_equal, d.TestRows());
    } else {
      EXPECT_GE(test_equal, d.TestRows() * 85 / 100);
    }
  }
}

TEST(DecisionTreeClassifier, IsTheForestTrainerWithOneTree) {
  const auto d = detector_testing::LoadData(Fixture().at("tree_problem"));
  const DecisionTreeParams p{.max_depth = 5, .min_samples_leaf = 3, .seed = 8};
  DecisionTreeClassifier c(p);
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const RandomForestModel forest =
      TrainRandomForest(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes, DecisionTreeForestParams(p, d.dim));
  ASSERT_EQ(forest.nodes.size(), c.model().tree.nodes.size());
  for (std::size_t i = 0; i < forest.nodes.size(); ++i) {
    EXPECT_EQ(forest.nodes[i].feature, c.model().tree.nodes[i].feature);
    EXPECT_EQ(forest.nodes[i].threshold, c.model().tree.nodes[i].threshold);
    EXPECT_EQ(forest.nodes[i].value, c.model().tree.nodes[i].value);
  }
  const RandomForestParams f = DecisionTreeForestParams(p, d.dim);
  EXPECT_EQ(f.num_trees, 1U);
  EXPECT_FALSE(f.bootstrap);
  EXPECT_EQ(f.max_features, d.dim);
}

TEST(DecisionTreeClassifier, LeafProbabilitiesAreCheckedOnLoad) {
  const auto d = detector_testing::LoadData(Fixture().at("tree_problem"));
  DecisionTreeClassifier c(DecisionTreeParams{.max_depth = 2});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  nlohmann::json j = c.ToJson();
  const std::size_t leaf = 2;  // depth first: 0 root, 1 its left child, 2 the left-left leaf
  ASSERT_EQ(j["feature"][leaf], -1);
  j["leaf_proba"][leaf * 3] = 1.5;
  try {
    ClassifierFromJson(j);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("leaf_proba[6] = 1.5"), std::string::npos) << e.what();
  }
}

TEST(DecisionTreeClassifier, ParametersAreCheckedNamingTheField) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<std::int32_t> y{0, 1, 0, 1};
  try {
    DecisionTreeClassifier(DecisionTreeParams{.min_samples_leaf = 0}).Fit(x, 4, 1, y, 2);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_samples_leaf"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace underfoot::models::train
