#include "underfoot/models/train/unknown_detector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>
#include <vector>

#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

TEST(ScoreTable, ExactCdfAndConformalPValueByHand) {
  const ScoreTable t({3.0, 1.0, 2.0, 2.0});
  EXPECT_EQ(t.count(), 4U);
  EXPECT_DOUBLE_EQ(t.Cdf(0.5), 0.0);
  EXPECT_DOUBLE_EQ(t.Cdf(2.0), 3.0 / 4.0);  // 1, 2, 2
  EXPECT_DOUBLE_EQ(t.Cdf(5.0), 1.0);
  // p(s) = (1 + #{s_i >= s}) / (n + 1).
  EXPECT_DOUBLE_EQ(t.PValue(0.0), 5.0 / 5.0);
  EXPECT_DOUBLE_EQ(t.PValue(2.0), 4.0 / 5.0);  // 2, 2, 3
  EXPECT_DOUBLE_EQ(t.PValue(2.5), 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(t.PValue(3.5), 1.0 / 5.0);
  EXPECT_DOUBLE_EQ(ScoreTable().PValue(1.0), 1.0);
  EXPECT_THROW(ScoreTable({1.0, std::nan("")}), std::invalid_argument);
}

TEST(ScoreTable, ThinnedTableNeverGivesASmallerPValueAndStaysClose) {
  const std::size_t n = 10000;
  std::vector<double> s(n);
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<double>((i * 7919) % n);  // 0..n-1, shuffled
  const ScoreTable t(s);
  ASSERT_EQ(t.stored().size(), ScoreTable::kMaxStored);
  for (double q = -0.5; q < static_cast<double>(n) + 1; q += 37.25) {
    const double at_least = std::max(0.0, std::min(static_cast<double>(n), static_cast<double>(n) - std::ceil(q)));
    const double exact_p = (1.0 + at_least) / static_cast<double>(n + 1);
    EXPECT_GE(t.PValue(q) + 1e-15, exact_p) << q;
    EXPECT_LE(t.PValue(q) - exact_p, 1.0 / ScoreTable::kMaxStored + 1e-12) << q;
    const double exact_cdf = std::clamp(std::floor(q) + 1.0, 0.0, static_cast<double>(n)) / static_cast<double>(n);
    EXPECT_LE(t.Cdf(q), exact_cdf + 1e-15) << q;
    EXPECT_GE(t.Cdf(q), exact_cdf - 1.0 / ScoreTable::kMaxStored - 1e-12) << q;
  }
}

TEST(ScoreTable, CalibrationHoldsOnExchangeableScoresAndShiftedOnesAreFlagged) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> same(0.0, 1.0), shifted(3.0, 1.0);
  std::vector<double> cal(5000);
  for (double& v : cal) v = same(rng);
  const ScoreTable t(cal);
  std::size_t false_alarms = 0, detections = 0;
  const std::size_t m = 20000;
  for (std::size_t i = 0; i < m; ++i) {
    false_alarms += t.PValue(same(rng)) < 0.05 ? 1 : 0;
    detections += t.PValue(shifted(rng)) < 0.05 ? 1 : 0;
  }
  // P(p < alpha) <= alpha, and about alpha for continuous scores.
  EXPECT_NEAR(static_cast<double>(false_alarms) / m, 0.05, 0.01);
  // Phi(3 - 1.645) = 0.912 of the shifted ones lie above the 95 % quantile.
  EXPECT_NEAR(static_cast<double>(detections) / m, 0.912, 0.02);
}

TEST(UnknownDetector, DistanceIsTheMeanOfTheKNearestInZScaledUnitsByHand) {
  // One feature: 0, 2 (class 0) and 10, 12 (class 1); mean 6, population sd sqrt(26).
  const std::vector<double> x = {0.0, 2.0, 10.0, 12.0};
  const std::vector<std::int32_t> y = {0, 0, 1, 1};
  UnknownParams p;
  p.neighbours = 1;
  const auto one = UnknownDetector::Reference(p, x, 4, 1, y, 2, 1);
  EXPECT_DOUBLE_EQ(one.Distance(std::vector<double>{1.5}, 0), 0.5 / std::sqrt(26.0));
  EXPECT_DOUBLE_EQ(one.Distance(std::vector<double>{1.5}, 1), 8.5 / std::sqrt(26.0));
  p.neighbours = 2;
  const auto two = UnknownDetector::Reference(p, x, 4, 1, y, 2, 1);
  EXPECT_DOUBLE_EQ(two.Distance(std::vector<double>{1.5}, 0), (0.5 + 1.5) / 2 / std::sqrt(26.0));
  // A class without reference windows: the nearest of all classes'.
  const auto three = UnknownDetector::Reference(p, x, 4, 1, y, 3, 1);
  EXPECT_DOUBLE_EQ(three.Distance(std::vector<double>{11.0}, 2), 1.0 / std::sqrt(26.0));
  EXPECT_THROW((void)one.Distance(std::vector<double>{1.0, 2.0}, 0), std::invalid_argument);
  EXPECT_THROW(UnknownDetector::Reference(p, std::vector<double>{0.0, std::nan("")}, 2, 1,
                                          std::vector<std::int32_t>{0, 1}, 2, 1),
               std::invalid_argument);
}

