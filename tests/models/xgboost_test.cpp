// train::XgboostClassifier (libxgboost 1.7 C API) against python xgboost 1.7.4 with the same
// parameters and nthread = 1 (tools/make_detector_fixture.py): margins and probabilities; in-place
// single-row prediction against DMatrix prediction; damaged boosters refused naming the field;
// the single-row latency of both prediction paths.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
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

XgboostParams ParamsOf(const nlohmann::json& cs) {
  XgboostParams p;
  p.num_rounds = cs.at("num_rounds").get<std::size_t>();
  p.max_depth = cs.at("max_depth").get<std::size_t>();
  p.eta = cs.at("eta").get<double>();
  p.subsample = cs.at("subsample").get<double>();
  p.colsample = cs.at("colsample").get<double>();
  p.min_child_weight = cs.at("min_child_weight").get<double>();
  p.lambda = cs.at("lambda").get<double>();
  p.seed = cs.at("seed").get<std::uint64_t>();
  p.nthread = 1;
  return p;
}

TEST(XgboostPythonParity, MarginsAndProbabilitiesMatch) {
  const auto& pj = Fixture().at("problem");
  const auto d = detector_testing::LoadData(pj);
  for (const auto& cs : pj.at("xgboost")) {
    SCOPED_TRACE(cs.at("num_rounds").dump() + " rounds, subsample " + cs.at("subsample").dump());
    XgboostClassifier c(ParamsOf(cs));
    c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
    double margin_diff = 0.0, proba_diff = 0.0;
    std::vector<float> margin(3);
    std::vector<double> p(3);
    for (std::size_t r = 0; r < d.TestRows(); ++r) {
      c.model().booster.Margins(d.TestRow(r), margin);
      c.PredictProba(d.TestRow(r), p);
      for (std::size_t k = 0; k < 3; ++k) {
        margin_diff = std::max(margin_diff, std::abs(static_cast<double>(margin[k]) - cs.at("margin")[r][k].get<double>()));
        proba_diff = std::max(proba_diff, std::abs(p[k] - cs.at("proba")[r][k].get<double>()));
      }
    }
    std::cout << "[ xgboost " << cs.at("num_rounds") << " rounds, subsample " << cs.at("subsample") << " ] vs python xgboost "
              << Fixture().at("xgboost_version").get<std::string>() << ": max margin difference " << underfoot::testing::Sci(margin_diff)
              << ", max probability difference " << underfoot::testing::Sci(proba_diff) << "\n";
    RecordProperty("margin_difference", underfoot::testing::Sci(margin_diff));
    RecordProperty("proba_difference", underfoot::testing::Sci(proba_diff));
    EXPECT_EQ(margin_diff, 0.0);  // the same library, the same float sums
    EXPECT_LE(proba_diff, 1e-6);  // python's softmax is in float, ours in double
  }
}

TEST(XgboostClassifier, InPlacePredictionEqualsDMatrixPredictionAndIsTimed) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 20});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const XgboostBooster& b = c.model().booster;
  const std::vector<float> batch = b.MarginsBatch(d.test_x, d.TestRows(), d.dim);
  std::vector<float> one(3);
  for (std::size_t r = 0; r < d.TestRows(); ++r) {
    b.Margins(d.TestRow(r), one);
    for (std::size_t k = 0; k < 3; ++k) EXPECT_EQ(one[k], batch[r * 3 + k]) << r;
  }
  using Clock = std::chrono::steady_clock;
  constexpr std::size_t kLoops = 400;
  auto t0 = Clock::now();
  for (std::size_t i = 0; i < kLoops; ++i) b.Margins(d.TestRow(i % d.TestRows()), one);
  const double inplace_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kLoops;
  t0 = Clock::now();
  for (std::size_t i = 0; i < kLoops; ++i) (void)b.MarginsBatch(d.TestRow(i % d.TestRows()), 1, d.dim);
  const double dmatrix_us = std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / kLoops;
  std::cout << "[ xgboost ] single-row prediction (20 rounds x 3 trees): in-place " << inplace_us << " us, through a DMatrix per call "
            << dmatrix_us << " us\n";
  RecordProperty("inplace_us", std::to_string(inplace_us));
  RecordProperty("dmatrix_us", std::to_string(dmatrix_us));
}

