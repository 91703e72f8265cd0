// train::ClassMap and the softmax over the trained classes (class_map.hpp): the map of the labels
// to the outputs and back, the start of training and of a prediction, and the three softmax
// variants the models keep (they pick different outputs only where rounding ties values).
#include "underfoot/models/train/class_map.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "underfoot/models/train/logistic_regression_train.hpp"

namespace underfoot::models::train {
namespace {

using ArgmaxOf = SoftmaxVariant::ArgmaxOf;
using MaxFrom = SoftmaxVariant::MaxFrom;

TEST(ClassMap, MapsTheTrainedClassesInAscendingOrder) {
  const std::vector<std::int32_t> y{4, 1, 4, 1, 5};
  const ClassMap map = MapTrainedClasses(y, 7);
  EXPECT_EQ(map.classes, (std::vector<std::int32_t>{1, 4, 5}));
  EXPECT_EQ(map.output_of, (std::vector<std::int32_t>{-1, 0, -1, -1, 1, 2, -1}));
  EXPECT_EQ(map.Output(1), 0);
  EXPECT_EQ(map.Output(5), 2);
}

TEST(ClassMap, StartTrainingSetsTheModelsShapeAndClasses) {
  const std::vector<std::int32_t> y{2, 2, 0};
  LogisticRegressionModel m;
  const ClassMap map = StartTraining(m, 3, y, 4);
  EXPECT_EQ(m.dim, 3U);
  EXPECT_EQ(m.num_classes, 4U);
  EXPECT_EQ(m.classes, (std::vector<std::int32_t>{0, 2}));
  EXPECT_EQ(map.classes, m.classes);
  EXPECT_EQ(map.Output(2), 1);
}

TEST(ClassMap, StartPredictionZeroesTheClassesAndAnswersForOneTrainedClass) {
  std::vector<double> out(5, -1.0);
  const std::vector<std::int32_t> one{2};
  const auto only = StartPrediction(one, 4, out);
  ASSERT_TRUE(only.has_value());
  EXPECT_EQ(*only, 2);
  EXPECT_EQ(out, (std::vector<double>{0.0, 0.0, 1.0, 0.0, -1.0}));  // out[4] is past num_classes

  std::vector<double> out2(4, -1.0);
  const std::vector<std::int32_t> two{0, 3};
  EXPECT_FALSE(StartPrediction(two, 4, out2).has_value());
  EXPECT_EQ(out2, (std::vector<double>{0.0, 0.0, 0.0, 0.0}));
}

TEST(ClassMap, SoftmaxInPlaceIsTheMaxShiftedSoftmax) {
  std::vector<double> z{1000.0, 1001.0, 998.5};  // exp(z) alone would overflow
  SoftmaxInPlace(z);
  const double e0 = std::exp(-1.0), e2 = std::exp(-2.5), sum = e0 + 1.0 + e2;
  EXPECT_EQ(z[0], e0 / sum);
  EXPECT_EQ(z[1], 1.0 / sum);
  EXPECT_EQ(z[2], e2 / sum);
}

TEST(ClassMap, SoftmaxToClassesWritesTheTrainedClassesOnly) {
  const std::vector<std::int32_t> classes{1, 3};
  std::vector<double> z{0.5, -0.25}, expected = z;
  SoftmaxInPlace(expected);
  std::vector<double> out(5, -1.0);
  EXPECT_EQ(SoftmaxToClasses(classes, z, {MaxFrom::kFirstScore, ArgmaxOf::kProbabilities}, out), 1);
  EXPECT_EQ(out, (std::vector<double>{-1.0, expected[0], -1.0, expected[1], -1.0}));
}

TEST(ClassMap, TheVariantsDifferOnlyWhereRoundingTiesValues) {
  // exp(-1e-17) rounds to 1 and the three probabilities to 1/3: the largest score is output 2, the
  // first largest exponential output 1, the first largest probability output 0.
  const std::vector<std::int32_t> classes{0, 2, 5};
  const std::vector<double> scores{-6e-17, -1e-17, 0.0};
  const auto predict = [&](ArgmaxOf argmax_of, MaxFrom max_from, std::vector<double>& out) {
    std::vector<double> z = scores;
    return SoftmaxToClasses(classes, z, {max_from, argmax_of}, out);
  };
  std::vector<double> a(6, 0.0), b(6, 0.0), c(6, 0.0), d(6, 0.0);
  EXPECT_EQ(predict(ArgmaxOf::kScores, MaxFrom::kFirstScore, a), 5);
  EXPECT_EQ(predict(ArgmaxOf::kExponentials, MaxFrom::kMinusInfinity, b), 2);
  EXPECT_EQ(predict(ArgmaxOf::kProbabilities, MaxFrom::kFirstScore, c), 0);
  EXPECT_EQ(predict(ArgmaxOf::kProbabilities, MaxFrom::kMinusInfinity, d), 0);
  // The probabilities themselves are the same in every variant.
  EXPECT_EQ(a, b);
  EXPECT_EQ(a, c);
  EXPECT_EQ(a, d);
  EXPECT_EQ(a[1], 0.0);
  EXPECT_NEAR(a[0] + a[2] + a[5], 1.0, 1e-15);
}

}  // namespace
}  // namespace underfoot::models::train
