#include "underfoot/core/segmenter.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <utility>
#include <vector>

namespace underfoot::core {
namespace {

struct Cut {
  std::uint32_t at, first, last;  // the sample that emitted it and the segment's first and last sample
  bool operator==(const Cut&) const = default;
};

std::vector<Cut> Cuts(Segmenter& s, const std::vector<double>& x) {
  std::vector<Cut> out;
  for (std::uint32_t i = 0; i < x.size(); ++i) {
    const Segment seg = s.Step(x[i]);
    if (seg) out.push_back({i, i + 1 - seg.lag - seg.length, i - seg.lag});
  }
  return out;
}

Segmenter Make(const SegmenterConfig& c) {
  auto s = Segmenter::Make(c);
  EXPECT_TRUE(s) << s.error().message;
  return *s;
}

SegmenterConfig Contacts(std::uint32_t margin, std::uint32_t min = 2, std::uint32_t max = 5) {
  SegmenterConfig c;
  c.type = SegmentType::kContacts;
  c.contacts = {.on_threshold = 1.0,
                .off_threshold = 0.5,
                .min_contact_samples = min,
                .max_contact_samples = max,
                .margin_samples = margin};
  return c;
}

TEST(Segmenter, RejectsInvalidConfig) {
  SegmenterConfig w;
  w.windows = {.length = 1, .hop = 1};
  EXPECT_FALSE(Segmenter::Make(w));
  auto c = Contacts(2);
  c.contacts.off_threshold = 1.0;
  EXPECT_FALSE(Segmenter::Make(c));
  c = Contacts(2, 6, 5);
  EXPECT_FALSE(Segmenter::Make(c));
  SegmenterConfig s;
  s.type = SegmentType::kStrides;
  s.strides.off_threshold = 200;  // above on_threshold: the stride segmenter's own check
  EXPECT_FALSE(Segmenter::Make(s));
}

// Windows of 4 every 2 samples: the first ends at sample 3, then one every 2; a Reset restarts the grid.
TEST(Segmenter, WindowsFollowTheGrid) {
  SegmenterConfig c;
  c.windows = {.length = 4, .hop = 2};
  Segmenter s = Make(c);
  const std::vector<double> x(10, 0.0);
  EXPECT_EQ(Cuts(s, x), (std::vector<Cut>{{3, 0, 3}, {5, 2, 5}, {7, 4, 7}, {9, 6, 9}}));
  s.Reset();
  EXPECT_EQ(Cuts(s, std::vector<double>(5, 0.0)), (std::vector<Cut>{{3, 0, 3}}));
  EXPECT_EQ(s.max_length(), 4U);
  EXPECT_EQ(s.max_lag(), 0U);
}

// Onsets at 5, 15, 25, 35, 45, 55 (3 samples of contact in every 10): strides 1 and 2 are warm-up,
// stride 3 (25..34) is the first steady one and ends when the onset at 35 arrives.
TEST(Segmenter, StridesAreTheSteadyStridesFromOnsetToOnset) {
  std::vector<double> x(5, 0.0);
  for (int stride = 0; stride < 6; ++stride) {
    for (int i = 0; i < 10; ++i) x.push_back(i < 3 ? 200.0 : 0.0);
  }
  SegmenterConfig c;
  c.type = SegmentType::kStrides;
  c.strides = {
      .on_threshold = 150, .off_threshold = 80, .min_stride_samples = 4, .max_stride_samples = 20, .warmup_strides = 2};
  Segmenter s = Make(c);
  EXPECT_EQ(Cuts(s, x), (std::vector<Cut>{{35, 25, 34}, {45, 35, 44}, {55, 45, 54}}));
  EXPECT_EQ(s.counters().warmup, 2U);
  EXPECT_EQ(s.counters().segments, 3U);
  EXPECT_EQ(s.max_length(), 20U);
  EXPECT_EQ(s.max_lag(), 1U);
}

TEST(Segmenter, ContactsCarryTheirMargins) {
  Segmenter s = Make(Contacts(2));
  // Contact 4..6: the segment is 2..8, emitted at 8 once two quiet samples followed it.
  EXPECT_EQ(Cuts(s, {0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0}), (std::vector<Cut>{{8, 2, 8}}));
  EXPECT_EQ(s.max_length(), 9U);
}

TEST(Segmenter, AnOnsetInsideTheTrailingMarginContinuesTheContact) {
  Segmenter s = Make(Contacts(2));
  // 4, then 6..7 after one quiet sample: one contact 4..7, segment 2..9.
  EXPECT_EQ(Cuts(s, {0, 0, 0, 0, 1, 0, 1, 1, 0, 0, 0, 0}), (std::vector<Cut>{{9, 2, 9}}));
}

TEST(Segmenter, ContactsWithoutMarginEndOneSampleLate) {
  Segmenter s = Make(Contacts(0));
  EXPECT_EQ(Cuts(s, {0, 1, 1, 0, 0}), (std::vector<Cut>{{3, 1, 2}}));
  EXPECT_EQ(s.max_lag(), 1U);
}

TEST(Segmenter, ContactsTooShortTooLongOrTruncatedAreDropped) {
  Segmenter s = Make(Contacts(2));
  // Truncated (onset 1 < margin), too short (sample 6 alone), too long (10..15: 6 > 5 samples);
  // a run that starts in contact (never seen off) counts nothing until it has been off.
  const std::vector<double> x = {0, 1, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0};
  EXPECT_TRUE(Cuts(s, x).empty());
  EXPECT_EQ(s.counters().truncated, 1U);
  EXPECT_EQ(s.counters().too_short, 1U);
  EXPECT_EQ(s.counters().too_long, 1U);
  Segmenter t = Make(Contacts(1));
  EXPECT_EQ(Cuts(t, {1, 1, 0, 0, 1, 1, 0, 0}), (std::vector<Cut>{{6, 3, 6}}));
}

// The value between the thresholds neither starts nor ends a contact (the Schmitt trigger).
TEST(Segmenter, ContactsHaveHysteresis) {
  Segmenter s = Make(Contacts(1));
  EXPECT_EQ(Cuts(s, {0, 0.7, 1, 0.7, 0.8, 0.4, 0.7, 0}), (std::vector<Cut>{{5, 1, 5}}));
}

// A segment is clean when none of its samples is invalid; a stride (lag 1) does not hold the sample
// that closes it.
TEST(SegmentValidity, JudgesTheSegmentsSamplesOnly) {
  SegmentValidity v;
  EXPECT_FALSE(v.Step(0, {}, true));                        // no segment
  EXPECT_FALSE(v.Step(1, {}, false));                       // sample 1 invalid
  EXPECT_FALSE(v.Step(4, {.length = 4}, true));             // 1..4 holds it
  EXPECT_TRUE(v.Step(5, {.length = 4}, true));              // 2..5
  EXPECT_FALSE(v.Step(6, {.length = 2}, false));            // 5..6: 6 is invalid
  EXPECT_FALSE(v.Step(7, {.length = 2, .lag = 1}, false));  // 5..6 again, a stride's view
  EXPECT_FALSE(v.Step(8, {.length = 1, .lag = 1}, true));   // 7, invalid
  EXPECT_TRUE(v.Step(9, {.length = 1, .lag = 1}, false));   // 8; 9 itself is invalid
  EXPECT_TRUE(v.Step(11, {.length = 2}, true));             // 10..11
  v.Reset();
  EXPECT_TRUE(v.Step(3, {.length = 4}, true));
}

static_assert(Segmenter::Make(SegmenterConfig{}).has_value(), "a configuration checks at compile time");

}  // namespace
}  // namespace underfoot::core