TEST(XgboostClassifier, DamagedBoosterIsRefusedNamingTheField) {
  const auto d = detector_testing::LoadData(Fixture().at("problem"));
  XgboostClassifier c(XgboostParams{.num_rounds = 3});
  c.Fit(d.train_x, d.TrainRows(), d.dim, d.train_y, d.num_classes);
  const nlohmann::json good = c.ToJson();
  ASSERT_NO_THROW(ClassifierFromJson(good));
  const auto error_of = [](const nlohmann::json& j) -> std::string {
    try {
      ClassifierFromJson(j);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  nlohmann::json j = good;
  j["booster"] = "not base64!";
  EXPECT_NE(error_of(j).find("field 'booster' is not a valid xgboost model: base64"), std::string::npos) << error_of(j);
  j = good;
  const std::string blob = good["booster"].get<std::string>();
  j["booster"] = blob.substr(0, blob.size() / 2 / 4 * 4);  // truncated
  EXPECT_NE(error_of(j).find("field 'booster' is not a valid xgboost model"), std::string::npos) << error_of(j);
  j = good;
  j["dim"] = 5;
  EXPECT_NE(error_of(j).find("field 'booster' has 6 features, field 'dim' says 5"), std::string::npos) << error_of(j);
  j = good;
  j["params"]["num_rounds"] = 4;
  EXPECT_NE(error_of(j).find("field 'booster' has 3 rounds, params.num_rounds says 4"), std::string::npos) << error_of(j);
  j = good;
  j["classes"] = {0, 1};
  EXPECT_NE(error_of(j).find("expected 2 classes"), std::string::npos) << error_of(j);
  j = good;
  j["params"]["eta"] = 0.0;
  EXPECT_NE(error_of(j).find("params.eta = 0"), std::string::npos) << error_of(j);
}

TEST(XgboostClassifier, Base64RoundTrips) {
  for (std::size_t n = 0; n < 10; ++n) {
    std::vector<std::uint8_t> bytes;  // push_back: GCC 12 -O3 misreads an indexed fill of size 0
    for (std::size_t i = 0; i < n; ++i) bytes.push_back(static_cast<std::uint8_t>(251 * i + 7));
    EXPECT_EQ(Base64Decode(Base64Encode(bytes)), bytes) << n;
  }
  EXPECT_EQ(Base64Encode(std::vector<std::uint8_t>{'M', 'a'}), "TWE=");
  EXPECT_THROW(Base64Decode("TWE"), std::invalid_argument);
  EXPECT_THROW(Base64Decode("T=E="), std::invalid_argument);
}

TEST(XgboostClassifier, ParametersAreCheckedNamingTheField) {
  const std::vector<double> x{0, 1, 2, 3};
  const std::vector<std::int32_t> y{0, 1, 0, 1};
  const auto error_of = [&](const XgboostParams& p) -> std::string {
    try {
      XgboostClassifier(p).Fit(x, 4, 1, y, 2);
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of({.num_rounds = 0}).find("params.num_rounds = 0"), std::string::npos);
  EXPECT_NE(error_of({.eta = 1.5}).find("params.eta = 1.5 must be in (0, 1]"), std::string::npos);
  EXPECT_NE(error_of({.subsample = 0.0}).find("params.subsample"), std::string::npos);
  EXPECT_NE(error_of({.colsample = 2.0}).find("params.colsample"), std::string::npos);
  EXPECT_NE(error_of({.lambda = -1.0}).find("params.lambda"), std::string::npos);
  EXPECT_NE(error_of({.nthread = 0}).find("params.nthread"), std::string::npos);
  EXPECT_NE(error_of({.tree_method = "gpu_hist"}).find("params.tree_method = \"gpu_hist\""), std::string::npos);
}

}  // namespace
}  // namespace underfoot::models::train
