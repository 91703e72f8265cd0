// FootForceDescriptorBlock (features/foot_force_descriptor_block.hpp): bit for bit the values of
// SlidingWindowStats<.., int32>::Step + ComputeDescriptor, for window lengths 1, 2, 3, 38 and the
// capacity, blocks of every size (1 sample, odd sizes, more than one inner block), ADC counts and
// signed values near the contract's limit; and a hand-computed window.
#include "underfoot/features/foot_force_descriptor_block.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"

namespace underfoot::features {
namespace {

constexpr std::size_t kCap = 64;

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void ExpectSameAsSlidingWindowStats(const std::vector<std::int32_t>& xs, std::size_t n, std::uint64_t seed) {
  auto stats = core::SlidingWindowStats<kCap, std::int32_t>::Make({.window_length = n}).value();
  auto block = FootForceDescriptorBlock<kCap>::Make({.window_length = n}).value();
  std::vector<double> rms(xs.size()), mav(xs.size()), var(xs.size()), wl(xs.size());
  core::SplitMix64 rng(seed);
  for (std::size_t i = 0; i < xs.size();) {
    // Blocks of 1, a few, and more than one inner block (256) samples.
    const std::size_t sizes[] = {1, 2, 7, 31, 256, 300, 777};
    const std::size_t len = std::min(sizes[rng.UniformIndex(7)], xs.size() - i);
    const std::span<const std::int32_t> part(xs.data() + i, len);
    block.StepBlock(part, {std::span<double>(rms.data() + i, len), std::span<double>(mav.data() + i, len),
                           std::span<double>(var.data() + i, len), std::span<double>(wl.data() + i, len)});
    i += len;
  }
  std::size_t checked = 0;
  for (std::size_t i = 0; i < xs.size(); ++i) {
    stats.Step(xs[i]);
    ASSERT_TRUE(SameBits(rms[i], ComputeDescriptor(stats, Descriptor::kRms))) << "n " << n << " sample " << i;
    ASSERT_TRUE(SameBits(mav[i], ComputeDescriptor(stats, Descriptor::kMav))) << "n " << n << " sample " << i;
    ASSERT_TRUE(SameBits(var[i], ComputeDescriptor(stats, Descriptor::kVar))) << "n " << n << " sample " << i;
    ASSERT_TRUE(SameBits(wl[i], ComputeDescriptor(stats, Descriptor::kWaveformLength))) << "n " << n << " sample " << i;
    ++checked;
  }
  EXPECT_EQ(block.count(), std::min(n, xs.size()));
  EXPECT_EQ(checked, xs.size());
}

TEST(FootForceDescriptorBlock, BitIdenticalToSlidingWindowStatsOnAdcCounts) {
  core::SplitMix64 rng(38);
  std::vector<std::int32_t> xs(20000);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    const double stance = std::fmax(std::sin(static_cast<double>(i) / 15.0), 0.0);
    xs[i] = static_cast<std::int32_t>(std::fmin(1023.0, std::round(40.0 + 600.0 * stance + 50.0 * rng.Uniform())));
  }
  for (const std::size_t n : {std::size_t{1}, std::size_t{2}, std::size_t{3}, std::size_t{38}, kCap})
    ExpectSameAsSlidingWindowStats(xs, n, n);
}

TEST(FootForceDescriptorBlock, BitIdenticalOnSignedValuesNearTheLimit) {
  // N x^2 < 2^63 with N = 4: |x| < 2^30.
  core::SplitMix64 rng(7);
  std::vector<std::int32_t> xs(5000);
  for (auto& x : xs) x = static_cast<std::int32_t>((rng.Uniform() * 2.0 - 1.0) * 1073741823.0);
  for (const std::size_t n : {std::size_t{1}, std::size_t{2}, std::size_t{4}})
    ExpectSameAsSlidingWindowStats(xs, n, 3 * n);
}

TEST(FootForceDescriptorBlock, BitIdenticalWhenBlocksSwitchBetween32And64BitSums) {
  // ADC counts (32-bit block sums) with rare spikes of +-2^20 (64-bit sums while in the window).
  core::SplitMix64 rng(5);
  std::vector<std::int32_t> xs(30000);
  for (std::size_t i = 0; i < xs.size(); ++i) {
    xs[i] = static_cast<std::int32_t>(rng.UniformIndex(1024));
    if (i % 1777 == 100) xs[i] = (i / 1777) % 2 == 0 ? (1 << 20) : -(1 << 20);
  }
  for (const std::size_t n : {std::size_t{2}, std::size_t{38}, kCap}) ExpectSameAsSlidingWindowStats(xs, n, 5 * n);
}

TEST(FootForceDescriptorBlock, HandComputedWindow) {
  // N = 3 over 1, -2, 4, 0: the last window (-2, 4, 0): sum x^2 = 20, sum |x| = 6, |dx| = 6 + 4.
  auto block = FootForceDescriptorBlock<kCap>::Make({.window_length = 3}).value();
  const std::vector<std::int32_t> xs = {1, -2, 4, 0};
  std::vector<double> rms(4), mav(4), var(4), wl(4);
  block.StepBlock(xs, {rms, mav, var, wl});
  EXPECT_DOUBLE_EQ(rms[3], std::sqrt(20.0 / 3.0));
  EXPECT_DOUBLE_EQ(mav[3], 6.0 / 3.0);
  EXPECT_DOUBLE_EQ(var[3], 20.0 / 2.0);
  EXPECT_EQ(wl[3], 10.0);
  // The first sample: one value, VAR 0 (fewer than two samples), no difference yet.
  EXPECT_EQ(rms[0], 1.0);
  EXPECT_EQ(var[0], 0.0);
  EXPECT_EQ(wl[0], 0.0);
  EXPECT_FALSE(FootForceDescriptorBlock<kCap>::Make({.window_length = kCap + 1}).has_value());
  EXPECT_FALSE(FootForceDescriptorBlock<kCap>::Make({.window_length = 0}).has_value());
}

}  // namespace
}  // namespace underfoot::features
