// The microcontroller's stride features (features/compact_stride_features.hpp) against the host's
// StrideFeatureExtractor on simulated walks: bit-identical in double, within float rounding in
// float, for every descriptor, feet mode and the 8-bit option; its RAM; saturation.
#include "underfoot/features/compact_stride_features.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <vector>

#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::features {
namespace {

using Host = StrideFeatureExtractor<64, 160, 32>;

const io::FootForceRecording& Walks() {
  static const io::FootForceRecording rec = [] {
    pipelines::SimulatedWalkPlan plan;
    plan.train_strides = 12;
    plan.test_strides = 8;
    return pipelines::SimulateFootForceRecording(plan);
  }();
  return rec;
}

// Runs both extractors over every trial; counts the strides compared.
template <class T>
void Compare(const StrideFeatureConfig& config, double rel_tol, std::size_t& strides) {
  strides = 0;
  for (const auto& trial : Walks().trials) {
    auto host = std::make_unique<Host>(Host::Make(config).value());
    auto made = CompactStrideFeatureExtractor<T>::Make(config);
    EXPECT_TRUE(made.has_value());
    if (!made) return;
    auto compact = std::make_unique<CompactStrideFeatureExtractor<T>>(*made);
    for (const auto& row : trial.rows) {
      const auto l = static_cast<std::int32_t>(row.left), r = static_cast<std::int32_t>(row.right);
      const auto a = host->Step(l, r);
      const auto b = compact->Step(l, r);
      EXPECT_EQ(a, b);
      if (a != core::StrideEvent::kStrideAccepted) continue;
      ++strides;
      EXPECT_EQ(host->last_stride_length(), compact->last_stride_length());
      ASSERT_EQ(host->dim(), compact->dim());
      std::vector<T> f(compact->dim());
      for (std::size_t di = 0; di < kNumDescriptors; ++di) {
        const auto d = static_cast<Descriptor>(di);
        compact->Features(d, f);
        const auto want = host->Features(d);
        // Float error scale: the interpolation position t = i (L - 1) / (d - 1) is rounded to
        // float, which moves a point by up to ~L eps samples along a curve that changes by up to
        // its whole range between two samples; so relative to the vector's largest value.
        double scale = 1.0;
        for (const double w : want) scale = std::max(scale, std::fabs(w));
        for (std::size_t i = 0; i < f.size(); ++i) {
          if (rel_tol == 0.0) {
            ASSERT_EQ(static_cast<double>(f[i]), want[i]) << DescriptorName(d) << " value " << i;
          } else {
            ASSERT_NEAR(static_cast<double>(f[i]), want[i], rel_tol * scale) << DescriptorName(d) << " value " << i;
          }
        }
      }
    }
    EXPECT_EQ(compact->saturated_samples(), 0U);
  }
}
template <class T>
std::size_t Strides(const StrideFeatureConfig& config, double rel_tol) {
  std::size_t n = 0;
  Compare<T>(config, rel_tol, n);
  return n;
}

StrideFeatureConfig Config() {
  StrideFeatureConfig c = pipelines::DefaultFootForceFeatures();
  return c;
}

TEST(CompactStrideFeatureExtractor, DoubleIsBitIdenticalToTheHostExtractor) {
  EXPECT_GE(Strides<double>(Config(), 0.0), 50U);
}

TEST(CompactStrideFeatureExtractor, BitIdenticalForOneFootAndEightBitOutput) {
  auto c = Config();
  c.feet = FeetMode::kRight;
  EXPECT_GE(Strides<double>(c, 0.0), 50U);
  c.feet = FeetMode::kLeft;
  c.quantise_8bit = true;
  EXPECT_GE(Strides<double>(c, 0.0), 50U);
}

TEST(CompactStrideFeatureExtractor, FloatIsWithinFloatRounding) {
  // Window sums up to 38 x 1023^2 = 4e7 > 2^24 are rounded once to float, the rest is float
  // arithmetic (see Compare for the scale).
  EXPECT_GE(Strides<float>(Config(), 2e-6), 50U);
}

TEST(CompactStrideFeatureExtractor, FitsTheOneKilobyteBudgetAndRefusesBadConfigs) {
  // The state that persists between samples on the microcontroller (docs/mcu.md).
  EXPECT_LE(sizeof(CompactStrideFeatureExtractor<float>), 1024U - 64U);
  EXPECT_LT(sizeof(CompactStrideFeatureExtractor<float>) * 10, sizeof(Host));
  // StateBytes: the size for other capacities (the export prints it; the target re-checks it).
  EXPECT_EQ(CompactStrideFeatureExtractor<float>::StateBytes(152, 38), sizeof(CompactStrideFeatureExtractor<float>));
  EXPECT_EQ((CompactStrideFeatureExtractor<float>::StateBytes(100, 51)),
            (sizeof(CompactStrideFeatureExtractor<float, 100, 51, 8>)));
  EXPECT_EQ((CompactStrideFeatureExtractor<float>::StateBytes(301, 64)),
            (sizeof(CompactStrideFeatureExtractor<float, 301, 64, 40>)));
  EXPECT_EQ((CompactStrideFeatureExtractor<double>::StateBytes(77, 3)),
            (sizeof(CompactStrideFeatureExtractor<double, 77, 3, 20>)));
  auto c = Config();
  c.segmenter.max_stride_samples = 153;  // > kMaxStride = 152
  EXPECT_FALSE(CompactStrideFeatureExtractor<float>::Make(c).has_value());
  c = Config();
  c.window_length = 39;  // > kMaxWindow = 38
  EXPECT_FALSE(CompactStrideFeatureExtractor<float>::Make(c).has_value());
  c = Config();
  c.points = 1;
  EXPECT_FALSE(CompactStrideFeatureExtractor<float>::Make(c).has_value());
}

TEST(CompactStrideFeatureExtractor, SaturatesAndCountsSamplesBeyondSixteenBits) {
  auto e = CompactStrideFeatureExtractor<float>::Make(Config()).value();
  e.Step(40000, 0);
  e.Step(0, -40000);
  e.Step(100, 100);
  EXPECT_EQ(e.saturated_samples(), 2U);
  e.Reset();
  EXPECT_EQ(e.saturated_samples(), 0U);
}

}  // namespace
}  // namespace underfoot::features
