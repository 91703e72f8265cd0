// The impact-pad protocol's splits, change sequences and studies (pipelines/impact_pad.hpp), on a
// small synthetic feature matrix whose answer is known.
#include "underfoot/pipelines/impact_pad.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <stdexcept>
#include <string>

namespace {

using underfoot::features::kImpactPadFeatureCount;
using underfoot::features::kImpactSensorFeatureBegin;
using underfoot::pipelines::ImpactPadDataset;

constexpr std::size_t kClasses = 10, kGroupsPerClass = 20, kRowsPerGroup = 5;

// Only the tactile block carries the class (its mean shifts with the class); every other block is
// noise. Corrupted variants: the sensor's block replaced by noise (kind 0) or zeros (kind 1).
ImpactPadDataset Synthetic() {
  ImpactPadDataset d;
  d.classes = {"c0", "c1", "c2", "c3", "c4", "c5", "c6", "c7", "c8", "c9"};
  d.feature_names.assign(underfoot::features::ImpactPadFeatureNames().begin(),
                         underfoot::features::ImpactPadFeatureNames().end());
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  int group = 0;
  for (std::size_t c = 0; c < kClasses; ++c)
    for (std::size_t g = 0; g < kGroupsPerClass; ++g, ++group)
      for (std::size_t i = 0; i < kRowsPerGroup; ++i) {
        for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k)
          d.X.push_back(noise(rng) + (k < kImpactSensorFeatureBegin[1] ? 3.0 * static_cast<double>(c) : 0.0));
        d.y.push_back(static_cast<std::int32_t>(c));
        d.points.push_back(
            {static_cast<int>(c), static_cast<int>(g / 4), static_cast<int>(g % 4), static_cast<int>(i), group, 0.0});
      }
  d.num_groups = static_cast<std::size_t>(group);
  for (std::size_t kind = 0; kind < 2; ++kind)
    for (std::size_t s = 0; s < underfoot::features::kImpactSensorCount; ++s) {
      auto& v = d.corrupted[kind][s];
      v = d.X;
      for (std::size_t r = 0; r < d.rows(); ++r)
        for (std::size_t k = kImpactSensorFeatureBegin[s]; k < kImpactSensorFeatureBegin[s + 1]; ++k)
          v[r * kImpactPadFeatureCount + k] = kind == 0 ? noise(rng) : 0.0;
    }
  return d;
}

TEST(ImpactPadSplit, GroupsNeverOnBothSidesAndEveryTerrainTested) {
  const auto d = Synthetic();
  for (std::uint64_t seed = 0; seed < 50; ++seed) {
    const auto s = underfoot::pipelines::MakeImpactPadSplit(d, 4, seed);
    ASSERT_EQ(s.train.size() + s.test.size(), d.rows());
    std::set<int> train_groups, test_groups;
    for (const auto i : s.train) train_groups.insert(d.points[i].group);
    for (const auto i : s.test) test_groups.insert(d.points[i].group);
    for (const int g : test_groups)
      ASSERT_EQ(train_groups.count(g), 0U) << "group " << g << " on both sides, seed " << seed;
    ASSERT_EQ(test_groups.size(), 4 * kClasses);
    // The test rows come group by group, impacts in order.
    for (std::size_t k = 1; k < s.test.size(); ++k) {
      const auto& a = d.points[s.test[k - 1]];
      const auto& b = d.points[s.test[k]];
      if (a.group == b.group) {
        ASSERT_EQ(b.impact, a.impact + 1);
      }
    }
  }
  EXPECT_THROW((void)underfoot::pipelines::MakeImpactPadSplit(d, 20, 1), std::invalid_argument);
}

TEST(ImpactPadSplit, WholeTrialsHeldOutKeepEveryTestTrialOutOfTraining) {
  const auto d = Synthetic();
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const auto s = underfoot::pipelines::MakeImpactPadSplit(d, 4, seed, true);
    std::set<std::pair<int, int>> train_trials, test_trials;  // (terrain, trial)
    std::set<int> test_groups;
    for (const auto i : s.train) train_trials.insert({d.points[i].terrain, d.points[i].trial});
    for (const auto i : s.test)
      test_trials.insert({d.points[i].terrain, d.points[i].trial}), test_groups.insert(d.points[i].group);
    ASSERT_EQ(test_trials.size(), kClasses) << "one trial per terrain";
    ASSERT_EQ(test_groups.size(), 4 * kClasses) << "all four sets of it";
    for (const auto& t : test_trials) ASSERT_EQ(train_trials.count(t), 0U);
  }
}

