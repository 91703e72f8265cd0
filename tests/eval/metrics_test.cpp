#include "underfoot/eval/metrics.hpp"

#include <gtest/gtest.h>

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
}  // namespace
}  // namespace underfoot::eval
