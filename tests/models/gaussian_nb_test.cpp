// Gaussian naive Bayes: hand-computed likelihoods, the smoothing rule, empty classes, float32
// models, and parity with scikit-learn's GaussianNB (identical predictions, predict_proba to 1e-9)
// on tests/fixtures/forest_nb_sklearn.json (tools/make_forest_fixture.py).
#include "underfoot/models/gaussian_nb.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "underfoot/models/train/gaussian_nb_train.hpp"

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::models {
namespace {

using train::GaussianNbModel;
using train::TrainGaussianNb;

// 1-D, class 0 at {0, 2}, class 1 at {4, 6, 8}.
//   priors 2/5, 3/5; means 1 and 6; class variances ((1 + 1) / 2) = 1 and ((4 + 0 + 4) / 3) = 8/3.
//   All rows {0, 2, 4, 6, 8}: mean 4, variance (16 + 4 + 0 + 4 + 16) / 5 = 8, epsilon = 1e-9 * 8.
// Query x = 3:
//   jll_0 = log(2/5) - log(2 pi v0) / 2 - (3 - 1)^2 / (2 v0)
//   jll_1 = log(3/5) - log(2 pi v1) / 2 - (3 - 6)^2 / (2 v1)
//   with v0 = 1 + 8e-9, v1 = 8/3 + 8e-9; p_c = exp(jll_c) / (exp(jll_0) + exp(jll_1)).
TEST(GaussianNbHandComputed, OneFeatureTwoClasses) {
  const std::vector<double> x = {0, 2, 4, 6, 8};
  const std::vector<std::int32_t> y = {0, 0, 1, 1, 1};
  const GaussianNbModel m = TrainGaussianNb(x, 5, 1, y, 2);
  const double eps = 8e-9;
  const double v0 = 1.0 + eps, v1 = 8.0 / 3.0 + eps;
  EXPECT_DOUBLE_EQ(m.prior[0], 0.4);
  EXPECT_DOUBLE_EQ(m.prior[1], 0.6);
  EXPECT_DOUBLE_EQ(m.mean[0], 1.0);
  EXPECT_DOUBLE_EQ(m.mean[1], 6.0);
  EXPECT_DOUBLE_EQ(m.var[0], v0);
  EXPECT_DOUBLE_EQ(m.var[1], v1);
  const double two_pi = 2.0 * std::numbers::pi;
  const double jll0 = std::log(0.4) - 0.5 * std::log(two_pi * v0) - 0.5 * 4.0 / v0;
  const double jll1 = std::log(0.6) - 0.5 * std::log(two_pi * v1) - 0.5 * 9.0 / v1;
  const std::array<double, 1> q = {3.0};
  EXPECT_NEAR(GaussianNbJointLogLikelihood(m.View(), 0, q.data()), jll0, 1e-14);
  EXPECT_NEAR(GaussianNbJointLogLikelihood(m.View(), 1, q.data()), jll1, 1e-14);
  std::array<double, 2> p{};
  const std::int32_t label = GaussianNbPredictProba(m.View(), q, p);
  const double p0 = std::exp(jll0) / (std::exp(jll0) + std::exp(jll1));
  EXPECT_NEAR(p[0], p0, 1e-15);
  EXPECT_NEAR(p[1], 1.0 - p0, 1e-15);
  EXPECT_EQ(label, jll0 > jll1 ? 0 : 1);
  EXPECT_EQ(label, 1);  // jll0 = -3.8355.., jll1 = -3.6077..
}

TEST(GaussianNbHandComputed, ClassWithoutRowsIsNeverPredicted) {
  const std::vector<double> x = {0, 1, 5, 6};
  const std::vector<std::int32_t> y = {0, 0, 2, 2};
  const GaussianNbModel m = TrainGaussianNb(x, 4, 1, y, 3);
  EXPECT_EQ(m.prior[1], 0.0);
  ASSERT_TRUE(ValidateGaussianNb(m.View()).has_value());
  for (const double q : {-10.0, 0.5, 3.0, 5.5, 100.0}) {
    std::array<double, 3> p{};
    const std::array<double, 1> xq = {q};
    EXPECT_NE(GaussianNbPredictProba(m.View(), xq, p), 1);
    EXPECT_EQ(p[1], 0.0);
    EXPECT_NEAR(p[0] + p[2], 1.0, 1e-15);
  }
}

TEST(GaussianNbTraining, RefusesZeroVarianceAndBadSmoothing) {
  const std::vector<double> x = {3, 3, 3, 3};
  const std::vector<std::int32_t> y = {0, 1, 0, 1};
  try {
    TrainGaussianNb(x, 4, 1, y, 2);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("feature 0 in class 0"), std::string::npos) << e.what();
  }
  const std::vector<double> ok = {1, 2, 3, 4};
  EXPECT_THROW(TrainGaussianNb(ok, 4, 1, y, 2, {.var_smoothing = -1}), std::invalid_argument);
  const std::vector<std::int32_t> bad_label = {0, 1, 0, 5};
  EXPECT_THROW(TrainGaussianNb(ok, 4, 1, bad_label, 2), std::invalid_argument);
}

TEST(GaussianNbView, ValidateRefusesBadParameters) {
  std::vector<double> prior = {0.5, 0.5}, mean = {0, 1}, var = {1, 1};
  EXPECT_TRUE(ValidateGaussianNb(GaussianNbView{prior, mean, var, 1}).has_value());
  var[1] = 0;
  EXPECT_FALSE(ValidateGaussianNb(GaussianNbView{prior, mean, var, 1}).has_value());
  var[1] = 1;
  prior[0] = 1.5;
  EXPECT_FALSE(ValidateGaussianNb(GaussianNbView{prior, mean, var, 1}).has_value());
  prior[0] = 0.5;
  EXPECT_FALSE(ValidateGaussianNb(GaussianNbView{prior, mean, var, 2}).has_value());  // sizes
}

struct Fixture {
  std::size_t dim = 0, k = 0;
  std::vector<double> train_x, test_x;
  std::vector<std::int32_t> train_y, predict;
  std::vector<std::vector<double>> proba;
};

Fixture Load() {
  const std::string path = std::string(UNDERFOOT_FIXTURE_DIR) + "/forest_nb_sklearn.json";
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "cannot open fixture " << path;
    return {};
  }
  const nlohmann::json j = nlohmann::json::parse(in);
  Fixture f;
  f.dim = j.at("dim").get<std::size_t>();
  f.k = j.at("num_classes").get<std::size_t>();
  for (const auto& row : j.at("train_features")) {
    for (const auto& v : row) f.train_x.push_back(v.get<double>());
  }
  for (const auto& row : j.at("test_features")) {
    for (const auto& v : row) f.test_x.push_back(v.get<double>());
  }
  f.train_y = j.at("train_labels").get<std::vector<std::int32_t>>();
  const auto& nb = j.at("gaussian_nb");
  EXPECT_EQ(nb.at("var_smoothing").get<double>(), 1e-9);
  f.predict = nb.at("predict").get<std::vector<std::int32_t>>();
  f.proba = nb.at("predict_proba").get<std::vector<std::vector<double>>>();
  return f;
}

