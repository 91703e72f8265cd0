// train::FitGaussianMixture (EM, Bishop 2006 section 9.2.2): parity with scikit-learn's
// GaussianMixture from an explicit start (fixture from tools/make_gmm_fixture.py,
// tests/fixtures/gmm_sklearn.json), our k-means++ start reaching sklearn's optimum, hand-computed
// densities and a hand-solvable fit, errors naming the place, JSON round trip, determinism.
#include "underfoot/models/train/gaussian_mixture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "support/fixture.hpp"

namespace underfoot::models::train {
namespace {

using nlohmann::json;

const json& Fixture() { return testing::LoadFixture("gmm_sklearn.json"); }

std::vector<double> Doubles(const json& a) { return a.get<std::vector<double>>(); }

/// Throws-with-message helper: the message of the std::invalid_argument `f` throws ("" if none).
template <typename F>
std::string InvalidArgumentMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_INVALID(stmt, fragment)                                                \
  do {                                                                                \
    const std::string msg_ = InvalidArgumentMessage([&] { (void)(stmt); });           \
    EXPECT_NE(msg_.find(fragment), std::string::npos) << "message: '" << msg_ << "'"; \
  } while (false)

/// Worst absolute and relative (to max(|expected|, floor)) differences of two equal-size arrays.
struct Worst {
  double abs = 0.0;
  double rel = 0.0;
  void Add(double got, double expected, double floor = 1.0) {
    const double d = std::abs(got - expected);
    abs = std::max(abs, d);
    rel = std::max(rel, d / std::max(std::abs(expected), floor));
  }
  void Add(const std::vector<double>& got, const std::vector<double>& expected, double floor = 1.0) {
    ASSERT_EQ(got.size(), expected.size());
    for (std::size_t i = 0; i < got.size(); ++i) Add(got[i], expected[i], floor);
  }
  void Merge(const Worst& o) {
    abs = std::max(abs, o.abs);
    rel = std::max(rel, o.rel);
  }
};

constexpr double kSklearnTolerance = 1e-10;  // relative to max(|expected|, 1)

TEST(GaussianMixtureSklearn, ExplicitStartMatchesFullAndDiagonal) {
  const json& f = Fixture().at("overlap");
  const std::size_t rows = f.at("rows"), dim = f.at("dim"), k = f.at("n_components");
  const std::vector<double> X = Doubles(f.at("X"));
  const std::vector<double> held = Doubles(f.at("held_out"));
  const std::size_t held_rows = held.size() / dim;
  Worst params_worst, bound_worst, score_worst, proba_worst;
  for (const json& c : f.at("cases")) {
    const std::string type = c.at("covariance_type");
    SCOPED_TRACE(type + " tol=" + std::to_string(c.at("tol").get<double>()));
    GaussianMixtureParams p;
    p.n_components = k;
    p.covariance = type == "full" ? CovarianceType::kFull : CovarianceType::kDiagonal;
    p.reg_covar = f.at("reg_covar");
    p.tol = c.at("tol");
    p.max_iter = c.at("max_iter");
    GaussianMixtureInit init{Doubles(f.at("weights_init")), Doubles(f.at("means_init")),
                             Doubles(c.at("covariances_init"))};
    const GaussianMixtureModel m = FitGaussianMixture(X, rows, dim, p, &init);

    EXPECT_EQ(m.n_iter, c.at("n_iter").get<int>());
    EXPECT_EQ(m.converged, c.at("converged").get<bool>());
    Worst w;
    w.Add(m.weights, Doubles(c.at("weights")));
    w.Add(m.means, Doubles(c.at("means")));
    w.Add(m.covariances, Doubles(c.at("covariances")));
    EXPECT_LE(w.rel, kSklearnTolerance);
    params_worst.Merge(w);

    Worst b;
    b.Add(m.lower_bound, c.at("lower_bound").get<double>());
    b.Add(m.Score(X, rows), c.at("score").get<double>());
    EXPECT_LE(b.rel, kSklearnTolerance);
    bound_worst.Merge(b);
    EXPECT_GE(m.Score(X, rows), m.lower_bound);  // EM does not decrease the likelihood

    const std::vector<double> ss = Doubles(c.at("score_samples"));
    const std::vector<std::int32_t> labels = c.at("predict").get<std::vector<std::int32_t>>();
    Worst s;
    for (std::size_t r = 0; r < rows; ++r) {
      const std::span<const double> x(X.data() + r * dim, dim);
      s.Add(m.ScoreSample(x), ss[r]);
      EXPECT_EQ(m.Predict(x), labels[r]) << "row " << r;
    }
    const std::vector<double> hs = Doubles(c.at("held_out_score_samples"));
    const std::vector<std::int32_t> hl = c.at("held_out_predict").get<std::vector<std::int32_t>>();
    const std::vector<double> hp = Doubles(c.at("held_out_predict_proba"));
    Worst pr;
    for (std::size_t r = 0; r < held_rows; ++r) {
      const std::span<const double> x(held.data() + r * dim, dim);
      s.Add(m.ScoreSample(x), hs[r]);
      EXPECT_EQ(m.Predict(x), hl[r]) << "held-out row " << r;
      std::vector<double> proba(k);
      m.PredictProba(x, proba);
      for (std::size_t j = 0; j < k; ++j) pr.Add(proba[j], hp[r * k + j]);
    }
    EXPECT_LE(s.rel, kSklearnTolerance);
    EXPECT_LE(pr.abs, kSklearnTolerance);
    score_worst.Merge(s);
    proba_worst.Merge(pr);
  }
  ::testing::Test::RecordProperty("params_max_abs", testing::Sci(params_worst.abs));
  ::testing::Test::RecordProperty("params_max_rel", testing::Sci(params_worst.rel));
  ::testing::Test::RecordProperty("lower_bound_score_max_abs", testing::Sci(bound_worst.abs));
  ::testing::Test::RecordProperty("score_samples_max_abs", testing::Sci(score_worst.abs));
  ::testing::Test::RecordProperty("score_samples_max_rel", testing::Sci(score_worst.rel));
  ::testing::Test::RecordProperty("predict_proba_max_abs", testing::Sci(proba_worst.abs));
  std::printf(
      "sklearn parity: weights/means/covariances max abs %s rel %s; lower_bound/score max abs %s; "
      "score_samples max abs %s rel %s; predict_proba max abs %s\n",
      testing::Sci(params_worst.abs).c_str(), testing::Sci(params_worst.rel).c_str(),
      testing::Sci(bound_worst.abs).c_str(), testing::Sci(score_worst.abs).c_str(),
      testing::Sci(score_worst.rel).c_str(), testing::Sci(proba_worst.abs).c_str());
}

TEST(GaussianMixtureSklearn, KMeansPlusPlusStartReachesSklearnOptimum) {
  const json& f = Fixture().at("separated");
  const std::size_t rows = f.at("rows"), dim = f.at("dim"), k = f.at("n_components");
  const std::vector<double> X = Doubles(f.at("X"));
  const std::vector<std::int32_t> expected = f.at("labels").get<std::vector<std::int32_t>>();
  GaussianMixtureParams p;
  p.n_components = k;
  p.n_init = 5;
  p.tol = 1e-10;
  p.max_iter = 1000;
  p.seed = 7;
  const GaussianMixtureModel m = FitGaussianMixture(X, rows, dim, p);
  EXPECT_TRUE(m.converged);
  const double diff = std::abs(m.lower_bound - f.at("lower_bound").get<double>());
  EXPECT_LE(diff, 1e-6);
  EXPECT_NEAR(m.Score(X, rows), f.at("score").get<double>(), 1e-6);
  ::testing::Test::RecordProperty("lower_bound_abs_diff", testing::Sci(diff));
  std::printf("k-means++ start (n_init 5) vs sklearn (n_init 10): |lower bound difference| %s after %d iterations\n",
              testing::Sci(diff).c_str(), m.n_iter);
  // Same partition up to a permutation: the map ours -> sklearn's must be a bijection.
  std::map<std::int32_t, std::int32_t> to_sklearn;
  std::set<std::int32_t> used;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::int32_t ours = m.Predict(std::span<const double>(X.data() + r * dim, dim));
    const auto [it, inserted] = to_sklearn.emplace(ours, expected[r]);
    if (inserted) {
      EXPECT_TRUE(used.insert(expected[r]).second) << "two of our components map to sklearn's " << expected[r];
    } else {
      EXPECT_EQ(it->second, expected[r]) << "row " << r;
    }
  }
  EXPECT_EQ(to_sklearn.size(), k);
}

// ---- hand-computed cases

TEST(GaussianMixtureHandComputed, ScoreSampleOneDimensional) {
  GaussianMixtureModel m;
  m.dim = 1;
  m.n_components = 2;
  m.covariance = CovarianceType::kDiagonal;
  m.weights = {0.25, 0.75};
  m.means = {-1.0, 5.0};
  m.covariances = {1.0, 4.0};
  const double pi = std::numbers::pi;
  for (const double x : {-3.0, -1.0, 0.0, 2.0, 5.0, 11.0}) {
    const double p = 0.25 * std::exp(-0.5 * (x + 1.0) * (x + 1.0)) / std::sqrt(2.0 * pi) +
                     0.75 * std::exp(-0.5 * (x - 5.0) * (x - 5.0) / 4.0) / std::sqrt(8.0 * pi);
    EXPECT_NEAR(m.ScoreSample(std::span<const double>(&x, 1)), std::log(p), 1e-14) << "x = " << x;
  }
  // The same as a full 1 x 1 covariance, with and without the cached factor.
  GaussianMixtureModel full = m;
  full.covariance = CovarianceType::kFull;
  const double x = 0.5;
  const double without_cache = full.ScoreSample(std::span<const double>(&x, 1));
  full.UpdateCholesky();
  EXPECT_EQ(full.ScoreSample(std::span<const double>(&x, 1)), without_cache);
  EXPECT_NEAR(without_cache, m.ScoreSample(std::span<const double>(&x, 1)), 1e-15);
}

TEST(GaussianMixtureHandComputed, ScoreSampleFullTwoDimensional) {
  // One component, covariance [[2, 1], [1, 2]]: det 3, inverse [[2, -1], [-1, 2]] / 3.
  GaussianMixtureModel m;
  m.dim = 2;
  m.n_components = 1;
  m.weights = {1.0};
  m.means = {1.0, -1.0};
  m.covariances = {2.0, 1.0, 1.0, 2.0};
  const std::vector<double> x = {2.0, 1.0};  // d = (1, 2): d^T S^-1 d = (2 - 4 + 8) / 3 = 2
  const double expected = -std::log(2.0 * std::numbers::pi) - 0.5 * std::log(3.0) - 0.5 * 2.0;
  EXPECT_NEAR(m.ScoreSample(x), expected, 1e-14);
  std::vector<double> proba(1);
  m.PredictProba(x, proba);
  EXPECT_EQ(proba[0], 1.0);
}

TEST(GaussianMixtureHandComputed, FitTwoPointsPerComponent) {
  // Two far apart pairs: every responsibility is exactly 0 or 1, so EM stops at the pair means
  // (1 and 1001) with variance 1 (+ reg_covar) and weights 1/2, whichever rows k-means++ picks.
  const std::vector<double> X = {0.0, 1000.0, 2.0, 1002.0};
  for (const CovarianceType type : {CovarianceType::kFull, CovarianceType::kDiagonal}) {
    GaussianMixtureParams p;
    p.covariance = type;
    p.reg_covar = 1e-6;
    const GaussianMixtureModel m = FitGaussianMixture(X, 4, 1, p);
    EXPECT_TRUE(m.converged);
    const std::size_t low = m.means[0] < m.means[1] ? 0 : 1;
    EXPECT_NEAR(m.means[low], 1.0, 1e-13);
    EXPECT_NEAR(m.means[1 - low], 1001.0, 1e-10);
    EXPECT_NEAR(m.covariances[low], 1.0 + 1e-6, 1e-13);
    EXPECT_NEAR(m.covariances[1 - low], 1.0 + 1e-6, 1e-9);
    EXPECT_NEAR(m.weights[0], 0.5, 1e-14);
    EXPECT_NEAR(m.weights[1], 0.5, 1e-14);
    // log p(1) = log(1/2) + log N(1 | 1, 1 + 1e-6)
    const double one = 1.0;
    const double expected = std::log(0.5) - 0.5 * std::log(2.0 * std::numbers::pi * (1.0 + 1e-6));
    EXPECT_NEAR(m.ScoreSample(std::span<const double>(&one, 1)), expected, 1e-13);
    // The mean log-likelihood of the four rows, all at distance 1 from their mean.
    const double row = std::log(0.5) - 0.5 * std::log(2.0 * std::numbers::pi * (1.0 + 1e-6)) - 0.5 / (1.0 + 1e-6);
    EXPECT_NEAR(m.Score(X, 4), row, 1e-12);
    EXPECT_NEAR(m.lower_bound, row, 1e-12);
    EXPECT_EQ(m.Predict(std::span<const double>(&one, 1)), static_cast<std::int32_t>(low));
  }
}

TEST(GaussianMixtureHandComputed, PredictTiesGoToTheSmallestComponent) {
  GaussianMixtureModel m;
  m.dim = 1;
  m.n_components = 2;
  m.covariance = CovarianceType::kDiagonal;
  m.weights = {0.5, 0.5};
  m.means = {-1.0, 1.0};
  m.covariances = {1.0, 1.0};
  const double zero = 0.0;
  EXPECT_EQ(m.Predict(std::span<const double>(&zero, 1)), 0);
  std::vector<double> proba(2);
  m.PredictProba(std::span<const double>(&zero, 1), proba);
  EXPECT_EQ(proba[0], proba[1]);
  EXPECT_NEAR(proba[0], 0.5, 1e-15);
}

// ---- starts

std::vector<double> SeparatedBlobs() { return Doubles(Fixture().at("separated").at("X")); }

TEST(GaussianMixtureStart, MaxIterZeroReturnsTheStartAndPartialInitIsUsed) {
  const std::vector<double> X = SeparatedBlobs();
  const std::size_t rows = X.size() / 2;
  GaussianMixtureParams p;
  p.n_components = 3;
  p.max_iter = 0;
  GaussianMixtureInit init;
  init.means = {0.0, 0.0, 8.0, 1.0, 3.0, 9.0};
  const GaussianMixtureModel m = FitGaussianMixture(X, rows, 2, p, &init);
  EXPECT_EQ(m.n_iter, 0);
  EXPECT_FALSE(m.converged);
  EXPECT_EQ(m.means, init.means);
  EXPECT_DOUBLE_EQ(m.lower_bound, m.Score(X, rows));
  double total = 0.0;
  for (const double w : m.weights) total += w;
  EXPECT_NEAR(total, 1.0, 1e-12);
}

TEST(GaussianMixtureStart, KMeansPlusPlusSeedsAreDistinctAndSpread) {
  const std::vector<double> X = SeparatedBlobs();
  const std::size_t rows = X.size() / 2;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const std::vector<std::size_t> s = KMeansPlusPlusSeeds(X, rows, 2, 3, seed);
    ASSERT_EQ(s.size(), 3U);
    // The blobs are interleaved (row i belongs to blob i % 3) and far apart: D^2 sampling with
    // 3 local trials puts one seed in each.
    std::set<std::size_t> blobs;
    for (const std::size_t i : s) blobs.insert(i % 3);
    EXPECT_EQ(blobs.size(), 3U) << "seed " << seed;
    EXPECT_EQ(KMeansPlusPlusSeeds(X, rows, 2, 3, seed), s);
  }
  // All rows equal: the lowest-index unchosen rows fill up.
  const std::vector<double> same(10, 2.5);
  const std::vector<std::size_t> s = KMeansPlusPlusSeeds(same, 5, 2, 5, 3);
  EXPECT_EQ(std::set<std::size_t>(s.begin(), s.end()).size(), 5U);
}

