#include "underfoot/core/sliding_window_stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/core/ring_buffer.hpp"

namespace underfoot::core {
namespace {

TEST(RingBuffer, KeepsTheLastLengthValuesInOrder) {
  RingBuffer<int, 8> rb(3);
  EXPECT_TRUE(rb.empty());
  for (int i = 1; i <= 5; ++i) rb.Push(i);
  ASSERT_TRUE(rb.full());
  EXPECT_EQ(rb.size(), 3U);
  EXPECT_EQ(rb.Oldest(), 3);
  EXPECT_EQ(rb.FromOldest(1), 4);
  EXPECT_EQ(rb.Newest(), 5);
  EXPECT_EQ(rb.FromNewest(2), 3);
  rb.Clear();
  EXPECT_TRUE(rb.empty());
}

TEST(SlidingWindowStats, MakeRejectsBadLengths) {
  EXPECT_FALSE((SlidingWindowStats<4>::Make({.window_length = 0})));
  EXPECT_FALSE((SlidingWindowStats<4>::Make({.window_length = 5})));
  EXPECT_TRUE((SlidingWindowStats<4>::Make({.window_length = 4})));
}

TEST(SlidingWindowStats, HandComputedSums) {
  auto s = SlidingWindowStats<8>::Make({.window_length = 3}).value();
  // Stream 2, -1, 4, 3: window after all is {-1, 4, 3}.
  for (const double x : {2.0, -1.0, 4.0, 3.0}) s.Step(x);
  EXPECT_EQ(s.count(), 3U);
  EXPECT_DOUBLE_EQ(s.Sum(), 6.0);          // -1 + 4 + 3
  EXPECT_DOUBLE_EQ(s.SumSquares(), 26.0);  // 1 + 16 + 9
  EXPECT_DOUBLE_EQ(s.SumAbs(), 8.0);       // 1 + 4 + 3
  EXPECT_DOUBLE_EQ(s.SumAbsDiff(), 6.0);   // |4 - -1| + |3 - 4| = 5 + 1
}

TEST(SlidingWindowStats, PartialWindowUsesSamplesSoFar) {
  auto s = SlidingWindowStats<8>::Make({.window_length = 5}).value();
  s.Step(1.0);
  EXPECT_DOUBLE_EQ(s.SumAbsDiff(), 0.0);
  s.Step(4.0);
  EXPECT_EQ(s.count(), 2U);
  EXPECT_DOUBLE_EQ(s.Sum(), 5.0);
  EXPECT_DOUBLE_EQ(s.SumAbsDiff(), 3.0);
}

TEST(SlidingWindowStats, WindowOfOneHasNoDifferences) {
  auto s = SlidingWindowStats<4>::Make({.window_length = 1}).value();
  for (const double x : {3.0, -7.0, 2.5}) s.Step(x);
  EXPECT_DOUBLE_EQ(s.Sum(), 2.5);
  EXPECT_DOUBLE_EQ(s.SumSquares(), 6.25);
  EXPECT_DOUBLE_EQ(s.SumAbsDiff(), 0.0);
}

// Exact reference over the current window with long double accumulation.
struct Exact {
  long double sum = 0, sq = 0, abs = 0, diff = 0;
};
template <std::size_t K, class T>
Exact Recompute(const SlidingWindowStats<K, T>& s) {
  Exact e;
  for (std::size_t i = 0; i < s.count(); ++i) {
    const long double x = s.Sample(i);
    e.sum += x;
    e.sq += x * x;
    e.abs += std::fabs(x);
    if (i > 0) e.diff += std::fabs(x - static_cast<long double>(s.Sample(i - 1)));
  }
  return e;
}

void ExpectRelClose(double streamed, long double exact, const char* what) {
  const long double scale = std::fmax(std::fabs(exact), 1e-300L);
  EXPECT_LE(std::fabs(static_cast<long double>(streamed) - exact) / scale, 1e-9L)
      << what << " streamed=" << streamed << " exact=" << static_cast<double>(exact);
}

// 10^7 samples with a large offset and wide dynamic range: a naive add/subtract running sum drifts
// visibly here; the drift-free sums must equal an exact recompute to 1e-9 relative.
TEST(SlidingWindowStats, NoDriftAfterTenMillionSamples) {
  auto s = SlidingWindowStats<64>::Make({.window_length = 38}).value();
  SplitMix64 rng(42);
  double naive_sum = 0.0;
  RingBuffer<double, 64> naive_window(38);
  for (std::size_t i = 0; i < 10'000'000; ++i) {
    // Bursts of large values then small ones; mean shifting between 0 and 1e6.
    const double scale = (i / 100000) % 2 == 0 ? 1e6 : 1e-3;
    const double x = scale * (rng.Uniform() - 0.3) + ((i / 250000) % 3 == 1 ? 1e6 : 0.0);
    if (naive_window.full()) naive_sum -= naive_window.Oldest();
    naive_sum += x;
    naive_window.Push(x);
    s.Step(x);
    if (i % 2'500'001 == 2'500'000 || i == 9'999'999) {
      const Exact e = Recompute(s);
      ExpectRelClose(s.Sum(), e.sum, "sum");
      ExpectRelClose(s.SumSquares(), e.sq, "sum of squares");
      ExpectRelClose(s.SumAbs(), e.abs, "sum |x|");
      ExpectRelClose(s.SumAbsDiff(), e.diff, "sum |dx|");
    }
  }
  // The window at the end holds small values only: the naive sum is far off, proving the test bites.
  const Exact e = Recompute(s);
  EXPECT_GT(std::fabs(static_cast<long double>(naive_sum) - e.sum) / std::fabs(e.sum), 1e-6L);
}

// ADC counts: the integer sums are exact, so after 10^7 samples streaming equals a recompute bit for bit.
TEST(SlidingWindowStats, IntegerSamplesAreExactAfterTenMillionSamples) {
  auto s = SlidingWindowStats<64, std::int32_t>::Make({.window_length = 38}).value();
  SplitMix64 rng(9);
  for (std::size_t i = 0; i < 10'000'000; ++i) s.Step(static_cast<std::int32_t>(rng.UniformIndex(1024)));
  const Exact e = Recompute(s);
  EXPECT_EQ(s.Sum(), static_cast<double>(e.sum));
  EXPECT_EQ(s.SumSquares(), static_cast<double>(e.sq));
  EXPECT_EQ(s.SumAbs(), static_cast<double>(e.abs));
  EXPECT_EQ(s.SumAbsDiff(), static_cast<double>(e.diff));
  EXPECT_DOUBLE_EQ(s.InverseCount(), 1.0 / 38.0);
  EXPECT_DOUBLE_EQ(s.InverseCountMinusOne(), 1.0 / 37.0);
}

TEST(SlidingWindowStats, IntegerAndFloatingPathsAgree) {
  auto si = SlidingWindowStats<8, std::int32_t>::Make({.window_length = 3}).value();
  auto sd = SlidingWindowStats<8>::Make({.window_length = 3}).value();
  for (const int x : {2, -1, 4, 3, 1000, -7}) {
    si.Step(x);
    sd.Step(x);
    EXPECT_EQ(si.Sum(), sd.Sum());
    EXPECT_EQ(si.SumSquares(), sd.SumSquares());
    EXPECT_EQ(si.SumAbs(), sd.SumAbs());
    EXPECT_EQ(si.SumAbsDiff(), sd.SumAbsDiff());
  }
}

// StepBlock is Step per sample: the same sums after every sample, for both sample types, across
// block boundaries and while the window fills.
template <class T>
void ExpectBlockEqualsStep() {
  using Stats = SlidingWindowStats<64, T>;
  SplitMix64 rng(21);
  std::vector<T> xs(5000);
  for (auto& x : xs) x = static_cast<T>(rng.UniformIndex(1024)) - static_cast<T>(100);
  auto per_sample = Stats::Make({.window_length = 38}).value();
  auto blocked = Stats::Make({.window_length = 38}).value();
  std::vector<std::array<double, 6>> seen;
  for (std::size_t start = 0; start < xs.size(); start += 777) {
    const std::size_t len = std::min<std::size_t>(777, xs.size() - start);
    blocked.StepBlock(std::span<const T>(xs.data() + start, len), [&seen](const typename Stats::Sums& s) {
      seen.push_back({s.Sum(), s.SumSquares(), s.SumAbs(), s.SumAbsDiff(), s.InverseCount(), s.InverseCountMinusOne()});
    });
  }
  ASSERT_EQ(seen.size(), xs.size());
  for (std::size_t i = 0; i < xs.size(); ++i) {
    per_sample.Step(xs[i]);
    const std::array<double, 6> want = {per_sample.Sum(),          per_sample.SumSquares(),
                                        per_sample.SumAbs(),       per_sample.SumAbsDiff(),
                                        per_sample.InverseCount(), per_sample.InverseCountMinusOne()};
    ASSERT_EQ(seen[i], want) << "sample " << i;
  }
  EXPECT_EQ(blocked.Sum(), per_sample.Sum());
  EXPECT_EQ(blocked.SumAbsDiff(), per_sample.SumAbsDiff());
}

TEST(SlidingWindowStats, StepBlockEqualsStepIntegers) { ExpectBlockEqualsStep<std::int32_t>(); }
TEST(SlidingWindowStats, StepBlockEqualsStepDoubles) { ExpectBlockEqualsStep<double>(); }

}  // namespace
}  // namespace underfoot::core