TEST(UnknownDetector, ReservoirIsBoundedPerClass) {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (int i = 0; i < 1000; ++i) {
    x.push_back(i);
    x.push_back(-i);
    y.push_back(i < 900 ? 0 : 1);
  }
  UnknownParams p;
  p.reference_windows = 16;
  const auto d = UnknownDetector::Reference(p, x, 1000, 2, y, 2, 3);
  EXPECT_EQ(d.reference_rows(), 32U);
  EXPECT_EQ(std::count(d.reference_labels().begin(), d.reference_labels().end(), 0), 16);
  // Every kept row is a training row of its class.
  for (std::size_t r = 0; r < d.reference_rows(); ++r) {
    const double v = d.reference()[2 * r];
    EXPECT_EQ(d.reference()[2 * r + 1], -v);
    EXPECT_EQ(d.reference_labels()[r], v < 900 ? 0 : 1);
  }
}

UnknownDetector Calibrated() {
  std::mt19937_64 rng(9);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (int i = 0; i < 400; ++i) {
    const int c = i % 2;
    x.push_back(n(rng) + 4.0 * c);
    x.push_back(n(rng));
    y.push_back(c);
  }
  UnknownParams p;
  p.smoothing_windows = 3;
  p.reference_windows = 50;
  auto d = UnknownDetector::Reference(p, x, 400, 2, y, 2, 1);
  std::vector<double> doubt, dist;
  std::vector<std::uint32_t> group;
  for (int i = 0; i < 300; ++i) {
    const std::vector<double> q = {n(rng) + 4.0 * (i % 2), n(rng)};
    doubt.push_back(0.1 * std::fabs(n(rng)));
    dist.push_back(d.Distance(q, i % 2));
    group.push_back(static_cast<std::uint32_t>(i / 50));
  }
  d.Calibrate(doubt, dist, group);
  return d;
}

TEST(UnknownDetector, FarWindowsGetSmallPValuesAndTheFileRoundTrips) {
  const auto d = Calibrated();
  ASSERT_TRUE(d.calibrated());
  EXPECT_EQ(d.calibration_windows(), 300U);
  const std::vector<double> near = {0.1, 0.2}, far = {30.0, -30.0};
  const double p_near = d.PValue(d.Combine(0.05, d.Distance(near, 0)));
  const double p_far = d.PValue(d.Combine(0.9, d.Distance(far, 0)));
  EXPECT_GT(p_near, 0.2);
  EXPECT_DOUBLE_EQ(p_far, 1.0 / 301.0);  // beyond every calibration score
  const auto back = UnknownDetector::FromJson(d.ToJson(), 2, 2, "t");
  for (const auto& q : {near, far}) {
    EXPECT_EQ(back.Distance(q, 1), d.Distance(q, 1));
    EXPECT_EQ(back.PValue(back.Combine(0.3, back.Distance(q, 1))), d.PValue(d.Combine(0.3, d.Distance(q, 1))));
  }
}

TEST(UnknownDetector, DamagedFilesAreRefusedNamingTheField) {
  const auto j = Calibrated().ToJson();
  const auto refused = [&](nlohmann::json bad, const std::string& field, std::size_t dim = 2) {
    try {
      (void)UnknownDetector::FromJson(bad, dim, 2, "m.unknown");
      ADD_FAILURE() << "accepted: " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  refused(j, "mean", 3);
  auto a = j;
  a["alpha"] = 0.0;
  refused(a, "alpha");
  a = j;
  a["scale"][0] = -1.0;
  refused(a, "scale[0]");
  a = j;
  a["reference_labels"][0] = 7;
  refused(a, "reference_labels[0]");
  a = j;
  a["reference"].erase(0);
  refused(a, "reference");
  a = j;
  std::swap(a["score_table"]["stored"][0], a["score_table"]["stored"][5]);
  refused(a, "score_table.stored");
  a = j;
  a["score_table"]["count"] = 299;
  refused(a, "score_table");
  a = j;
  a.erase("distance_cdf");
  refused(a, "distance_cdf");
}

TEST(UnknownSmoother, MeanOfTheLastWindowsRestartingOnReset) {
  UnknownSmoother s(2);
  EXPECT_DOUBLE_EQ(s.Step(1.0), 1.0);
  EXPECT_DOUBLE_EQ(s.Step(2.0), 1.5);
  EXPECT_DOUBLE_EQ(s.Step(3.0), 2.5);
  s.Reset();
  EXPECT_DOUBLE_EQ(s.Step(7.0), 7.0);
  UnknownSmoother one(1);
  EXPECT_DOUBLE_EQ(one.Step(4.0), 4.0);
  EXPECT_DOUBLE_EQ(one.Step(5.0), 5.0);
}

}  // namespace
}  // namespace underfoot::models::train