TEST(GaussianMixtureDeterminism, SameSeedSameModelOtherSeedsConverge) {
  const std::vector<double> X = Doubles(Fixture().at("overlap").at("X"));
  const std::size_t rows = X.size() / 3;
  GaussianMixtureParams p;
  p.n_components = 3;
  p.n_init = 3;
  p.max_iter = 500;
  p.seed = 11;
  const GaussianMixtureModel a = FitGaussianMixture(X, rows, 3, p);
  const GaussianMixtureModel b = FitGaussianMixture(X, rows, 3, p);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_EQ(a.means, b.means);
  EXPECT_EQ(a.covariances, b.covariances);
  EXPECT_EQ(a.cholesky, b.cholesky);
  EXPECT_EQ(a.lower_bound, b.lower_bound);
  EXPECT_EQ(a.n_iter, b.n_iter);
  EXPECT_EQ(a.converged, b.converged);
  EXPECT_TRUE(a.converged);
  for (const std::uint64_t seed : {1ULL, 2ULL, 99ULL}) {
    p.seed = seed;
    for (const CovarianceType type : {CovarianceType::kFull, CovarianceType::kDiagonal}) {
      p.covariance = type;
      const GaussianMixtureModel c = FitGaussianMixture(X, rows, 3, p);
      EXPECT_TRUE(c.converged) << "seed " << seed;
      EXPECT_TRUE(std::isfinite(c.lower_bound));
      EXPECT_GE(c.Score(X, rows), c.lower_bound);
    }
  }
  // n_init keeps the best start: with more starts the bound cannot get worse.
  p.covariance = CovarianceType::kFull;
  p.seed = 11;
  p.n_init = 1;
  const GaussianMixtureModel one = FitGaussianMixture(X, rows, 3, p);
  EXPECT_GE(a.lower_bound, one.lower_bound);
}