TEST(GaussianNbSklearnParity, SamePredictionsAndProbabilitiesToOneInABillion) {
  const Fixture f = Load();
  ASSERT_EQ(f.predict.size(), 500U);
  const GaussianNbModel m = TrainGaussianNb(f.train_x, f.train_y.size(), f.dim, f.train_y, f.k);
  ASSERT_TRUE(ValidateGaussianNb(m.View()).has_value());
  double worst = 0;
  for (std::size_t r = 0; r < f.predict.size(); ++r) {
    std::vector<double> p(f.k);
    const std::span<const double> x(f.test_x.data() + r * f.dim, f.dim);
    EXPECT_EQ(GaussianNbPredictProba(m.View(), x, p), f.predict[r]) << "row " << r;
    for (std::size_t c = 0; c < f.k; ++c) {
      EXPECT_NEAR(p[c], f.proba[r][c], 1e-9) << "row " << r << " class " << c;
      worst = std::max(worst, std::abs(p[c] - f.proba[r][c]));
    }
  }
  std::printf("gaussian_nb parity: largest |proba - sklearn| = %.3g\n", worst);
}

// The float32 model (the Cortex-M4F's): probabilities to float precision of the likelihoods, and
// the same predictions except where sklearn's two best classes are within float rounding.
TEST(GaussianNbSklearnParity, Float32ModelAgrees) {
  const Fixture f = Load();
  ASSERT_EQ(f.predict.size(), 500U);
  const GaussianNbModel m = TrainGaussianNb(f.train_x, f.train_y.size(), f.dim, f.train_y, f.k);
  const std::vector<float> prior(m.prior.begin(), m.prior.end()), mean(m.mean.begin(), m.mean.end()),
      var(m.var.begin(), m.var.end());
  const GaussianNbViewF32 v{prior, mean, var, f.dim};
  ASSERT_TRUE(ValidateGaussianNb(v).has_value());
  std::size_t same = 0;
  for (std::size_t r = 0; r < f.predict.size(); ++r) {
    std::vector<float> x(f.dim);
    for (std::size_t j = 0; j < f.dim; ++j) x[j] = static_cast<float>(f.test_x[r * f.dim + j]);
    std::vector<double> p(f.k);
    same += GaussianNbPredictProba(v, x, p) == f.predict[r] ? 1 : 0;
    for (std::size_t c = 0; c < f.k; ++c) EXPECT_NEAR(p[c], f.proba[r][c], 1e-3) << "row " << r;
  }
  EXPECT_GE(same, 498U);
}

}  // namespace
}  // namespace underfoot::models
