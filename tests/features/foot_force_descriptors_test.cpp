#include "underfoot/features/foot_force_descriptors.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <span>
#include <vector>

namespace underfoot::features {
namespace {

core::SlidingWindowStats<16> Window(std::initializer_list<double> xs, std::size_t n) {
  auto s = core::SlidingWindowStats<16>::Make({.window_length = n}).value();
  for (const double x : xs) s.Step(x);
  return s;
}

// Window {3, 5, 4, 8} (N = 4), values worked out by hand:
//   RMS = sqrt((9 + 25 + 16 + 64) / 4) = sqrt(28.5)
//   MAV = (3 + 5 + 4 + 8) / 4 = 5
//   VAR = (9 + 25 + 16 + 64) / 3 = 38           (published: no mean subtraction)
//   WL  = |5-3| + |4-5| + |8-4| = 7
//   centred variance: mean 5, ((-2)^2 + 0 + (-1)^2 + 3^2) / 3 = 14/3
TEST(FootForceDescriptors, HandComputedTable1Values) {
  const auto s = Window({100, 3, 5, 4, 8}, 4);  // the 100 has left the window
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kRms), std::sqrt(28.5));
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kMav), 5.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kVar), 38.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kWaveformLength), 7.0);
  EXPECT_NEAR(ComputeDescriptor(s, Descriptor::kCentredVariance), 14.0 / 3.0, 1e-12);
}

TEST(FootForceDescriptors, NegativeValuesUseAbsoluteValues) {
  const auto s = Window({-2, 2}, 2);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kMav), 2.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kWaveformLength), 4.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kVar), 8.0);              // (4 + 4) / 1
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kCentredVariance), 8.0);  // mean 0
}

TEST(FootForceDescriptors, FirstSampleHasZeroVariance) {
  const auto s = Window({7}, 4);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kRms), 7.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kVar), 0.0);
  EXPECT_DOUBLE_EQ(ComputeDescriptor(s, Descriptor::kWaveformLength), 0.0);
}

TEST(FootForceDescriptors, NamesRoundTrip) {
  for (std::size_t i = 0; i < kNumDescriptors; ++i) {
    const auto d = static_cast<Descriptor>(i);
    EXPECT_EQ(DescriptorFromName(DescriptorName(d)), d);
  }
  EXPECT_FALSE(DescriptorFromName("rmse").has_value());
}

TEST(FootForceDescriptors, EightBitQuantisationOfFullScale) {
  // RMS full scale is 1023: half scale 511.5 -> 127.5 -> 128; saturation and NaN handled.
  EXPECT_EQ(QuantiseDescriptor8(511.5, Descriptor::kRms, 38, 1023), 128);
  EXPECT_EQ(QuantiseDescriptor8(1023, Descriptor::kMav, 38, 1023), 255);
  EXPECT_EQ(QuantiseDescriptor8(5000, Descriptor::kMav, 38, 1023), 255);
  EXPECT_EQ(QuantiseDescriptor8(-1, Descriptor::kMav, 38, 1023), 0);
  EXPECT_EQ(QuantiseDescriptor8(std::nan(""), Descriptor::kRms, 38, 1023), 0);
  // WL full scale 1023 * (N-1) = 37851 for N = 38.
  EXPECT_DOUBLE_EQ(DescriptorFullScale(Descriptor::kWaveformLength, 38, 1023), 37851.0);
  EXPECT_EQ(QuantiseDescriptor8(37851.0 / 255.0 * 10.0, Descriptor::kWaveformLength, 38, 1023), 10);
  // VAR full scale 1023^2 * N / (N - 1).
  EXPECT_DOUBLE_EQ(DescriptorFullScale(Descriptor::kVar, 4, 1023), 1023.0 * 1023.0 * 4.0 / 3.0);
}

// A segment's descriptor curve (a recipe's curves block), by hand: the N-sample window ends at each
// curve index and stays inside the segment; the curve is sampled at t_i = i (L - 1) / (d - 1).
TEST(FootForceDescriptors, DescriptorCurveOfASegmentByHand) {
  const std::vector<double> x = {1, 2, 3, 4, 5};
  std::array<double, 3> out{};
  // t = 0, 2, 4: the curve's own values c0, c2 and (lo = 3, frac = 1) c4.
  ASSERT_TRUE(DescriptorCurve<double>(x, Descriptor::kRms, 2, out));
  EXPECT_DOUBLE_EQ(out[0], 1.0);
  EXPECT_DOUBLE_EQ(out[1], std::sqrt((4.0 + 9.0) / 2.0));
  EXPECT_DOUBLE_EQ(out[2], std::sqrt((16.0 + 25.0) / 2.0));
  ASSERT_TRUE(DescriptorCurve<double>(x, Descriptor::kWaveformLength, 2, out));
  EXPECT_EQ(out, (std::array<double, 3>{0.0, 1.0, 1.0}));
  ASSERT_TRUE(DescriptorCurve<double>(x, Descriptor::kVar, 2, out));  // sum x^2 / (N - 1), 0 for one sample
  EXPECT_EQ(out, (std::array<double, 3>{0.0, 13.0, 41.0}));
  // t = 0, 1.5, 3 with N = 3: MAV curve 0, 1, 4/3, 8/3; the middle point halfway between c1 and c2.
  const std::vector<double> y = {0, -2, 2, 4};
  ASSERT_TRUE(DescriptorCurve<double>(y, Descriptor::kMav, 3, out));
  EXPECT_DOUBLE_EQ(out[0], 0.0);
  EXPECT_DOUBLE_EQ(out[1], (1.0 + 4.0 / 3.0) / 2.0);
  EXPECT_DOUBLE_EQ(out[2], 8.0 / 3.0);
  // Refused: a one-sample segment, one point, a non-finite value.
  EXPECT_FALSE(DescriptorCurve<double>(std::vector<double>{1.0}, Descriptor::kRms, 2, out));
  EXPECT_FALSE(DescriptorCurve<double>(x, Descriptor::kRms, 2, std::span<double>(out.data(), 1)));
  const std::vector<double> bad = {1, std::numeric_limits<double>::infinity(), 2};
  EXPECT_FALSE(DescriptorCurve<double>(bad, Descriptor::kRms, 2, out));
}

}  // namespace
}  // namespace underfoot::features
