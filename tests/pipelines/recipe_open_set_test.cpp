// The open-set study on windows made elsewhere (RunOpenSetOnWindows, docs/open_set.md): on
// synthetic classes far apart, every held-out class is found, the calibration holds, a class is
// learned from its first seconds; a calibration too small for an alpha is said so; fewer than 3
// classes are refused.
#include "underfoot/pipelines/recipe_open_set.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "underfoot/core/random.hpp"

namespace underfoot::pipelines {
namespace {

/// `classes` classes, `runs` runs each of `per_run` windows one second apart (clock 10 Hz), in 4
/// dimensions: class c centred at 4 * e_(c mod 4) (+4 on the next axis for c >= 4), a run offset
/// of sd 0.3, window noise of sd 1.
WindowSet Synthetic(std::size_t classes, std::size_t runs, std::size_t per_run, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  core::BoxMuller normal;
  WindowSet ws;
  ws.num_features = 4;
  std::uint32_t run = 0;
  for (std::size_t c = 0; c < classes; ++c) {
    for (std::size_t r = 0; r < runs; ++r, ++run) {
      double offset[4];
      for (double& o : offset) o = 0.3 * normal.Next(rng);
      for (std::size_t w = 0; w < per_run; ++w) {
        for (std::size_t j = 0; j < 4; ++j) {
          const double centre = (j == c % 4 ? 4.0 : 0.0) + (c >= 4 && j == (c + 1) % 4 ? 4.0 : 0.0);
          ws.features.push_back(centre + offset[j] + normal.Next(rng));
        }
        ws.label.push_back(static_cast<std::int32_t>(c));
        ws.run.push_back(run);
        ws.partition.push_back(run);
        ws.partition_label.push_back(static_cast<std::int32_t>(c));
        ws.start.push_back(10 * w);
        ws.length.push_back(10);
      }
    }
  }
  return ws;
}

Recipe SyntheticRecipe(std::size_t classes) {
  Recipe r;
  r.name = "synthetic";
  for (std::size_t c = 0; c < classes; ++c) r.classes.push_back(fmt::format("c{}", c));
  r.clock_rate_hz = 10.0;
  return r;
}

models::train::ModelSpec Forest() {
  models::train::RandomForestParams p;
  p.num_trees = 20;
  p.seed = 3;
  p.threads = 2;
  return p;
}

TEST(OpenSetOnWindows, FindsClassesFarApartAndTheCalibrationHolds) {
  const auto ws = Synthetic(4, 6, 40, 11);
  OpenSetOptions o;
  o.learn_s = {5.0, 20.0};
  o.learning_runs = 2;
  const auto s = RunOpenSetOnWindows(SyntheticRecipe(4), ws, Forest(), "synthetic", "windows", o);
  ASSERT_EQ(s.views.size(), 1U);
  const auto& v = s.views[0];
  EXPECT_EQ(v.runs, 24U);
  EXPECT_EQ(v.windows, 960U);
  ASSERT_EQ(v.held_out.size(), 4U);
  for (const auto& h : v.held_out) {
    // Every window of the never-seen class is further from the known ones than the noise.
    EXPECT_GT(h.auroc, 0.95) << h.terrain;
    EXPECT_EQ(h.known_runs, 18U);
    EXPECT_EQ(h.unknown_runs, 6U);
    EXPECT_EQ(h.unknown_windows, 5U * 240U);  // each fold's model scores every unknown window
    EXPECT_LT(h.smallest_p_value, 0.01);      // over 500 calibration windows
    EXPECT_GT(h.known_accuracy, 0.95);
  }
  // False alarms at 1 % and 5 %: at most 2 points above alpha.
  EXPECT_LE(v.mean_false_alarm[0], 0.03);
  EXPECT_LE(v.mean_false_alarm[1], 0.07);
  // Learned from its first 5 s (5 windows, against hundreds of each known class in the forest's
  // reservoir) the class is recognised on most of its other runs' windows, from 20 s more (0.74 and 0.89 when written).
  ASSERT_EQ(v.mean_learned_recall.size(), 2U);
  EXPECT_GT(v.mean_learned_recall[0], 0.6);
  EXPECT_GT(v.mean_learned_recall[1], 0.8);
  EXPECT_GT(v.mean_learned_recall[1], v.mean_learned_recall[0]);
  EXPECT_GT(v.mean_known_accuracy_after[1], v.mean_known_accuracy_before[1] - 0.02);
  EXPECT_EQ(FormatOpenSet(s).find("nothing can be flagged"), std::string::npos);
}

TEST(OpenSetOnWindows, SaysWhenTheCalibrationIsTooSmallForAnAlpha) {
  // 3 classes of 8 one-window runs: a fold calibrates on about 13 windows, so no p-value can be
  // below 1/14 > 5 %.
  const auto ws = Synthetic(3, 8, 1, 5);
  OpenSetOptions o;
  o.learn_s.clear();
  const auto s = RunOpenSetOnWindows(SyntheticRecipe(3), ws, Forest(), "synthetic", "windows", o);
  const auto& v = s.views[0];
  ASSERT_EQ(v.held_out.size(), 3U);
  for (const auto& h : v.held_out) {
    EXPECT_GT(h.smallest_p_value, 0.05);
    EXPECT_EQ(h.flagged[0], 0.0);
    EXPECT_EQ(h.flagged[1], 0.0);
  }
  EXPECT_NE(FormatOpenSet(s).find("at alpha = 1 %, 5 % nothing can be flagged"), std::string::npos) << FormatOpenSet(s);
  EXPECT_NE(OpenSetHtml(s).find("nothing can be flagged"), std::string::npos);
}

TEST(OpenSetOnWindows, RefusesFewerThanThreeClasses) {
  const auto ws = Synthetic(2, 4, 5, 1);
  try {
    (void)RunOpenSetOnWindows(SyntheticRecipe(2), ws, Forest(), "two classes", "windows", OpenSetOptions{});
    FAIL() << "two classes were accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("two classes: the open-set study holds out one class"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace underfoot::pipelines