// ---- errors

TEST(GaussianMixtureErrors, InputAndParamsAreNamed) {
  std::vector<double> X = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0};  // 4 x 2
  X[7] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2), "FitGaussianMixture: X[row 3, column 1] = nan is not finite");
  X[7] = 7.0;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 0), "FitGaussianMixture: dim must be > 0");
  EXPECT_INVALID(FitGaussianMixture(X, 3, 2), "X has 8 values, expected rows * dim = 3 * 2 = 6");
  EXPECT_INVALID(FitGaussianMixture(X, 0, 2), "no rows");
  GaussianMixtureParams p;
  p.n_components = 5;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.n_components = 5 exceeds rows = 4");
  p = {};
  p.n_components = 0;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.n_components must be > 0");
  p = {};
  p.reg_covar = -1e-3;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.reg_covar = -0.001");
  p = {};
  p.tol = std::numeric_limits<double>::quiet_NaN();
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.tol = nan");
  p = {};
  p.max_iter = -1;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.max_iter = -1");
  p = {};
  p.n_init = 0;
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, p), "params.n_init = 0");
  EXPECT_INVALID(KMeansPlusPlusSeeds(X, 4, 2, 5, 1), "KMeansPlusPlusSeeds: k = 5 exceeds rows = 4");
  EXPECT_INVALID(KMeansPlusPlusSeeds(X, 4, 2, 0, 1), "KMeansPlusPlusSeeds: k must be > 0");
}

