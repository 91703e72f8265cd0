// The skin-vibration studies (pipelines/skin_vibration.hpp): the shared blocks against hand values,
// the grip-force descriptors on a constructed record, the HapMat reader's refusals and its block
// split on constructed recordings, and a reduced run of every simulator study.
#include "underfoot/pipelines/skin_vibration.hpp"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <string>

#include "support/scratch_dir.hpp"
#include "underfoot/pipelines/skin_vibration_common.hpp"

namespace underfoot::pipelines {
namespace {

TEST(SkinVibration, ClassToClusterAccuracyByHand) {
  // Cluster 0 holds classes {0, 0, 1}: majority 0, 2 right. Cluster 1 holds {1, 1, 1, 0}: 3 right.
  const std::vector<std::int32_t> truth = {0, 0, 1, 1, 1, 1, 0};
  const std::vector<std::int32_t> cluster = {0, 0, 0, 1, 1, 1, 1};
  std::vector<std::int32_t> majority;
  EXPECT_DOUBLE_EQ(skin::ClassToClusterAccuracy(truth, cluster, 2, 2, &majority), 100.0 * 5.0 / 7.0);
  EXPECT_EQ(majority, (std::vector<std::int32_t>{0, 1}));
  // Both clusters may take the same class; an empty cluster takes none.
  const std::vector<std::int32_t> all_zero = {0, 0, 0, 0, 0, 0, 0};
  EXPECT_DOUBLE_EQ(skin::ClassToClusterAccuracy(truth, all_zero, 2, 2, &majority), 100.0 * 4.0 / 7.0);
  EXPECT_EQ(majority, (std::vector<std::int32_t>{1, -1}));
}

TEST(SkinVibration, StratifiedSplitKeepsClassSharesAndIsSeeded) {
  std::vector<std::int32_t> y;
  for (int i = 0; i < 150; ++i) y.push_back(i / 30);
  const auto s = skin::StratifiedSplit(y, 0.7, 5);
  ASSERT_EQ(s.train.size(), 105U);
  ASSERT_EQ(s.test.size(), 45U);
  std::vector<int> per(5, 0);
  for (const auto i : s.test) ++per[static_cast<std::size_t>(y[i])];
  EXPECT_EQ(per, (std::vector<int>{9, 9, 9, 9, 9}));
  std::set<std::size_t> all(s.train.begin(), s.train.end());
  all.insert(s.test.begin(), s.test.end());
  EXPECT_EQ(all.size(), 150U);
  EXPECT_EQ(skin::StratifiedSplit(y, 0.7, 5).test, s.test);
  EXPECT_NE(skin::StratifiedSplit(y, 0.7, 6).test, s.test);
  EXPECT_THROW((void)skin::StratifiedSplit(y, 1.0, 5), std::invalid_argument);
}

TEST(SkinVibration, StandardiserByHand) {
  const std::vector<double> x = {1, 10, 3, 10, 5, 10};  // column 0: mean 3, sd sqrt(8/3); column 1 constant
  const auto s = skin::Standardiser::Fit(x, 3, 2);
  EXPECT_DOUBLE_EQ(s.mean[0], 3.0);
  EXPECT_DOUBLE_EQ(s.scale[0], std::sqrt(8.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.scale[1], 1.0);
  const auto z = s.Apply(x);
  EXPECT_DOUBLE_EQ(z[0], -2.0 / std::sqrt(8.0 / 3.0));
  EXPECT_DOUBLE_EQ(z[1], 0.0);
}

TEST(SkinVibration, GripForceFeaturesOnAConstructedRecord) {
  sim::SkinRecording r;
  r.rate_hz = 250.0;
  r.samples = 250;
  r.behaviour = sim::SkinBehaviour::kGrip;
  r.accel.assign(static_cast<std::size_t>(sim::kSkinCells * sim::kSkinAxes) * r.samples, 0.0);
  r.force.assign(static_cast<std::size_t>(sim::kSkinCells * sim::kSkinForceSensorsPerCell) * r.samples, 0.0);
  // One sensor ramps 0 -> 10 N over the first 100 samples, then holds: the total is that sensor.
  for (std::size_t t = 0; t < r.samples; ++t) r.force[t] = t < 100 ? 0.1 * static_cast<double>(t) : 10.0;
  const auto f = SkinForceFeatures(r);
  ASSERT_EQ(f.size(), SkinForceFeatureNames().size());
  const double mean = (0.1 * 99.0 * 100.0 / 2.0 + 150.0 * 10.0) / 250.0;
  EXPECT_NEAR(f[0], mean, 1e-12);
  EXPECT_DOUBLE_EQ(f[2], 10.0);
  EXPECT_DOUBLE_EQ(f[3], 90.0 / 250.0);  // first sample >= 9 N is t = 90
  r.force[5] = std::nan("");
  EXPECT_THROW((void)SkinForceFeatures(r), std::invalid_argument);
}

// Five constructed "materials": sinusoids of different frequencies plus noise, 100 Hz, 30 s.
std::filesystem::path WriteHapMatLike(const std::string& tag, const std::string& damage = "") {
  const auto dir = test_support::ScratchDir("uf_hapmat") / tag;
  std::filesystem::create_directories(dir);
  const char* names[] = {"Fabric", "Leather", "Metal", "Paper", "Wood"};
  for (int m = 0; m < 5; ++m) {
    std::ofstream out(dir / (std::string(names[m]) + "_1.csv"));
    out << "time,accel_x,accel_y,accel_z,gyro_x,gyro_y,gyro_z,rota_x,rota_y,rota_z\n";
    std::uint64_t state = 12345U + static_cast<std::uint64_t>(m);
    for (int i = 0; i < 3000; ++i) {
      if (damage == "gap" && m == 3 && i == 1500) continue;
      const double t = i / 100.0;
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      const double noise = static_cast<double>(state >> 40) / static_cast<double>(1ULL << 24) - 0.5;
      const double f = 3.0 + 7.0 * m;
      const double a = std::sin(2 * std::numbers::pi * f * t) + 0.3 * noise;
      out << fmt::format("{:.2f},{},{},{},{},{},{},0,0,0\n", t, a, 0.5 * a + 0.1 * noise, noise, 0.2 * a, noise, 0.1,
                         0);
    }
    out << "\n";
  }
  return dir;
}

TEST(SkinVibration, HapMatBlockSplitOnConstructedRecordings) {
  const auto dir = WriteHapMatLike("ok");
  HapMatOptions o;
  o.grid.C = {1.0, 16.0};
  o.grid.gamma = {0.1, 1.0};
  const auto r = RunHapMatStudy(dir, o);
  EXPECT_EQ(r.materials.size(), 5U);
  EXPECT_EQ(r.windows_per_material, 30U);
  EXPECT_NEAR(r.rate_hz, 100.0, 1e-6);
  ASSERT_EQ(r.rows.size(), 22U);
  for (const auto& row : r.rows) {
    EXPECT_GE(row.block_accuracy, 0.0);
    EXPECT_LE(row.block_accuracy, 100.0);
    if (row.descriptor == "mobility") {
      // Five distinct frequencies: mobility (the mean frequency) separates them.
      EXPECT_GE(row.block_accuracy, 95.0) << row.sensors;
    }
  }
  EXPECT_EQ(r.best_confusion.Total(), 150U);
  const auto j = ToJson(r);
  EXPECT_EQ(j["rows"].size(), 22U);
  EXPECT_NE(FormatHapMatTables(r).find("block split"), std::string::npos);
}

TEST(SkinVibration, HapMatRefusesAGapNamingTheLine) {
  const auto dir = WriteHapMatLike("gap", "gap");
  try {
    (void)RunHapMatStudy(dir, {});
    ADD_FAILURE() << "a gap was accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("Paper_1.csv:1502:1: a gap of 0.02 s"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)RunHapMatStudy("/nonexistent/hapmat", {}), std::runtime_error);
}

TEST(SkinVibration, ReducedProtocolRunsEveryStudy) {
  auto o = SkinVibrationProtocol(true);
  o.trials = 6;
  o.split_repeats = 1;
  o.cv_folds = 3;
  o.cv_repeats = 1;
  o.grid.C = {1.0, 32.0};
  o.grid.gamma = {0.05, 0.5};
  o.hardness_folds = 3;
  o.hardness_repeats = 1;
  o.hardness_inner_folds = 2;
  o.unseen_weights_kg = {0.7};
  const auto r = RunSkinVibrationStudies(o);
  ASSERT_EQ(r.texture.size(), features::kSkinDescriptorSets.size());
  double best = 0.0;
  for (const auto& t : r.texture) {
    // 60 records, 70/30: 18 test records (4 of each texture, rounded per class).
    EXPECT_EQ(t.confusion.Total(), 10U * 6U - 5U * 8U) << t.descriptor;
    EXPECT_GE(t.mean_confidence, 0.2);
    EXPECT_LE(t.mean_confidence, 1.0);
    best = std::max(best, t.accuracy_mean);
  }
  EXPECT_GE(best, 40.0) << "no descriptor set beats chance (20 %) clearly";
  ASSERT_EQ(r.weight.size(), features::kSkinDescriptorSets.size());
  for (const auto& w : r.weight) EXPECT_EQ(w.accuracy.size(), 5U);
  ASSERT_EQ(r.categories.size(), 12U);  // (5 textures + pooled) x (full, diagonal)
  double diagonal_sum = 0.0;
  const SkinCategoryRow* bubble = nullptr;
  for (const auto& c : r.categories) {
    ASSERT_EQ(c.heavy_share.size(), 1U);
    EXPECT_GE(c.heavy_share[0], 0.0);
    EXPECT_LE(c.heavy_share[0], 100.0);
    if (c.covariance == "diagonal" && c.texture != "all textures") diagonal_sum += c.accuracy;
    if (c.covariance == "diagonal" && c.texture == "bubble_plastic") bubble = &c;
  }
  // 6 trials per object (measured: mean 68 %, bubble plastic 100 %). Bubble plastic's spectrum
  // moves with the sliding speed, so its clusters are the weights, and fresh 0.7 kg trials must
  // land mostly in the light one (a swapped cluster-to-class mapping would put them in the heavy).
  EXPECT_GT(diagonal_sum / 5.0, 60.0);
  ASSERT_NE(bubble, nullptr);
  EXPECT_GE(bubble->accuracy, 90.0);
  EXPECT_LT(bubble->heavy_share[0], 50.0);
  EXPECT_EQ(r.hardness.confusion.Total(), 60U);
  EXPECT_EQ(r.pairs.size(), 10U);
  const auto j = ToJson(r);
  EXPECT_EQ(j["texture"].size(), 11U);
  EXPECT_EQ(j["pairwise_clustering"].size(), 10U);
  const auto tables = FormatSkinVibrationTables(r);
  EXPECT_NE(tables.find("hardness"), std::string::npos);
  // Deterministic whatever the thread count.
  o.threads = 1;
  EXPECT_EQ(ToJson(RunSkinVibrationStudies(o))["texture"], j["texture"]);
}

}  // namespace
}  // namespace underfoot::pipelines
