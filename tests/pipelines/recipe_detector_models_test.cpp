// The recipe's [model] table for the unknown-surface detectors (mlp, logistic_regression,
// decision_tree, xgboost): parameters read from the recipe, defaults, range errors naming the key.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "underfoot/pipelines/recipe.hpp"

#ifndef UNDERFOOT_SOURCE_DIR
#define UNDERFOOT_SOURCE_DIR UNDERFOOT_FIXTURE_DIR "/../.."
#endif

namespace underfoot::pipelines {
namespace {

// recipes/hapmat.toml with its [model] table replaced, sealed again (the shipped recipe is sealed, so an
// edited copy without a new seal would be refused for that reason alone).
std::string WithModel(const std::string& model) {
  std::ifstream in(std::string(UNDERFOOT_SOURCE_DIR) + "/recipes/hapmat.toml");
  std::ostringstream s;
  s << in.rdbuf();
  std::string text = s.str();
  const std::string old = "[model]\ntype = \"random_forest\"\nnum_trees = 100\nseed = 1\n";
  const auto pos = text.find(old);
  if (pos == std::string::npos) {
    ADD_FAILURE() << "recipes/hapmat.toml has no [model] table as expected";
    return text;
  }
  return SealRecipe(text.replace(pos, old.size(), "[model]\n" + model + "\n"));
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseRecipe(text, "r.toml");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

TEST(RecipeDetectorModels, ParametersAreRead) {
  const Recipe mlp =
      ParseRecipe(WithModel("type = \"mlp\"\nhidden = [16, 8, 4]\ndropout = 0.1\nepochs = 50\nseed = 3"), "r.toml");
  const auto& m = std::get<models::train::MlpParams>(mlp.model);
  EXPECT_EQ(m.hidden, (std::vector<std::size_t>{16, 8, 4}));
  EXPECT_EQ(m.dropout, 0.1);
  EXPECT_EQ(m.epochs, 50U);
  EXPECT_EQ(m.seed, 3U);
  EXPECT_EQ(std::get<models::train::MlpParams>(ParseRecipe(WithModel("type = \"mlp\""), "r.toml").model),
            models::train::MlpParams{});

  const Recipe lr = ParseRecipe(WithModel("type = \"logistic_regression\"\nC = 0.5"), "r.toml");
  EXPECT_EQ(std::get<models::train::LogisticRegressionParams>(lr.model).C, 0.5);

  const Recipe dt =
      ParseRecipe(WithModel("type = \"decision_tree\"\nmax_depth = 6\nmin_samples_leaf = 2\nmax_bins = 0"), "r.toml");
  const auto& d = std::get<models::train::DecisionTreeParams>(dt.model);
  EXPECT_EQ(d.max_depth, 6U);
  EXPECT_EQ(d.min_samples_leaf, 2U);
  EXPECT_EQ(d.max_bins, 0U);

  const Recipe xg = ParseRecipe(
      WithModel("type = \"xgboost\"\nnum_rounds = 50\neta = 0.1\nsubsample = 0.8\ntree_method = \"exact\""), "r.toml");
  const auto& x = std::get<models::train::XgboostParams>(xg.model);
  EXPECT_EQ(x.num_rounds, 50U);
  EXPECT_EQ(x.eta, 0.1);
  EXPECT_EQ(x.subsample, 0.8);
  EXPECT_EQ(x.tree_method, "exact");
  EXPECT_EQ(x.max_depth, 6U);
}

TEST(RecipeDetectorModels, ErrorsNameTheKey) {
  EXPECT_NE(ErrorOf(WithModel("type = \"mlp\"\nhidden = [16, 0]")).find("model.hidden[1]: 0 is out of range"),
            std::string::npos)
      << ErrorOf(WithModel("type = \"mlp\"\nhidden = [16, 0]"));
  EXPECT_NE(ErrorOf(WithModel("type = \"mlp\"\ndropout = 1")).find("model.dropout: 1 is out of range"),
            std::string::npos);
  EXPECT_NE(ErrorOf(WithModel("type = \"logistic_regression\"\nC = 0")).find("model.C: 0 is out of range (0, "),
            std::string::npos);
  EXPECT_NE(ErrorOf(WithModel("type = \"decision_tree\"\nnum_trees = 3")).find("model.num_trees: unknown key"),
            std::string::npos);
  EXPECT_NE(ErrorOf(WithModel("type = \"xgboost\"\neta = 0")).find("model.eta: 0 is out of range (0, 1]"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf(WithModel("type = \"xgboost\"\ntree_method = \"gpu\"")).find("model.tree_method: \"gpu\" is not one of"),
      std::string::npos);
  EXPECT_NE(ErrorOf(WithModel("type = \"boosting\"")).find("xgboost"), std::string::npos);
}

}  // namespace
}  // namespace underfoot::pipelines