TEST(GaussianMixtureErrors, InitIsChecked) {
  const std::vector<double> X = {0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0};  // 4 x 2, k = 2
  GaussianMixtureInit init;
  init.weights = {0.5, 0.25, 0.25};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->weights has 3 values, expected 0 or 2");
  init.weights = {0.5, 0.6};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->weights sum to 1.1");
  init.weights = {1.5, -0.5};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->weights[0] = 1.5 is not in [0, 1]");
  init.weights = {};
  init.means = {0.0, 1.0, 2.0};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->means has 3 values, expected 0 or 4");
  init.means = {0.0, 1.0, 2.0, std::numeric_limits<double>::infinity()};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->means[3] = inf is not finite");
  init.means = {};
  init.covariances = {1.0, 0.0, 0.0, 1.0};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->covariances has 4 values, expected 0 or 8");
  init.covariances = {1.0, 0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 1.0};  // component 1 indefinite
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init),
                 "init->covariances: the covariance of component 1 is not positive definite");
  init.covariances = {1.0, 0.5, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0};
  EXPECT_INVALID(FitGaussianMixture(X, 4, 2, {}, &init), "init->covariances: component 0 is not symmetric");
}

TEST(GaussianMixtureErrors, CollapsedComponentWithoutRegularisation) {
  // Three identical rows and three spread ones: with reg_covar = 0 the component on the identical
  // rows has a zero covariance that nothing can fix; reg_covar > 0 fits.
  const std::vector<double> X = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 10.0, 10.0, 10.0, 11.0, 11.0, 10.0};
  GaussianMixtureParams p;
  p.reg_covar = 0.0;
  EXPECT_INVALID(FitGaussianMixture(X, 6, 2, p), "is not positive definite");
  EXPECT_INVALID(FitGaussianMixture(X, 6, 2, p), "params.reg_covar = 0");
  p.reg_covar = 1e-6;
  EXPECT_NO_THROW((void)FitGaussianMixture(X, 6, 2, p));
}

