#include "underfoot/core/stride_segmenter.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace underfoot::core {
namespace {

// A square-wave "foot": `stance` samples at `high`, then `swing` samples at 0.
std::vector<double> Walk(const std::vector<std::size_t>& stride_lengths, double high = 500.0) {
  std::vector<double> x;
  for (const auto len : stride_lengths) {
    for (std::size_t i = 0; i < len; ++i) x.push_back(i < len / 2 ? high : 0.0);
  }
  x.push_back(high);  // the next onset closes the last stride
  return x;
}

std::vector<StrideEvent> Events(StrideSegmenter& s, const std::vector<double>& x) {
  std::vector<StrideEvent> ev;
  for (const double v : x) ev.push_back(s.Step(v));
  return ev;
}

TEST(StrideSegmenter, RejectsInvalidConfig) {
  EXPECT_FALSE(StrideSegmenter::Make({.on_threshold = 50, .off_threshold = 80}));
  EXPECT_FALSE(StrideSegmenter::Make({.min_stride_samples = 10, .max_stride_samples = 5}));
  EXPECT_TRUE(StrideSegmenter::Make({}));
}

TEST(StrideSegmenter, OnsetsFollowTheFootNotACounter) {
  // Stride lengths vary; onset segmentation reports each true length.
  auto s = StrideSegmenter::Make(
               {.min_stride_samples = 20, .max_stride_samples = 200, .warmup_strides = 0, .steady_tolerance = 0.5})
               .value();
  std::vector<double> x(5, 0.0);  // the foot starts in the air
  const auto w = Walk({70, 76, 82, 74});
  x.insert(x.end(), w.begin(), w.end());
  std::vector<std::size_t> lengths;
  for (const double v : x) {
    const auto e = s.Step(v);
    if (e == StrideEvent::kStrideAccepted || e == StrideEvent::kStrideSkipped)
      lengths.push_back(s.last_stride_length());
  }
  EXPECT_EQ(lengths, (std::vector<std::size_t>{70, 76, 82, 74}));
}

TEST(StrideSegmenter, HysteresisAndRefractoryIgnoreChatter) {
  auto s = StrideSegmenter::Make({.on_threshold = 150,
                                  .off_threshold = 80,
                                  .min_stride_samples = 20,
                                  .max_stride_samples = 200,
                                  .warmup_strides = 0})
               .value();
  std::vector<double> x = {0,  0,   200, 100, 200,
                           90, 200, 60,  160};  // bounces between the thresholds, then one dip below off
  std::size_t boundaries = 0;
  for (const double v : x) boundaries += s.Step(v) != StrideEvent::kNone;
  // Only the first crossing starts a stride: 100/90 stay above off, the dip to 60 is inside the refractory period.
  EXPECT_EQ(boundaries, 1U);
}

TEST(StrideSegmenter, WarmupAndSteadinessSkipTheFirstStrides) {
  auto s = StrideSegmenter::Make(
               {.min_stride_samples = 20, .max_stride_samples = 200, .warmup_strides = 2, .steady_tolerance = 0.1})
               .value();
  std::vector<double> x(3, 0.0);
  // Warm-up (2 strides), then an unsteady jump 60 -> 76 (> 10 %), then steady strides.
  const auto w = Walk({40, 60, 76, 76, 77});
  x.insert(x.end(), w.begin(), w.end());
  std::vector<StrideEvent> ev;
  for (const double v : x) {
    const auto e = s.Step(v);
    if (e != StrideEvent::kNone && e != StrideEvent::kStrideStart) ev.push_back(e);
  }
  EXPECT_EQ(ev, (std::vector<StrideEvent>{StrideEvent::kStrideSkipped, StrideEvent::kStrideSkipped,
                                          StrideEvent::kStrideSkipped, StrideEvent::kStrideAccepted,
                                          StrideEvent::kStrideAccepted}));
}

TEST(StrideSegmenter, TooLongStrideIsRejected) {
  auto s = StrideSegmenter::Make(
               {.min_stride_samples = 20, .max_stride_samples = 100, .warmup_strides = 0, .steady_tolerance = 0.5})
               .value();
  std::vector<double> x(3, 0.0);
  const auto w = Walk({76, 150, 76, 76});
  x.insert(x.end(), w.begin(), w.end());
  std::vector<StrideEvent> ev;
  for (const double v : x) {
    const auto e = s.Step(v);
    if (e != StrideEvent::kNone && e != StrideEvent::kStrideStart) ev.push_back(e);
  }
  // After the rejected stride, steadiness is checked again before acceptance.
  EXPECT_EQ(ev, (std::vector<StrideEvent>{StrideEvent::kStrideSkipped, StrideEvent::kStrideRejected,
                                          StrideEvent::kStrideSkipped, StrideEvent::kStrideAccepted}));
}

TEST(StrideSegmenter, FixedCountCutsEveryMSamples) {
  auto s = StrideSegmenter::Make({.mode = SegmentationMode::kFixedCount,
                                  .max_stride_samples = 200,
                                  .fixed_stride_samples = 10,
                                  .warmup_strides = 1})
               .value();
  const auto ev = Events(s, std::vector<double>(31, 0.0));
  EXPECT_EQ(ev[0], StrideEvent::kStrideStart);
  EXPECT_EQ(ev[10], StrideEvent::kStrideSkipped);   // warm-up
  EXPECT_EQ(ev[20], StrideEvent::kStrideAccepted);  // steady: same length
  EXPECT_EQ(ev[30], StrideEvent::kStrideAccepted);
  EXPECT_EQ(s.last_stride_length(), 10U);
  EXPECT_EQ(ev[5], StrideEvent::kNone);
}

}  // namespace
}  // namespace underfoot::core