TEST(ImpactPadChangeSequence, HasExactlyTheAskedNumberOfChanges) {
  std::vector<std::vector<std::size_t>> pool(kClasses);
  for (std::size_t c = 0; c < kClasses; ++c)
    for (std::size_t i = 0; i < 100; ++i) pool[c].push_back(c * 100 + i);
  for (const std::size_t changes : {0UL, 1UL, 10UL, 340UL, 500UL, 999UL}) {
    const auto seq = underfoot::pipelines::MakeChangeSequence(pool, 1000, changes, 3);
    ASSERT_EQ(seq.size(), 1000U);
    std::size_t seen = 0;
    std::vector<std::size_t> next(kClasses, 0);
    for (std::size_t k = 0; k < seq.size(); ++k) {
      const std::size_t c = seq[k] / 100;
      if (k > 0 && c != seq[k - 1] / 100) ++seen;
      EXPECT_EQ(seq[k], c * 100 + next[c]++ % 100);  // each class's rows in order, cycling
    }
    EXPECT_EQ(seen, changes);
  }
  pool[3].clear();
  EXPECT_THROW((void)underfoot::pipelines::MakeChangeSequence(pool, 10, 2, 1), std::invalid_argument);
}

TEST(ImpactPadStudies, FindTheInformativeSensorAndRunEveryStudy) {
  const auto d = Synthetic();
  underfoot::pipelines::ImpactPadStudyOptions o;
  o.repetitions = 3;
  o.study_repetitions = 2;
  o.trees = 20;
  o.changes_per_1000 = {10, 500};
  o.corruption_ratios = {0.0, 1.0};
  const auto r = underfoot::pipelines::RunImpactPadStudies(d, o);
  ASSERT_EQ(r.comparison.size(), 7U);
  EXPECT_EQ(r.comparison[3].name, "random forest");
  EXPECT_GT(r.comparison[3].accuracy.mean, 90.0);
  ASSERT_EQ(r.sensors.size(), 9U);
  EXPECT_EQ(r.sensors[0].name, "tactile");
  EXPECT_GT(r.sensors[0].accuracy.mean, 90.0);
  EXPECT_LT(r.sensors[1].accuracy.mean, 30.0);  // acoustic: noise only (chance is 10 %)
  EXPECT_EQ(r.sensors[4].name, "acoustic + accelerometer + capacitive");
  EXPECT_LT(r.sensors[4].accuracy.mean, 30.0);  // everything but the tactile block
  ASSERT_EQ(r.changes.size(), 2U);
  // Memory pays on long stretches of one terrain and not when the terrain changes every other step.
  EXPECT_GE(r.changes[0].memory.mean, r.changes[0].rf.mean);
  for (std::size_t k = 0; k < 3; ++k) {
    ASSERT_EQ(r.corruption[k].size(), 2U);
    EXPECT_NEAR(r.corruption[k][0].rf.mean, r.full_accuracy_same_splits.mean, 1e-9);  // nothing corrupted
    EXPECT_LT(r.corruption[k][1].rf.mean, r.corruption[k][0].rf.mean);                // everything corrupted
  }
  EXPECT_GT(r.trial_rf.mean, 90.0);  // the synthetic classes do not depend on the trial
  EXPECT_EQ(r.pca_dims, 18U);
  EXPECT_GT(r.pca_explained, 0.0);
  EXPECT_LE(r.pca_explained, 1.0);
  const auto j = underfoot::pipelines::ToJson(r);
  EXPECT_EQ(j["comparison"].size(), 7U);
  EXPECT_EQ(j["sensor_subsets"].size(), 9U);
  EXPECT_FALSE(underfoot::pipelines::FormatImpactPadTables(r).empty());
}

TEST(ImpactPadStudies, RefuseAnEmptyDatasetAndBadOptions) {
  EXPECT_THROW((void)underfoot::pipelines::RunImpactPadStudies(ImpactPadDataset{}, {}), std::invalid_argument);
  const auto d = Synthetic();
  underfoot::pipelines::ImpactPadStudyOptions o;
  o.repetitions = 1;
  o.trees = 5;
  o.studies = {"pca"};
  o.pca_dims = 0;
  EXPECT_THROW((void)underfoot::pipelines::RunImpactPadStudies(d, o), std::invalid_argument);
  o.studies = {"changes"};
  o.changes_per_1000 = {1000};
  EXPECT_THROW((void)underfoot::pipelines::RunImpactPadStudies(d, o), std::invalid_argument);
}

}  // namespace