TEST(GaussianMixtureErrors, PredictionInputsAreChecked) {
  const std::vector<double> X = SeparatedBlobs();
  GaussianMixtureParams p;
  p.n_components = 3;
  const GaussianMixtureModel m = FitGaussianMixture(X, X.size() / 2, 2, p);
  const std::vector<double> three = {1.0, 2.0, 3.0};
  EXPECT_INVALID(m.ScoreSample(three), "GaussianMixtureModel::ScoreSample: x has 3 values, the model has dim = 2");
  EXPECT_INVALID(m.Predict(three), "GaussianMixtureModel::Predict: x has 3 values");
  std::vector<double> out(3);
  EXPECT_INVALID(m.PredictProba(three, out), "GaussianMixtureModel::PredictProba: x has 3 values");
  std::vector<double> short_out(2);
  EXPECT_INVALID(m.PredictProba(std::span<const double>(three.data(), 2), short_out),
                 "out has 2 values, expected n_components = 3");
  EXPECT_INVALID(m.Score(three, 2), "GaussianMixtureModel::Score: X has 3 values, expected rows * dim = 2 * 2 = 4");
  const std::vector<double> nan = {1.0, std::numeric_limits<double>::quiet_NaN()};
  EXPECT_INVALID(m.ScoreSample(nan), "x[1] = nan is not finite");
  const GaussianMixtureModel empty;
  EXPECT_INVALID(empty.ScoreSample(three), "the model is empty");
}

