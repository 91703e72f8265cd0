// The wheel-energy classifier on BorealTC-shaped data (pipelines/wheel_energy_borealtc.hpp): the
// speed polynomial fit against an independent least-squares solution (numpy.polyfit's problem,
// solved here by the normal equations in long double), the binned residual spread, the whole study
// on synthetic runs of two terrains with known K_e(v) curves, the grouped folds, the MIXED run
// against the membership classifier's own Step, bad input naming file:line, and the real data.
#include "underfoot/pipelines/wheel_energy_borealtc.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>

#include "underfoot/core/random.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/pipelines/recipe_data.hpp"

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::pipelines {
namespace {
namespace fs = std::filesystem;

/// Least squares in the monomial basis of v by the normal equations in long double (Gauss-Jordan
/// with partial pivoting): the problem numpy.polyfit solves; well conditioned enough at degree <= 3
/// on [0, 1] for a 1e-9 comparison.
std::vector<long double> ReferencePolyfit(const std::vector<double>& v, const std::vector<double>& y,
                                          std::size_t degree) {
  const std::size_t P = degree + 1;
  std::vector<long double> a(P * (P + 1), 0.0L);
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::vector<long double> p(P);
    p[0] = 1.0L;
    for (std::size_t j = 1; j < P; ++j) p[j] = p[j - 1] * static_cast<long double>(v[i]);
    for (std::size_t r = 0; r < P; ++r) {
      for (std::size_t c = 0; c < P; ++c) a[r * (P + 1) + c] += p[r] * p[c];
      a[r * (P + 1) + P] += p[r] * static_cast<long double>(y[i]);
    }
  }
  for (std::size_t c = 0; c < P; ++c) {
    std::size_t piv = c;
    for (std::size_t r = c + 1; r < P; ++r)
      if (std::fabs(a[r * (P + 1) + c]) > std::fabs(a[piv * (P + 1) + c])) piv = r;
    for (std::size_t k = 0; k <= P; ++k) std::swap(a[c * (P + 1) + k], a[piv * (P + 1) + k]);
    for (std::size_t r = 0; r < P; ++r) {
      if (r == c) continue;
      const long double f = a[r * (P + 1) + c] / a[c * (P + 1) + c];
      for (std::size_t k = c; k <= P; ++k) a[r * (P + 1) + k] -= f * a[c * (P + 1) + k];
    }
  }
  std::vector<long double> out(P);
  for (std::size_t r = 0; r < P; ++r) out[r] = a[r * (P + 1) + P] / a[r * (P + 1) + r];
  return out;
}

long double EvalMonomial(const std::vector<long double>& c, double v) {
  long double s = 0.0L;
  for (std::size_t j = c.size(); j-- > 0;) s = s * static_cast<long double>(v) + c[j];
  return s;
}

TEST(SpeedPolynomialModel, FitMatchesTheLeastSquaresSolution) {
  core::SplitMix64 rng(7);
  std::vector<double> v, y;
  for (int i = 0; i < 2000; ++i) {
    const double s = 0.02 + 0.9 * rng.Uniform();
    v.push_back(s);
    y.push_back(0.4 + 0.7 * s - 0.5 * s * s + 0.2 * (rng.Uniform() - 0.5));
  }
  for (std::size_t degree = 0; degree <= 3; ++degree) {
    const auto m = FitSpeedPolynomialModel(v, y, degree, 1.0);
    ASSERT_TRUE(m) << m.error().message;
    const auto ref = ReferencePolyfit(v, y, degree);
    for (double s = 0.0; s <= 1.0; s += 0.05)
      EXPECT_NEAR(m->Evaluate(s), static_cast<double>(EvalMonomial(ref, s)), 1e-10)
          << "degree " << degree << " v " << s;
  }
  // Noise-free data of degree 2 is reproduced exactly by degree 2 and 3.
  std::vector<double> exact;
  for (const double s : v) exact.push_back(1.5 - 2.0 * s + 0.75 * s * s);
  for (std::size_t degree : {2U, 3U}) {
    const auto m = FitSpeedPolynomialModel(v, exact, degree, 1.0);
    ASSERT_TRUE(m);
    for (double s = 0.0; s <= 1.0; s += 0.1) EXPECT_NEAR(m->Evaluate(s), 1.5 - 2.0 * s + 0.75 * s * s, 1e-12);
  }
  // The clamp holds the model at its edges.
  auto held = *FitSpeedPolynomialModel(v, exact, 2, 1.0);
  held.v_low = 0.2;
  held.v_high = 0.6;
  EXPECT_EQ(held.Evaluate(0.0), held.Evaluate(0.2));
  EXPECT_EQ(held.Evaluate(0.9), held.Evaluate(0.6));
  EXPECT_NEAR(held.Evaluate(0.4), 1.5 - 2.0 * 0.4 + 0.75 * 0.16, 1e-12);
  // Refusals.
  EXPECT_FALSE(FitSpeedPolynomialModel(std::vector<double>{0.1, 0.1, 0.1}, std::vector<double>{1, 2, 3}, 2, 1.0));
  EXPECT_FALSE(FitSpeedPolynomialModel(std::vector<double>{0.1}, std::vector<double>{1}, 1, 1.0));
  EXPECT_FALSE(FitSpeedPolynomialModel(std::vector<double>{0.1, NAN}, std::vector<double>{1, 2}, 1, 1.0));
}

TEST(SpeedPolynomialModel, BinnedResidualStdAveragesBins) {
  SpeedPolynomialModel zero;  // f = 0: residual = K_e
  // Bin [0, 0.1): residuals +-1 (rms 1), bin [0.1, 0.2): +-3 (rms 3), bin [0.2, 0.3): one sample (skipped).
  const std::vector<double> v = {0.01, 0.02, 0.05, 0.06, 0.11, 0.12, 0.25};
  const std::vector<double> ke = {1, -1, 1, -1, 3, -3, 100};
  EXPECT_NEAR(SpeedBinnedResidualStd(zero, v, ke, 0.1, 2), 2.0, 1e-15);
  // No bin with 10 samples: the plain RMS over all.
  double sq = 0;
  for (const double k : ke) sq += k * k;
  EXPECT_NEAR(SpeedBinnedResidualStd(zero, v, ke, 0.1, 10), std::sqrt(sq / 7.0), 1e-12);
}

// Two terrains with K_e(v) known: both sides draw the same current I = I_n g_s(v) at the same
// speed, so K_e = I / I_n = g_s(v) for every R / C_e (the voltage weights cancel).
double Soft(double v) { return 0.8 + 0.5 * v - 0.3 * v * v; }
double Hard(double v) { return 0.3 + 0.2 * v + 0.1 * v * v; }
constexpr double kNoise = 0.05;
constexpr std::size_t kStillPerRun = 5;

double Gaussian(core::SplitMix64& rng) {
  const double u1 = std::max(rng.Uniform(), 1e-300), u2 = rng.Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
}

BorealRun SyntheticRun(std::int32_t label, std::size_t index, std::uint64_t seed, double nominal) {
  core::SplitMix64 rng(seed);
  BorealRun r;
  r.label = label;
  r.folder = label == 0 ? "SOFT" : "HARD";
  r.id = std::to_string(index);
  r.name = r.folder + "/" + r.id;
  const std::size_t n = 150 + 20 * index;
  double v = 0.1 + 0.7 * rng.Uniform();
  for (std::size_t k = 0; k < n; ++k) {
    r.time.push_back(static_cast<double>(k) * 2.0 / 13.0);
    if (k < kStillPerRun) {  // standing still at the start of every run
      r.cur_l.push_back(0.59);
      r.cur_r.push_back(0.59);
      r.vel_l.push_back(0.0);
      r.vel_r.push_back(0.0);
      continue;
    }
    v = std::clamp(v + 0.08 * (rng.Uniform() - 0.5), 0.05, 0.9);
    const double g = (label == 0 ? Soft(v) : Hard(v)) + kNoise * Gaussian(rng);
    const double sign = rng.Uniform() < 0.2 ? -1.0 : 1.0;  // some reversing: |w| enters
    r.cur_l.push_back(nominal * g);
    r.cur_r.push_back(nominal * g);
    r.vel_l.push_back(sign * v);
    r.vel_r.push_back(sign * v);
  }
  return r;
}

BorealEnergyOptions SyntheticOptions() {
  BorealEnergyOptions o;
  o.classes = {"SOFT", "HARD"};
  o.variables = {BorealSpeedVariable::kMeanAbsSideSpeed};
  o.resistance_ratios = {0.0, 0.015};
  o.energy_windows = {1};  // K_e per sample = I / I_n exactly
  o.degrees = {1, 2, 3};
  o.memory_coefficients = {0.3, 0.1};
  o.full_grid = true;
  return o;
}

std::vector<BorealRun> SyntheticRuns(const BorealEnergyOptions& o) {
  std::vector<BorealRun> runs;
  for (std::int32_t c = 0; c < 2; ++c)
    for (std::size_t i = 0; i < 10; ++i)
      runs.push_back(SyntheticRun(c, i, 100 * static_cast<std::uint64_t>(c) + i + 1, o.nominal_current));
  return runs;
}

TEST(WheelEnergyBorealtc, SyntheticStudyRecoversTheCurvesAndClassifies) {
  const auto o = SyntheticOptions();
  const auto runs = SyntheticRuns(o);
  const auto r = RunBorealEnergyStudy(runs, nullptr, o);
  ASSERT_EQ(r.curves.size(), 2U);
  std::size_t total = 0;
  for (const auto& run : runs) total += run.time.size();
  EXPECT_EQ(r.samples, total);
  EXPECT_EQ(r.standstill, runs.size() * kStillPerRun);  // the standstill rule, not silently classified
  EXPECT_EQ(r.classified(), total - runs.size() * kStillPerRun);

  // The final curves equal the least-squares polynomial of the final degree on the same samples,
  // and are close to the true curves.
  for (std::size_t c = 0; c < 2; ++c) {
    std::vector<double> v, ke;
    for (const auto& run : runs) {
      if (run.label != static_cast<std::int32_t>(c)) continue;
      const auto e = ComputeBorealEnergy(run, r.final_config.variable, r.final_config.resistance_ratio,
                                         o.nominal_current, r.final_config.energy_window, o.standstill_speed);
      for (std::size_t k = 0; k < e.ke.size(); ++k) {
        if (!e.moving[k]) continue;
        EXPECT_NEAR(e.ke[k], run.cur_l[k] / o.nominal_current, 1e-12);  // K_e = I / I_n here
        v.push_back(e.v[k]);
        ke.push_back(e.ke[k]);
      }
    }
    const auto ref = ReferencePolyfit(v, ke, r.curves[c].model.degree);
    for (double s = 0.05; s <= 0.9; s += 0.05) {
      EXPECT_NEAR(r.curves[c].model.Evaluate(s), static_cast<double>(EvalMonomial(ref, s)), 1e-9) << c << " " << s;
      // The random-walk speeds visit the ends of [0.05, 0.9] rarely: a wider tolerance there.
      const double tol = s >= 0.15 && s <= 0.7 ? 0.02 : 0.06;
      EXPECT_NEAR(r.curves[c].model.Evaluate(s), c == 0 ? Soft(s) : Hard(s), tol) << c << " " << s;
    }
    EXPECT_NEAR(r.curves[c].sigma, kNoise, 0.2 * kNoise);
  }
  // Separation at v = 0.5 is 0.55 = 11 sigma: near-perfect without memory, perfect with it.
  EXPECT_GT(r.plain.Accuracy(), 0.97);
  EXPECT_GE(r.with_memory.Accuracy(), r.plain.Accuracy());
  EXPECT_GT(r.with_memory.Accuracy(), 0.995);
  EXPECT_NEAR(r.baseline_accuracy, 0.5, 0.15);
  EXPECT_EQ(r.grid.size(), 2U * 3U);
  ASSERT_EQ(r.accuracy_by_memory.size(), 3U);
  EXPECT_EQ(r.memory_values[0], 1.0);
  EXPECT_DOUBLE_EQ(r.accuracy_by_memory[0], r.plain.Accuracy());  // a = 1 is the no-memory result
  const auto j = r.ToJson();
  EXPECT_EQ(j["classified"].get<std::size_t>(), r.classified());
  EXPECT_FALSE(FormatBorealEnergyTables(r).empty());
  EXPECT_NE(RenderBorealEnergySection(r).find("<svg class=\"heatmap\""), std::string::npos);
  EXPECT_NE(RenderBorealEnergySection(r).find("<svg class=\"lines\""), std::string::npos);
}

TEST(WheelEnergyBorealtc, GroupedFoldsKeepEveryRunOnOneSide) {
  const auto o = SyntheticOptions();
  const auto runs = SyntheticRuns(o);
  auto fast = o;
  fast.full_grid = false;
  const auto r = RunBorealEnergyStudy(runs, nullptr, fast);
  ASSERT_EQ(r.folds.size(), o.folds);
  std::set<std::string> seen;
  std::size_t listed = 0;
  for (std::size_t k = 0; k < r.folds.size(); ++k) {
    std::set<std::int32_t> classes_in_fold;
    for (const auto& name : r.folds[k].test_runs) {
      EXPECT_TRUE(seen.insert(name).second) << name << " is tested in two folds";
      ++listed;
      for (const auto& rr : r.run_results)
        if (rr.name == name) {
          EXPECT_EQ(rr.fold, k);
          classes_in_fold.insert(rr.label);
        }
    }
    EXPECT_EQ(classes_in_fold.size(), 2U) << "fold " << k << " is not stratified";
  }
  EXPECT_EQ(listed, runs.size());
  // Per run the samples add up; every test sample of a run is scored by a model that never saw it
  // (the training set of a fold is the other folds' runs, by construction).
  std::size_t scored = 0;
  for (const auto& rr : r.run_results) scored += rr.samples - rr.standstill;
  EXPECT_EQ(scored, r.classified());
}

TEST(WheelEnergyBorealtc, MixedRunUsesTheClassifiersStep) {
  auto o = SyntheticOptions();
  o.full_grid = false;
  const auto runs = SyntheticRuns(o);
  // A mixed run: soft then hard, with an unlabelled stretch between.
  BorealRun mixed = SyntheticRun(0, 3, 999, o.nominal_current);
  const BorealRun second = SyntheticRun(1, 3, 998, o.nominal_current);
  const std::size_t n1 = mixed.time.size();
  mixed.sample_label.assign(n1, 0);
  for (std::size_t k = 0; k < second.time.size(); ++k) {
    mixed.time.push_back(mixed.time.back() + 2.0 / 13.0);
    mixed.cur_l.push_back(second.cur_l[k]);
    mixed.cur_r.push_back(second.cur_r[k]);
    mixed.vel_l.push_back(second.vel_l[k]);
    mixed.vel_r.push_back(second.vel_r[k]);
    mixed.sample_label.push_back(k < 10 ? -1 : 1);
  }
  mixed.name = "MIXED/00";
  const auto r = RunBorealEnergyStudy(runs, &mixed, o);
  ASSERT_TRUE(r.mixed.present);
  EXPECT_EQ(r.mixed.samples, mixed.time.size());
  EXPECT_GT(static_cast<double>(r.mixed.correct_memory) / static_cast<double>(r.mixed.labelled), 0.9);

  // The pipeline's memory labels are SurfaceMembershipClassifier::Step on the final models.
  std::vector<SpeedPolynomialModel> models;
  std::vector<double> sigmas;
  for (const auto& c : r.curves) {
    models.push_back(c.model);
    sigmas.push_back(c.sigma);
  }
  auto clf = models::SurfaceMembershipClassifier<SpeedPolynomialModel, 8>::Make(models, sigmas,
                                                                                {.alpha = r.final_config.memory});
  ASSERT_TRUE(clf);
  const auto e = ComputeBorealEnergy(mixed, r.final_config.variable, r.final_config.resistance_ratio, o.nominal_current,
                                     r.final_config.energy_window, o.standstill_speed);
  std::array<double, 8> m{};
  std::size_t compared = 0;
  for (std::size_t k = 0; k < e.ke.size(); ++k) {
    if (!e.moving[k]) {
      EXPECT_EQ(r.mixed.with_memory[k], -1);
      continue;
    }
    EXPECT_EQ(r.mixed.with_memory[k], clf->Step(e.ke[k], e.v[k], std::span<double>(m.data(), 2))) << k;
    ++compared;
  }
  EXPECT_GT(compared, 300U);
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("underfoot_boreal_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  fs::path Write(const std::string& name, const std::string& text) const {
    const fs::path p = path / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
};

std::string ErrorOf(const fs::path& p, const std::vector<std::string>& classes = {"A", "B"}) {
  try {
    ReadBorealRun(p, classes);
  } catch (const DataError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(WheelEnergyBorealtc, BadInputNamesFileAndLine) {
  TempDir d;
  const std::string good = "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.15,1,1,0.1,0.1\n0.30,1,1,0.1,0.1\n";
  const auto ok = ReadBorealRun(d.Write("ok.csv", good), {"A"});
  EXPECT_EQ(ok.time.size(), 3U);
  EXPECT_TRUE(ok.sample_label.empty());

  const auto missing = d.Write("missing.csv", "time,curL,curR,velL\n0.0,1,1,0.1\n0.15,1,1,0.1\n");
  EXPECT_NE(ErrorOf(missing).find(missing.string() + ":1: no column \"velR\""), std::string::npos) << ErrorOf(missing);

  const auto twice = d.Write("twice.csv", "time,curL,curR,velL,curL,velR\n0.0,1,1,0.1,2,0.1\n0.15,1,1,0.1,2,0.1\n");
  EXPECT_NE(
      ErrorOf(twice).find(twice.string() + ":1:21: column 'curL' appears twice in the header (first at column 6)"),
      std::string::npos)
      << ErrorOf(twice);

  const auto nan = d.Write("nan.csv", "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.15,nan,1,0.1,0.1\n");
  EXPECT_NE(ErrorOf(nan).find(nan.string() + ":3: column curL"), std::string::npos) << ErrorOf(nan);

  const auto text = d.Write("text.csv", "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.15,1,1,fast,0.1\n");
  EXPECT_NE(ErrorOf(text).find(text.string() + ":3: column velL: \"fast\" is not a number"), std::string::npos)
      << ErrorOf(text);

  const auto back =
      d.Write("back.csv", "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.15,1,1,0.1,0.1\n0.10,1,1,0.1,0.1\n");
  EXPECT_NE(ErrorOf(back).find(back.string() + ":4: column time: time 0.1 does not increase"), std::string::npos)
      << ErrorOf(back);

  const auto fields = d.Write("fields.csv", "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.15,1,1,0.1\n");
  EXPECT_NE(ErrorOf(fields).find(fields.string() + ":3: 4 fields where the header has 5"), std::string::npos)
      << ErrorOf(fields);

  const auto label = d.Write(
      "label.csv", "time,curL,curR,velL,velR,terrain\n0.0,1,1,0.1,0.1,A\n0.15,1,1,0.1,0.1,\n0.3,1,1,0.1,0.1,MUD\n");
  EXPECT_NE(ErrorOf(label).find(label.string() + ":4: column terrain: \"MUD\""), std::string::npos) << ErrorOf(label);

  const auto labelled = ReadBorealRun(
      d.Write("labelled.csv", "time,curL,curR,velL,velR,terrain\n0.0,1,1,0.1,0.1,B\n0.15,1,1,0.1,0.1,\n"), {"A", "B"});
  EXPECT_EQ(labelled.sample_label, (std::vector<std::int32_t>{1, -1}));

  // A whole dataset: the error of a damaged run surfaces through the study, naming the file.
  fs::create_directories(d.path / "data" / "A");
  fs::create_directories(d.path / "data" / "B");
  d.Write("data/A/pro_00.csv", good);
  d.Write("data/B/pro_00.csv", "time,curL,curR,velL,velR\n0.0,1,1,0.1,0.1\n0.0,1,1,0.1,0.1\n");
  BorealEnergyOptions o;
  o.classes = {"A", "B"};
  try {
    RunBorealEnergyStudy(d.path / "data", o);
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("pro_00.csv:3: column time"), std::string::npos) << e.what();
  }
  try {
    RunBorealEnergyStudy(d.path / "nowhere", o);
    ADD_FAILURE() << "no error";
  } catch (const DataError& e) {
    EXPECT_NE(std::string(e.what()).find("nowhere"), std::string::npos) << e.what();
  }
}

fs::path RealDataDir() {
  if (const char* env = std::getenv("UNDERFOOT_BOREALTC_DIR")) return env;
  return fs::path(UNDERFOOT_FIXTURE_DIR) / ".." / ".." / ".." / "shared" / "data" /
         "borealtc_husky";  // ../shared beside the clone
}

TEST(WheelEnergyBorealtc, RealDataPlausibleAndDeterministic) {
  const fs::path dir = RealDataDir();
  if (!fs::is_directory(dir)) GTEST_SKIP() << dir << " is missing (CI puts ../shared beside the clone)";
  BorealEnergyOptions o;  // a reduced candidate grid keeps the Debug build's test short
  o.resistance_ratios = {0.015};
  o.energy_windows = {1, 7};
  o.degrees = {1, 3};
  o.memory_coefficients = {0.1, 0.03};
  o.full_grid = false;
  const auto a = RunBorealEnergyStudy(dir, o);
  EXPECT_EQ(a.runs, 71U);
  EXPECT_EQ(a.samples, 46663U);
  EXPECT_GT(a.standstill, 0U);
  EXPECT_LT(a.standstill, a.samples / 20);
  // Chance is 20 %, the largest class (ICE) ~32 %, the training folds' majority class 17 % (it is
  // FLOORING in some folds); the energy classifier sits well above these but below the 70 % of the
  // random forest on 38 wheel descriptors.
  EXPECT_GT(a.baseline_accuracy, 0.10);
  EXPECT_LT(a.baseline_accuracy, 0.40);
  EXPECT_NEAR(a.largest_class_share, 0.32, 0.02);
  EXPECT_GT(a.plain.Accuracy(), 0.40);
  EXPECT_LT(a.plain.Accuracy(), 0.65);
  EXPECT_GT(a.with_memory.Accuracy(), a.plain.Accuracy());
  EXPECT_LT(a.with_memory.Accuracy(), 0.80);
  ASSERT_TRUE(a.mixed.present);
  EXPECT_GT(a.mixed.labelled, 2900U);  // 3052 labelled samples, a few standing still
  const auto b = RunBorealEnergyStudy(dir, o);
  auto ja = a.ToJson(), jb = b.ToJson();
  ja.erase("seconds");
  jb.erase("seconds");
  EXPECT_EQ(ja, jb);
}

}  // namespace
}  // namespace underfoot::pipelines
