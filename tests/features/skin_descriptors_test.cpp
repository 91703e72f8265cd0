// features/skin_descriptors.hpp: the Kaboli 2015 descriptor vector against numpy
// (tools/make_skin_descriptor_fixture.py), a hand-computed record, selections of the published
// descriptor sets, streaming equal to batch bit for bit, and errors.
#include "underfoot/features/skin_descriptors.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "support/fixture.hpp"

namespace underfoot::features {
namespace {

TEST(SkinDescriptors, MatchesNumpyOnFixtures) {
  const auto& fx = testing::LoadFixture("skin_descriptors.json");
  ASSERT_TRUE(fx.contains("cases"));
  double worst = 0.0;
  for (const auto& c : fx["cases"]) {
    const SkinLayout layout{c["arms"].get<std::size_t>(), c["cells_per_arm"].get<std::size_t>()};
    const auto n = c["n"].get<std::size_t>();
    const auto data = c["data"].get<std::vector<double>>();
    const auto expected = c["expected"].get<std::vector<double>>();
    ASSERT_EQ(expected.size(), SkinDescriptorLength(layout.arms));
    std::vector<double> out(expected.size(), -1.0);
    auto r = ComputeSkinDescriptors<double>(std::span<const double>(data), n, layout, std::span<double>(out));
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(*r, expected.size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      const double rel = std::abs(out[i] - expected[i]) / std::max(1.0, std::abs(expected[i]));
      worst = std::max(worst, rel);
      EXPECT_LE(rel, 1e-12) << "value " << i << ": " << out[i] << " vs numpy " << expected[i];
    }
  }
  ::testing::Test::RecordProperty("worst_relative_difference", testing::Sci(worst));
}

// One arm, one cell, 4 samples: x = (0, 1, 0, 1), y = (0, 2, 0, 2) = 2x, z = (1, 0, 1, 0) = 1 - x.
// var(x) = 0.25, dx = (1, -1, 1): var = 8/9, ddx = (-2, 2): var = 4.
// mobility(x) = sqrt((8/9) / 0.25) = sqrt(32/9); mobility(dx) = sqrt(4 / (8/9)) = sqrt(4.5);
// complexity = sqrt(4.5) / sqrt(32/9) = sqrt(81/64) = 9/8. y: activity 1, same mobility/complexity.
// Correlations: xy = 1, xz = -1, yz = -1.
TEST(SkinDescriptors, HandComputedCell) {
  const std::vector<double> data = {0, 1, 0, 1, 0, 2, 0, 2, 1, 0, 1, 0};
  std::vector<double> out(12);
  auto r = ComputeSkinDescriptors<double>(std::span<const double>(data), 4, SkinLayout{1, 1}, std::span<double>(out));
  ASSERT_TRUE(r) << r.error().message;
  const double m = std::sqrt(32.0 / 9.0);
  const std::vector<double> want = {0.25, 1.0, 0.25, m, m, m, 9.0 / 8.0, 9.0 / 8.0, 9.0 / 8.0, 1.0, -1.0, -1.0};
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_NEAR(out[i], want[i], 1e-14) << "value " << i;
}

TEST(SkinDescriptors, SelectionsFollowPartOrder) {
  std::vector<double> full(24);
  for (std::size_t i = 0; i < full.size(); ++i) full[i] = static_cast<double>(i);
  for (const auto& set : kSkinDescriptorSets) {
    std::vector<double> out(24, -1.0);
    auto r = SelectSkinDescriptors<double>(full, 2, set.parts, out);
    ASSERT_TRUE(r) << set.name;
    ASSERT_EQ(*r, SkinSelectionLength(set.parts, 2)) << set.name;
    std::size_t o = 0;
    for (std::size_t p = 0; p < kSkinParts; ++p) {
      if (((set.parts >> p) & 1U) == 0) continue;
      for (std::size_t v = 0; v < 6; ++v) EXPECT_EQ(out[o++], static_cast<double>(p * 6 + v)) << set.name;
    }
  }
  // [Mobility, Correlation] of 2 arms: 12 values; the whole set: 24.
  EXPECT_EQ(SkinSelectionLength(kSkinMobility | kSkinCorrelation, 2), 12U);
  std::vector<double> out(24);
  EXPECT_FALSE(SelectSkinDescriptors<double>(full, 2, 0, out));
  EXPECT_FALSE(SelectSkinDescriptors<double>(full, 2, 0x10, out));
  EXPECT_FALSE(SelectSkinDescriptors<double>(std::span<const double>(full).first(20), 2, kSkinActivity, out));
}

TEST(SkinDescriptors, StreamEqualsBatchBitForBit) {
  const SkinLayout layout{2, 7};
  const std::size_t total = 700, window = 250, hop = 100;
  std::vector<double> data(layout.Channels() * total);
  for (std::size_t ch = 0; ch < layout.Channels(); ++ch) {
    for (std::size_t t = 0; t < total; ++t) {
      data[ch * total + t] = std::sin(0.37 * static_cast<double>(t) * static_cast<double>(ch % 5 + 1)) +
                             0.01 * static_cast<double>((t * 7919 + ch * 104729) % 1000) + (ch % 3 == 2 ? 9.81 : 0.0);
    }
  }
  auto made = SkinDescriptorStream<double, 14, 250>::Make({.layout = layout, .window_length = window, .hop = hop});
  ASSERT_TRUE(made) << made.error().message;
  auto stream = *made;
  std::vector<double> frame(layout.Channels());
  std::size_t windows = 0;
  for (std::size_t t = 0; t < total; ++t) {
    for (std::size_t ch = 0; ch < layout.Channels(); ++ch) frame[ch] = data[ch * total + t];
    auto pushed = stream.Step(frame);
    ASSERT_TRUE(pushed) << pushed.error().message;
    if (!*pushed) continue;
    // The batch slice [t + 1 - window, t + 1) of every channel.
    std::vector<double> slice(layout.Channels() * window);
    for (std::size_t ch = 0; ch < layout.Channels(); ++ch) {
      std::copy_n(data.begin() + static_cast<std::ptrdiff_t>(ch * total + t + 1 - window), window,
                  slice.begin() + static_cast<std::ptrdiff_t>(ch * window));
    }
    std::vector<double> batch(24);
    ASSERT_TRUE(
        ComputeSkinDescriptors<double>(std::span<const double>(slice), window, layout, std::span<double>(batch)));
    const auto s = stream.Descriptors();
    ASSERT_EQ(s.size(), batch.size());
    for (std::size_t i = 0; i < batch.size(); ++i) EXPECT_EQ(s[i], batch[i]) << "window " << windows << " value " << i;
    ++windows;
  }
  EXPECT_EQ(windows, 5U);  // at samples 250, 350, ..., 650
  EXPECT_EQ(stream.windows_completed(), 5U);
}

TEST(SkinDescriptors, FloatOnTheTargetType) {
  const std::vector<float> data = {0, 1, 0, 1, 0, 2, 0, 2, 1, 0, 1, 0};
  std::vector<float> out(12);
  auto r = ComputeSkinDescriptors<float>(std::span<const float>(data), 4, SkinLayout{1, 1}, std::span<float>(out));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_NEAR(out[6], 1.125f, 1e-5f);
  EXPECT_NEAR(out[10], -1.0f, 1e-6f);
}

TEST(SkinDescriptors, BadInputIsRefusedWithAReason) {
  std::vector<double> data(3 * 10, 1.0);
  for (std::size_t i = 0; i < data.size(); ++i) data[i] = static_cast<double>(i % 7);
  std::vector<double> out(12);
  const auto msg = [](const auto& r) { return std::string(r ? "" : r.error().message); };
  // Wrong sample count for the layout.
  auto r1 = ComputeSkinDescriptors<double>(std::span<const double>(data), 9, SkinLayout{1, 1}, std::span<double>(out));
  EXPECT_NE(msg(r1).find("data must hold"), std::string::npos) << msg(r1);
  // Too short.
  auto r2 = ComputeSkinDescriptors<double>(std::span<const double>(data).first(6), 2, SkinLayout{1, 1},
                                           std::span<double>(out));
  EXPECT_NE(msg(r2).find("at least 3 samples"), std::string::npos) << msg(r2);
  // Output too small.
  std::vector<double> small(11);
  auto r3 =
      ComputeSkinDescriptors<double>(std::span<const double>(data), 10, SkinLayout{1, 1}, std::span<double>(small));
  EXPECT_NE(msg(r3).find("out must hold"), std::string::npos) << msg(r3);
  // NaN and infinity.
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    auto d = data;
    d[13] = bad;
    auto r = ComputeSkinDescriptors<double>(std::span<const double>(d), 10, SkinLayout{1, 1}, std::span<double>(out));
    EXPECT_NE(msg(r).find("finite"), std::string::npos) << msg(r);
  }
  // Layouts.
  auto r4 = ComputeSkinDescriptors<double>(std::span<const double>(data), 10, SkinLayout{0, 1}, std::span<double>(out));
  EXPECT_NE(msg(r4).find("arms"), std::string::npos) << msg(r4);
  EXPECT_FALSE(
      (SkinDescriptorStream<double, 2, 16>::Make({.layout = SkinLayout{1, 3}, .window_length = 10, .hop = 5})));
  EXPECT_FALSE(
      (SkinDescriptorStream<double, 2, 16>::Make({.layout = SkinLayout{1, 1}, .window_length = 17, .hop = 5})));
  EXPECT_FALSE((SkinDescriptorStream<double, 2, 16>::Make({.layout = SkinLayout{1, 1}, .window_length = 2, .hop = 1})));
  auto s = SkinDescriptorStream<double, 2, 16>::Make({.layout = SkinLayout{1, 1}, .window_length = 4, .hop = 1});
  ASSERT_TRUE(s);
  const std::vector<double> wrong(2, 0.0);
  EXPECT_FALSE(s->Step(wrong));
}

}  // namespace
}  // namespace underfoot::features