// ---- JSON

TEST(GaussianMixtureJson, RoundTripIsBitIdentical) {
  const std::vector<double> X = Doubles(Fixture().at("overlap").at("X"));
  for (const CovarianceType type : {CovarianceType::kFull, CovarianceType::kDiagonal}) {
    GaussianMixtureParams p;
    p.n_components = 3;
    p.covariance = type;
    const GaussianMixtureModel m = FitGaussianMixture(X, X.size() / 3, 3, p);
    const GaussianMixtureModel r = GaussianMixtureFromJson(json::parse(GaussianMixtureToJson(m).dump()));
    EXPECT_EQ(r.dim, m.dim);
    EXPECT_EQ(r.n_components, m.n_components);
    EXPECT_EQ(r.covariance, m.covariance);
    EXPECT_EQ(r.weights, m.weights);
    EXPECT_EQ(r.means, m.means);
    EXPECT_EQ(r.covariances, m.covariances);
    EXPECT_EQ(r.cholesky, m.cholesky);
    EXPECT_EQ(r.converged, m.converged);
    EXPECT_EQ(r.n_iter, m.n_iter);
    EXPECT_EQ(r.lower_bound, m.lower_bound);
    EXPECT_EQ(r.Score(X, X.size() / 3), m.Score(X, X.size() / 3));
  }
}

TEST(GaussianMixtureJson, TamperedFieldsAreNamed) {
  const std::vector<double> X = SeparatedBlobs();
  GaussianMixtureParams p;
  p.n_components = 3;
  const json good = GaussianMixtureToJson(FitGaussianMixture(X, X.size() / 2, 2, p));
  json j = good;
  j["weights"][0] = j["weights"][0].get<double>() + 1e-6;
  EXPECT_INVALID(GaussianMixtureFromJson(j), "GaussianMixtureFromJson: field 'weights' sum to");
  j = good;
  j["covariances"][0] = -1.0;
  EXPECT_INVALID(GaussianMixtureFromJson(j),
                 "field 'covariances': the covariance of component 0 is not positive definite");
  j = good;
  j["covariances"][1] = j["covariances"][1].get<double>() + 0.5;
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'covariances': component 0 is not symmetric");
  j = good;
  j["means"].erase(0);
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'means' has 5 values, expected 6");
  j = good;
  j["means"][2] = "x";
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'means'[2] must be a number");
  j = good;
  j.erase("lower_bound");
  EXPECT_INVALID(GaussianMixtureFromJson(j), "missing field 'lower_bound'");
  j = good;
  j["covariance"] = "spherical";
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'covariance' = \"spherical\"");
  j = good;
  j["type"] = "knn";
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'type' = \"knn\"");
  j = good;
  j["n_iter"] = -3;
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'n_iter'");
  j = good;
  j["weights"][1] = -0.1;
  EXPECT_INVALID(GaussianMixtureFromJson(j), "field 'weights'[1] = -0.1 is not in [0, 1]");
}

}  // namespace
}  // namespace underfoot::models::train
