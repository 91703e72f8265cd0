#include "underfoot/features/stride_features.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "underfoot/core/random.hpp"

namespace underfoot::features {
namespace {

using Extractor = StrideFeatureExtractor<64, 256, 32>;

// A synthetic two-foot walk: strides of varying length, stance bumps with noise.
struct Trace {
  std::vector<double> left, right;
};
Trace MakeTrace(std::size_t strides, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  Trace t;
  for (std::size_t k = 0; k < strides; ++k) {
    const std::size_t len = 70 + rng.UniformIndex(13);
    for (std::size_t i = 0; i < len; ++i) {
      const double phase = static_cast<double>(i) / static_cast<double>(len);
      const double l = phase < 0.55 ? 300 + 200 * std::sin(3.14159 * phase / 0.55) : 0.0;
      const double rp = phase < 0.5 ? phase + 0.5 : phase - 0.5;
      const double r = rp < 0.55 ? 280 + 210 * std::sin(3.14159 * rp / 0.55) : 0.0;
      t.left.push_back(std::round(l + 8 * rng.Uniform()));
      t.right.push_back(std::round(r + 8 * rng.Uniform()));
    }
  }
  t.left.push_back(400);
  t.right.push_back(0);
  return t;
}

// Batch reference: descriptor at sample t over x[max(0, t-N+1) .. t], straight from Table 1.
double BatchDescriptor(const std::vector<double>& x, std::size_t t, std::size_t n, Descriptor d) {
  const std::size_t start = t + 1 >= n ? t + 1 - n : 0;
  const auto m = static_cast<double>(t - start + 1);
  double sq = 0, ab = 0, wl = 0, sum = 0;
  for (std::size_t k = start; k <= t; ++k) {
    sq += x[k] * x[k];
    ab += std::fabs(x[k]);
    sum += x[k];
    if (k > start) wl += std::fabs(x[k] - x[k - 1]);
  }
  switch (d) {
    case Descriptor::kRms:
      return std::sqrt(sq / m);
    case Descriptor::kMav:
      return ab / m;
    case Descriptor::kVar:
      return m < 2 ? 0 : sq / (m - 1);
    case Descriptor::kWaveformLength:
      return wl;
    case Descriptor::kCentredVariance:
      return m < 2 ? 0 : (sq - sum * sum / m) / (m - 1);
  }
  return 0;
}

StrideFeatureConfig TestConfig() {
  StrideFeatureConfig c;
  c.window_length = 38;
  c.points = 20;
  c.segmenter.min_stride_samples = 38;
  c.segmenter.max_stride_samples = 152;
  c.segmenter.warmup_strides = 1;
  c.segmenter.steady_tolerance = 0.3;
  return c;
}

TEST(StrideFeatureExtractor, RejectsInvalidConfig) {
  auto c = TestConfig();
  c.window_length = 1;
  EXPECT_FALSE(Extractor::Make(c));
  c = TestConfig();
  c.points = 1;
  EXPECT_FALSE(Extractor::Make(c));
  c = TestConfig();
  c.segmenter.max_stride_samples = 1000;  // > kMaxStride
  EXPECT_FALSE(Extractor::Make(c));
}

// Streaming features equal the batch recomputation of Table 1 on the same samples, resampled the
// documented way, for every descriptor and both feet.
TEST(StrideFeatureExtractor, StreamingEqualsBatch) {
  const Trace tr = MakeTrace(12, 7);
  const auto config = TestConfig();
  auto ex = std::make_unique<Extractor>(Extractor::Make(config).value());
  std::size_t stride_start = 0, accepted = 0;
  for (std::size_t t = 0; t < tr.left.size(); ++t) {
    const auto ev = ex->Step(static_cast<std::int32_t>(tr.left[t]), static_cast<std::int32_t>(tr.right[t]));
    if (ev == core::StrideEvent::kNone) continue;
    if (ev == core::StrideEvent::kStrideAccepted) {
      ++accepted;
      const std::size_t len = t - stride_start;
      EXPECT_EQ(len, ex->last_stride_length());
      for (std::size_t di = 0; di < kNumDescriptors; ++di) {
        const auto d = static_cast<Descriptor>(di);
        const auto f = ex->Features(d);
        ASSERT_EQ(f.size(), 40U);
        for (std::size_t foot = 0; foot < 2; ++foot) {
          const auto& x = foot == 0 ? tr.left : tr.right;
          for (std::size_t i = 0; i < 20; ++i) {
            const double pos = static_cast<double>(i) * static_cast<double>(len - 1) / 19.0;
            auto lo = static_cast<std::size_t>(pos);
            if (lo >= len - 1) lo = len - 2;
            const double frac = pos - static_cast<double>(lo);
            const double a = BatchDescriptor(x, stride_start + lo, 38, d);
            const double b = BatchDescriptor(x, stride_start + lo + 1, 38, d);
            const double want = a + frac * (b - a);
            EXPECT_NEAR(f[foot * 20 + i], want, 1e-9 * std::max(1.0, std::fabs(want)))
                << DescriptorName(d) << " foot " << foot << " point " << i;
          }
        }
      }
    }
    stride_start = t;
  }
  EXPECT_GE(accepted, 9U);  // 12 strides, minus warm-up and the first steadiness check
}

TEST(StrideFeatureExtractor, FeetModesSelectTheFoot) {
  const Trace tr = MakeTrace(6, 3);
  auto both_cfg = TestConfig();
  auto left_cfg = TestConfig();
  left_cfg.feet = FeetMode::kLeft;
  auto right_cfg = TestConfig();
  right_cfg.feet = FeetMode::kRight;
  auto both = std::make_unique<Extractor>(Extractor::Make(both_cfg).value());
  auto left = std::make_unique<Extractor>(Extractor::Make(left_cfg).value());
  auto right = std::make_unique<Extractor>(Extractor::Make(right_cfg).value());
  std::size_t checked = 0;
  for (std::size_t t = 0; t < tr.left.size(); ++t) {
    const auto e1 = both->Step(static_cast<std::int32_t>(tr.left[t]), static_cast<std::int32_t>(tr.right[t]));
    left->Step(static_cast<std::int32_t>(tr.left[t]), static_cast<std::int32_t>(tr.right[t]));
    right->Step(static_cast<std::int32_t>(tr.left[t]), static_cast<std::int32_t>(tr.right[t]));
    if (e1 != core::StrideEvent::kStrideAccepted) continue;
    ASSERT_EQ(left->dim(), 20U);
    for (std::size_t i = 0; i < 20; ++i) {
      EXPECT_EQ(left->Features(Descriptor::kRms)[i], both->Features(Descriptor::kRms)[i]);
      EXPECT_EQ(right->Features(Descriptor::kRms)[i], both->Features(Descriptor::kRms)[20 + i]);
    }
    ++checked;
  }
  EXPECT_GT(checked, 0U);
}

TEST(StrideFeatureExtractor, QuantisedOutputIsEightBit) {
  const Trace tr = MakeTrace(6, 5);
  auto cfg = TestConfig();
  cfg.quantise_8bit = true;
  auto ex = std::make_unique<Extractor>(Extractor::Make(cfg).value());
  std::size_t checked = 0;
  for (std::size_t t = 0; t < tr.left.size(); ++t) {
    if (ex->Step(static_cast<std::int32_t>(tr.left[t]), static_cast<std::int32_t>(tr.right[t])) !=
        core::StrideEvent::kStrideAccepted)
      continue;
    for (std::size_t di = 0; di < kNumDescriptors; ++di) {
      for (const double v : ex->Features(static_cast<Descriptor>(di))) {
        EXPECT_GE(v, 0.0);
        EXPECT_LE(v, 255.0);
      }
    }
    // RMS of a ~500-count stance in 8 bits of 1023 is around 100, not 0 or 255.
    EXPECT_GT(ex->Features(Descriptor::kRms)[5], 20.0);
    EXPECT_LT(ex->Features(Descriptor::kRms)[5], 200.0);
    ++checked;
  }
  EXPECT_GT(checked, 0U);
}

}  // namespace
}  // namespace underfoot::features
