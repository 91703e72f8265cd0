// Joint segmentation of the impact pad (features::ImpactPadStream / ExtractImpacts) against the
// simulator's ground-truth contacts, with all sensors and with one sensor flat.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "underfoot/features/impact_pad_features.hpp"
#include "underfoot/sim/impact_pad_sim.hpp"

namespace {

using underfoot::features::ExtractImpacts;
using underfoot::features::ImpactFeatureComputer;
using underfoot::features::ImpactPadFeatureConfig;
using underfoot::features::ImpactPadImpact;
using underfoot::features::ImpactPadStream;
using underfoot::features::ImpactPadStreamCounters;
using underfoot::features::ImpactSegmentView;
using underfoot::sim::ImpactPadRecording;

constexpr int kImpacts = 6;
constexpr int kMetal = 4, kWetMulch = 7;

// One short run per terrain (6 impacts, the 0.5 s tail the protocol uses), generated once.
const ImpactPadRecording& SimRun(int terrain) {
  static std::mutex mu;
  static std::map<int, ImpactPadRecording> cache;
  const std::lock_guard<std::mutex> lock(mu);
  auto it = cache.find(terrain);
  if (it == cache.end()) {
    underfoot::sim::ImpactPadSimConfig c;
    c.impacts_per_run = kImpacts;
    c.tail_s = 0.5;
    it = cache.emplace(terrain, underfoot::sim::ImpactPadSimulator(c).Run(terrain, 1, 2)).first;
  }
  return it->second;
}

std::vector<ImpactPadImpact> Extract(const ImpactPadRecording& r, ImpactPadStreamCounters* counters = nullptr) {
  std::vector<ImpactPadImpact> out;
  ExtractImpacts(
      ImpactPadFeatureConfig{}, r.slow, r.fast,
      [&](const ImpactPadImpact& i, const ImpactSegmentView&, ImpactFeatureComputer&) { out.push_back(i); }, counters);
  return out;
}

// Every true contact found once, its onset within `tolerance_s` of the true start; returns the
// number matched.
std::size_t Matched(const ImpactPadRecording& r, const std::vector<ImpactPadImpact>& found, double tolerance_s) {
  std::size_t matched = 0;
  for (const auto& c : r.contacts) {
    std::size_t hits = 0;
    for (const auto& i : found) hits += std::abs(i.onset_s - c.start_s) < tolerance_s;
    matched += hits == 1;
  }
  return matched;
}

TEST(ImpactPadSegmentation, FindsEveryImpactOnEveryTerrain) {
  for (int terrain = 0; terrain < 10; ++terrain) {
    const auto& r = SimRun(terrain);
    ImpactPadStreamCounters counters;
    const auto found = Extract(r, &counters);
    const std::string name(underfoot::sim::kImpactPadTerrains[static_cast<std::size_t>(terrain)]);
    EXPECT_EQ(found.size(), r.contacts.size()) << name;
    EXPECT_EQ(Matched(r, found, 0.1), r.contacts.size()) << name;
    EXPECT_EQ(counters.impacts, found.size()) << name;
    EXPECT_EQ(counters.truncated, 0U) << name;
    for (const auto& i : found) {
      EXPECT_TRUE(i.triggered[0]) << name << ": the tactile cells must take part";
      EXPECT_NEAR(i.start_s, i.onset_s - 0.5, 1e-12);
      EXPECT_NEAR(i.end_s, i.offset_s + 0.5, 1e-12);
      for (const double v : i.features) ASSERT_TRUE(std::isfinite(v)) << name;
    }
  }
}

TEST(ImpactPadSegmentation, SilentMicrophoneChangesNothingButTheAcousticFeatures) {
  for (int terrain = 0; terrain < 10; ++terrain) {
    auto r = SimRun(terrain);
    const auto clean = Extract(r);
    for (auto& f : r.fast) f.acoustic = 0.0F;
    const auto found = Extract(r);
    ASSERT_EQ(found.size(), clean.size()) << terrain;
    for (std::size_t k = 0; k < found.size(); ++k) {
      EXPECT_FALSE(found[k].triggered[1]);
      // The contact comes from the other sensors; a changed segment would change the tactile block.
      EXPECT_NEAR(found[k].onset_s, clean[k].onset_s, 0.03) << terrain << " impact " << k;
    }
  }
}

TEST(ImpactPadSegmentation, FlatTactileCellsStillSegmentWhereTheCapacitanceSeesTheContact) {
  // A conductor and a wet terrain couple strongly to the electrode: with every tactile cell stuck
  // at one value the capacitance alone carries the contact. On dry, non-conductive terrains the
  // electrode moves too little and nothing is emitted rather than wrong segments (docs).
  for (const int terrain : {kMetal, kWetMulch}) {
    auto r = SimRun(terrain);
    for (auto& f : r.slow) f.tactile_kpa.fill(101.3F);
    const auto found = Extract(r);
    EXPECT_GE(Matched(r, found, 0.2), r.contacts.size() - 1) << terrain;
    EXPECT_LE(found.size(), r.contacts.size());
    for (const auto& i : found) {
      EXPECT_FALSE(i.triggered[0]);
      EXPECT_TRUE(i.triggered[3]);
    }
  }
  for (int terrain : {0, 1, 3}) {  // wood, foam, rug: no false impacts from the jolts alone
    auto r = SimRun(terrain);
    for (auto& f : r.slow) f.tactile_kpa.fill(101.3F);
    const auto found = Extract(r);
    EXPECT_EQ(found.size() - Matched(r, found, 0.2), 0U) << terrain;
  }
}

TEST(ImpactPadSegmentation, StreamEqualsBatchFrameByFrame) {
  const auto& r = SimRun(2);
  const auto batch = Extract(r);
  ImpactPadStream stream(ImpactPadFeatureConfig{});
  std::vector<ImpactPadImpact> live;
  std::size_t m = 0;
  for (const auto& s : r.slow) {
    while (m < r.fast.size() && r.fast[m].time_s < s.time_s) stream.StepFast(r.fast[m++]);
    if (auto i = stream.StepSlow(s)) live.push_back(*i);
  }
  stream.Finish();
  ASSERT_EQ(live.size(), batch.size());
  for (std::size_t k = 0; k < live.size(); ++k)
    for (std::size_t f = 0; f < live[k].features.size(); ++f) EXPECT_EQ(live[k].features[f], batch[k].features[f]);
}

TEST(ImpactPadSegmentation, CutInputCountsTheLastImpactAsTruncated) {
  auto r = SimRun(0);
  const double cut = r.contacts.back().end_s + 0.1;
  std::erase_if(r.slow, [&](const auto& f) { return f.time_s > cut; });
  std::erase_if(r.fast, [&](const auto& f) { return f.time_s > cut; });
  ImpactPadStreamCounters counters;
  const auto found = Extract(r, &counters);
  EXPECT_EQ(found.size(), r.contacts.size() - 1);
  EXPECT_EQ(counters.truncated, 1U);
}

TEST(ImpactPadSegmentation, RecoversFromALastingBaselineStep) {
  // The pad re-seated after the second impact: every cell reads 30 kPa more from then on. The
  // step looks like a contact that never ends; after max_contact_s it is dropped, the resting
  // levels are learned again over 2.5 s (robustly, impacts go on meanwhile), and the impacts
  // after that are found again, with no false ones.
  underfoot::sim::ImpactPadSimConfig c;
  c.impacts_per_run = 12;
  c.tail_s = 0.5;
  auto r = underfoot::sim::ImpactPadSimulator(c).Run(1, 1, 2);
  const double step_s = 0.5 * (r.contacts[1].end_s + r.contacts[2].start_s);
  for (auto& f : r.slow)
    if (f.time_s > step_s)
      for (auto& v : f.tactile_kpa) v += 30.0F;
  ImpactPadStreamCounters counters;
  const auto found = Extract(r, &counters);
  EXPECT_EQ(counters.too_long, 1U);
  const double back_s = step_s + ImpactPadFeatureConfig{}.max_contact_s + 2.5 + 1.9;  // + one step cycle
  std::size_t late = 0, late_truth = 0;
  for (const auto& i : found) late += i.onset_s > back_s;
  for (const auto& t : r.contacts) late_truth += t.start_s > back_s;
  ASSERT_GE(late_truth, 4U);
  EXPECT_EQ(late, late_truth);
  EXPECT_EQ(found.size(), Matched(r, found, 0.1)) << "no false or misplaced impacts";
}

TEST(ImpactPadSegmentation, BadFramesAreRefusedWithTheirIndex) {
  ImpactPadStream stream(ImpactPadFeatureConfig{});
  underfoot::core::ImpactPadSlowFrame s{};
  s.time_s = 0.0;
  s.tactile_kpa.fill(101.0F);
  s.accel_g = {0.0F, 0.0F, 1.0F};
  s.temperature_c = 20.0F;
  (void)stream.StepSlow(s);
  s.time_s = 0.0;  // not after the previous frame
  try {
    (void)stream.StepSlow(s);
    FAIL() << "a repeated time must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("slow frame 1"), std::string::npos) << e.what();
  }
  s.time_s = 1.0;
  s.accel_g[1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW((void)stream.StepSlow(s), std::invalid_argument);
  underfoot::core::ImpactPadFastFrame f{0.5, std::numeric_limits<float>::infinity(), 0.2F};
  try {
    stream.StepFast(f);
    FAIL() << "an infinite sample must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fast frame 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ImpactPadStream(ImpactPadFeatureConfig{}, 2.0),
               std::invalid_argument);  // history shorter than a contact
}

}  // namespace