// ---- Learning a class in the field: the kinds that take one without refitting (Classifier::AddClass).

namespace underfoot::models::train {
namespace {

TEST(LearnIncrementally, GaussianNbAddsTheClassByHandAndRemovesItAgain) {
  // Two classes, two rows each, one feature pair: fitted on 4 rows, priors 1/2.
  GaussianNbClassifier nb;
  const std::vector<double> x = {0.0, 0.0, 0.0, 2.0, 5.0, 5.0, 5.0, 7.0};
  nb.Fit(x, 4, 2, std::vector<std::int32_t>{0, 0, 1, 1}, 2);
  const auto before = nb.model();
  // The new class's rows (1, 2) and (3, 6): mean (2, 4), population variance (1, 4), smoothed by
  // 1e-9 x 4 (the largest of its own variances).
  ASSERT_TRUE(nb.AddClass(std::vector<double>{1.0, 2.0, 3.0, 6.0}, 2, 4));
  const auto& m = nb.model();
  ASSERT_EQ(m.num_classes(), 3U);
  EXPECT_DOUBLE_EQ(m.prior[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.prior[1], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.prior[2], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.mean[4], 2.0);
  EXPECT_DOUBLE_EQ(m.mean[5], 4.0);
  EXPECT_DOUBLE_EQ(m.var[4], 1.0 + 4e-9);
  EXPECT_DOUBLE_EQ(m.var[5], 4.0 + 4e-9);
  // The other classes are untouched.
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(m.mean[i], before.mean[i]);
    EXPECT_EQ(m.var[i], before.var[i]);
  }
  EXPECT_EQ(nb.Predict(std::vector<double>{2.0, 4.0}), 2);
  ASSERT_TRUE(nb.RemoveClass(2, 6));
  EXPECT_EQ(nb.model().prior, before.prior);
  EXPECT_EQ(nb.model().mean, before.mean);
  EXPECT_EQ(nb.model().var, before.var);
  EXPECT_THROW(nb.AddClass(std::vector<double>{1.0, std::nan("")}, 1, 4), std::invalid_argument);
  // A class without rows is never predicted (as TrainGaussianNb makes one).
  ASSERT_TRUE(nb.AddClass({}, 0, 4));
  EXPECT_EQ(nb.model().prior[2], 0.0);
  EXPECT_NE(nb.Predict(std::vector<double>{100.0, 100.0}), 2);
}

TEST(LearnIncrementally, KnnStoresTheClassStandardisedAsItsTrainingRows) {
  KnnParams p;
  p.k = 1;
  KnnClassifier knn(p);
  const std::vector<double> x = {0.0, 0.0, 1.0, 1.0, 4.0, 4.0, 5.0, 5.0};
  knn.Fit(x, 4, 2, std::vector<std::int32_t>{0, 0, 1, 1}, 2);
  const auto rows_before = knn.set().rows();
  ASSERT_TRUE(knn.AddClass(std::vector<double>{10.0, 10.0, 11.0, 11.0}, 2, 4));
  EXPECT_EQ(knn.NumClasses(), 3U);
  EXPECT_EQ(knn.set().rows(), rows_before + 2);
  // Standardised with the training mean and scale: the stored row is (10 - mean) / scale.
  ASSERT_FALSE(knn.mean().empty());  // standardize is the default
  EXPECT_DOUBLE_EQ(knn.set().Row(4)[0], (10.0 - knn.mean()[0]) / knn.scale()[0]);
  EXPECT_EQ(knn.Predict(std::vector<double>{10.4, 10.4}), 2);
  EXPECT_EQ(knn.Predict(std::vector<double>{0.2, 0.2}), 0);
  const auto back = KnnClassifier::FromJson(knn.ToJson());
  EXPECT_EQ(back->Predict(std::vector<double>{10.4, 10.4}), 2);
  ASSERT_TRUE(knn.RemoveClass(0, 6));
  EXPECT_EQ(knn.NumClasses(), 2U);
  EXPECT_EQ(knn.Predict(std::vector<double>{10.4, 10.4}), 1);  // the learned class, one down
  EXPECT_EQ(knn.Predict(std::vector<double>{4.2, 4.2}), 0);
}

TEST(LearnIncrementally, KindsThatCannotSayNoAndChangeNothing) {
  RandomForestParams p;
  p.num_trees = 3;
  RandomForestClassifier rf(p);
  rf.Fit(std::vector<double>{0.0, 1.0, 4.0, 5.0}, 4, 1, std::vector<std::int32_t>{0, 0, 1, 1}, 2);
  EXPECT_FALSE(rf.AddClass(std::vector<double>{9.0}, 1, 4));
  EXPECT_FALSE(rf.RemoveClass(0, 4));
  EXPECT_EQ(rf.NumClasses(), 2U);
}

}  // namespace
}  // namespace underfoot::models::train
