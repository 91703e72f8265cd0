#include "underfoot/eval/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

namespace underfoot::eval {
namespace {

TEST(BinaryCounts, AccuracyAndPrecisionByHand) {
  BinaryCounts b;
  // 3 TP, 1 FN, 2 FP, 4 TN.
  for (int i = 0; i < 3; ++i) b.Add(true, true);
  b.Add(true, false);
  for (int i = 0; i < 2; ++i) b.Add(false, true);
  for (int i = 0; i < 4; ++i) b.Add(false, false);
  EXPECT_DOUBLE_EQ(b.Accuracy(), 7.0 / 10.0);
  EXPECT_DOUBLE_EQ(b.Precision(), 3.0 / 5.0);
  EXPECT_DOUBLE_EQ(b.Recall(), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(BinaryCounts{}.Precision(), 0.0);
}

TEST(ConfusionMatrix, RowNormalisedMeanDiagonalAndPrecision) {
  ConfusionMatrix m(2);
  // truth 0: 3 right, 1 wrong; truth 1: 1 right, 1 wrong (unequal rows).
  for (int i = 0; i < 3; ++i) m.Add(0, 0);
  m.Add(0, 1);
  m.Add(1, 1);
  m.Add(1, 0);
  EXPECT_DOUBLE_EQ(m.RowNormalised(0, 0), 0.75);
  EXPECT_DOUBLE_EQ(m.RowNormalised(1, 0), 0.5);
  EXPECT_DOUBLE_EQ(m.MeanDiagonalAccuracy(), (0.75 + 0.5) / 2);
  EXPECT_DOUBLE_EQ(m.Accuracy(), 4.0 / 6.0);
  EXPECT_DOUBLE_EQ(m.Precision(0), 3.0 / 4.0);  // column 0: 3 + 1
  EXPECT_DOUBLE_EQ(m.Precision(1), 1.0 / 2.0);
  EXPECT_DOUBLE_EQ(m.AveragePrecision(), 0.625);
  EXPECT_THROW(m.Add(2, 0), std::out_of_range);
}

}  // namespace
}  // namespace underfoot::eval

namespace underfoot::eval {
namespace {
TEST(ConfusionMatrixPerClass, RecallF1AndSupportByHand) {
  ConfusionMatrix m(2);
  // truth 0: 3 right, 1 as class 1; truth 1: 2 as class 0, 4 right.
  for (int i = 0; i < 3; ++i) m.Add(0, 0);
  m.Add(0, 1);
  for (int i = 0; i < 2; ++i) m.Add(1, 0);
  for (int i = 0; i < 4; ++i) m.Add(1, 1);
  EXPECT_DOUBLE_EQ(m.Precision(0), 3.0 / 5.0);
  EXPECT_DOUBLE_EQ(m.Recall(0), 3.0 / 4.0);
  EXPECT_DOUBLE_EQ(m.F1(0), 2 * 0.6 * 0.75 / 1.35);
  EXPECT_DOUBLE_EQ(m.Recall(1), 4.0 / 6.0);
  EXPECT_EQ(m.Support(0), 4U);
  EXPECT_EQ(m.Support(1), 6U);
  ConfusionMatrix empty(2);
  EXPECT_EQ(empty.F1(0), 0.0);
}

TEST(Auroc, EqualsScikitLearnWithTies) {
  // sklearn.metrics.roc_auc_score([0]*5 + [1]*4, neg + pos) = 0.65; roc_curve(..., drop_intermediate=False).
  const std::vector<double> neg = {0.1, 0.4, 0.35, 0.8, 0.4}, pos = {0.4, 0.9, 0.65, 0.2};
  EXPECT_DOUBLE_EQ(Auroc(neg, pos), 0.65);
  const std::vector<std::pair<double, double>> expected = {{0.0, 0.0},  {0.0, 0.25}, {0.2, 0.25}, {0.2, 0.5},
                                                           {0.6, 0.75}, {0.8, 0.75}, {0.8, 1.0},  {1.0, 1.0}};
  const auto roc = RocCurve(neg, pos);
  ASSERT_EQ(roc.size(), expected.size());
  for (std::size_t i = 0; i < roc.size(); ++i) {
    EXPECT_DOUBLE_EQ(roc[i].first, expected[i].first) << i;
    EXPECT_DOUBLE_EQ(roc[i].second, expected[i].second) << i;
  }
  // Perfect separation, perfect inversion, and no data.
  EXPECT_DOUBLE_EQ(Auroc(std::vector<double>{0.0, 0.1}, std::vector<double>{0.5}), 1.0);
  EXPECT_DOUBLE_EQ(Auroc(std::vector<double>{0.5}, std::vector<double>{0.0, 0.1}), 0.0);
  EXPECT_TRUE(std::isnan(Auroc(std::vector<double>{}, pos)));
  EXPECT_TRUE(RocCurve(neg, std::vector<double>{}).empty());
  // Thinning keeps both ends.
  std::vector<double> many_neg, many_pos;
  for (int i = 0; i < 1000; ++i) {
    many_neg.push_back(i);
    many_pos.push_back(i + 0.5);
  }
  const auto thin = RocCurve(many_neg, many_pos, 50);
  ASSERT_EQ(thin.size(), 50U);
  EXPECT_EQ(thin.front(), (std::pair<double, double>{0.0, 0.0}));
  EXPECT_EQ(thin.back(), (std::pair<double, double>{1.0, 1.0}));
}

}  // namespace
}  // namespace underfoot::eval
