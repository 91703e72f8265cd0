// train::LogisticRegressionClassifier (multinomial L2, our L-BFGS) against scikit-learn's
// LogisticRegression(multi_class="multinomial") on z-scored fixture data
// (tools/make_detector_fixture.py): coefficients, intercepts and probabilities.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <stdexcept>
#include <string>
#include <vector>

#include "detector_fixture.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

using detector_testing::Fixture;

struct Diff {
  double coef = 0, intercept = 0, proba = 0;
};

Diff Compare(const LogisticRegressionClassifier& c, const detector_testing::Data& d, const nlohmann::json& ref) {
  Diff diff;
  const LogisticRegressionModel& m = c.model();
  const auto& coef = ref.at("coef");
  for (std::size_t u = 0; u < 3; ++u) {
    for (std::size_t j = 0; j < d.dim; ++j)
      diff.coef = std::max(diff.coef, std::abs(m.coef[u * d.dim + j] - coef[u][j].get<double>()));
    diff.intercept = std::max(diff.intercept, std::abs(m.intercept[u] - ref.at("intercept")[u].get<double>()));
  }
  std::vector<double> p(3);
  for (std::size_t r = 0; r < d.TestRows(); ++r) {
    c.PredictProba(d.TestRow(r), p);
    for (std::size_t k = 0; k < 3; ++k)
      diff.proba = std::max(diff.proba, std::abs(p[k] - ref.at("proba")[r][k].get<double>()));
  }
  return diff;
}

// Tight reference: sklearn's newton-cg (its gradient at the solution <= 1e-7, stored in the
// fixture). sklearn's lbfgs stops on its relative-decrease test (ftol = 64 eps) with a gradient
// still ~1e-3 (C = 1) / 4e-5 (C = 0.05): we report how far that solution is, and require it only
// to be as close as its own residual gradient allows.
TEST(LogisticRegressionSklearnParity, CoefficientsAndProbabilitiesMatch) {
  const auto& pj = Fixture().at("problem");
  const auto d = detector_testing::LoadData(pj);
  for (const auto& cs : pj.at("logistic_regression")) {
    const double C = cs.at("C").get<double>();
    SCOPED_TRACE("C = " + std::to_string(C));
    LogisticRegressionClassifier c(LogisticRegressionParams{.C = C});
    c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
    EXPECT_LE(c.model().gradient_max, 1e-10);
    const Diff tight = Compare(c, d, cs.at("newton_cg"));
    const Diff loose = Compare(c, d, cs.at("lbfgs"));
    std::cout << "[ logistic_regression C=" << C << " ] " << c.model().iterations
              << " L-BFGS iterations; vs sklearn newton-cg: coef " << underfoot::testing::Sci(tight.coef)
              << ", intercept " << underfoot::testing::Sci(tight.intercept) << ", proba "
              << underfoot::testing::Sci(tight.proba) << "; vs sklearn lbfgs: coef "
              << underfoot::testing::Sci(loose.coef) << ", proba " << underfoot::testing::Sci(loose.proba) << "\n";
    RecordProperty("coef_vs_newton_cg_C" + std::to_string(C), underfoot::testing::Sci(tight.coef));
    RecordProperty("proba_vs_newton_cg_C" + std::to_string(C), underfoot::testing::Sci(tight.proba));
    EXPECT_LE(tight.coef, 1e-5);
    EXPECT_LE(tight.intercept, 1e-5);
    EXPECT_LE(tight.proba, 1e-6);
    const double lbfgs_residual = cs.at("lbfgs").at("max_gradient").get<double>();
    EXPECT_LE(loose.coef, 10 * lbfgs_residual);
    // The intercepts sum to 0, as sklearn's.
    double sum = 0;
    for (const double b : c.model().intercept) sum += b;
    EXPECT_NEAR(sum, 0.0, 1e-12);
  }
}

TEST(LogisticRegressionClassifier, ParametersAreCheckedNamingTheField) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<std::int32_t> y{0, 1, 0, 1};
  const auto error_of = [&](const LogisticRegressionParams& p) -> std::string {
    try {
      LogisticRegressionClassifier(p).Fit(x, 4, 1, y, 2);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of({.C = 0.0}).find("params.C = 0 must be a finite number > 0"), std::string::npos);
  EXPECT_NE(error_of({.tolerance = -1.0}).find("params.tolerance"), std::string::npos);
  EXPECT_NE(error_of({.max_iter = 0}).find("params.max_iter"), std::string::npos);
}

TEST(LogisticRegressionClassifier, SeparableDataStaysFiniteThanksToThePenalty) {
  const std::vector<double> x{-2, -1, 1, 2};
  const std::vector<std::int32_t> y{0, 0, 1, 1};
  LogisticRegressionClassifier c(LogisticRegressionParams{.C = 100.0});
  c.Fit(x, 4, 1, y, 2);
  for (const double w : c.model().coef) EXPECT_TRUE(std::isfinite(w));
  EXPECT_EQ(c.Predict(std::vector<double>{-3.0}), 0);
  EXPECT_EQ(c.Predict(std::vector<double>{3.0}), 1);
}

}  // namespace
}  // namespace underfoot::models::train
