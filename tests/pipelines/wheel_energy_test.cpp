// The wheel-energy pipeline's shared pieces (pipelines/wheel_energy_core.hpp, wheel_energy.hpp):
// the frame -> K_e front end against hand-computed values, the surface entry fit, the surface
// database file (round trip, tampering), the detector's four features by hand, the AND rule, and
// the detector training set's balance and windows.
#include "underfoot/pipelines/wheel_energy.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "underfoot/core/random.hpp"
#include "underfoot/io/model_file.hpp"

namespace underfoot::pipelines {
namespace {

WheelEnergyFrame Frame(double i0, double i1, double i2, double w0, double w1, double w2, double vx, double vy) {
  WheelEnergyFrame f;
  f.current_a = {i0, i1, i2};
  f.speed_rad_s = {w0, w1, w2};
  f.setpoint_rad_s = {w0, w1, w2};
  f.set_vx_m_s = vx;
  f.set_vy_m_s = vy;
  return f;
}

TEST(WheelEnergyFrontEnd, RawKeIsTheMethodsFormulaByHand) {
  auto c = OmniWheelFrontEndConfig();
  c.use_filter = false;
  c.compensate_viscous_friction = false;
  WheelEnergyFrontEnd fe(c);
  // R = 5.3351, C_e = 0.0501, I_n = 0.17. Motor 0: I = 0.2, w = 5: U = 0.2 * 5.3351 + 0.0501 * 5
  // = 1.06702 + 0.2505 = 1.31752. Motor 1: I = -0.1 (signed current, magnitude used), w = -4:
  // U = -(0.1 * 5.3351) - 0.2004 = -0.73391. Motor 2: I = 0, w = 0: U = 0.
  // K_e = (1.31752 * 0.2 + 0.73391 * 0.1) / ((1.31752 + 0.73391) * 0.17)
  //     = (0.263504 + 0.073391) / (2.05143 * 0.17) = 0.336895 / 0.3487431 = 0.966026...
  const auto s = fe.Step(Frame(0.2, -0.1, 0.0, 5.0, -4.0, 0.0, 0.0, 0.2));
  EXPECT_NEAR(s.ke, 0.336895 / 0.3487431, 1e-6);
  EXPECT_TRUE(s.moving);
  EXPECT_NEAR(s.alpha_deg, 90.0, 1e-12);
  const auto back = fe.Step(Frame(0.2, -0.1, 0.0, 5.0, -4.0, 0.0, -0.1, -0.1));
  EXPECT_NEAR(back.alpha_deg, 225.0, 1e-12);
  const auto rest = fe.Step(Frame(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0));
  EXPECT_FALSE(rest.moving);
  EXPECT_EQ(rest.ke, 0.0);  // sum |U| = 0: defined as 0
}

TEST(WheelEnergyFrontEnd, FrictionCompensationSubtractsTheViscousCurrent) {
  auto c = OmniWheelFrontEndConfig();
  c.use_filter = false;
  c.compensate_viscous_friction = true;
  WheelEnergyFrontEnd fe(c);
  // b / k_t = 1e-3 / 0.0501: at w = 5 the viscous current is 0.0998004 A, so motor 0 carries
  // I' = 0.2 - 0.0998004 = 0.1001996 A: U = 0.1001996 * 5.3351 + 0.2505 = 0.7850749,
  // K_e = 0.7850749 * 0.1001996 / (0.7850749 * 0.17) = I' / I_n (one motor: K_e is its current).
  const auto s = fe.Step(Frame(0.2, 0.0, 0.0, 5.0, 0.0, 0.0, 0.2, 0.0));
  EXPECT_NEAR(s.ke, (0.2 - 1e-3 * 5.0 / 0.0501) / 0.17, 1e-12);
}

TEST(WheelEnergyFrontEnd, FilteredIsTheKalmanFilterPerMotor) {
  const auto c = OmniWheelFrontEndConfig();
  WheelEnergyFrontEnd fe(c);
  auto filter = core::MotorKalmanFilter<double>::Make(c.kalman);
  ASSERT_TRUE(filter);
  std::array<core::MotorKalmanState<double>, 3> st{};
  core::SplitMix64 rng(3);
  for (int n = 0; n < 50; ++n) {
    WheelEnergyFrame f = Frame(0.2 + 0.01 * rng.Uniform(), 0.15, -0.1, 5.0 + rng.Uniform(), 4.0, -3.0, 0.1, 0.1);
    if (n >= 25) f.setpoint_rad_s = {6.0, 4.0, -3.0};  // a set-point change resets motor 0
    const auto s = fe.Step(f);
    std::array<double, 3> i{}, w{};
    for (std::size_t m = 0; m < 3; ++m) {
      const auto e = filter->Step(st[m], f.current_a[m], f.speed_rad_s[m], f.setpoint_rad_s[m]);
      i[m] = e.current - c.kalman.motor.viscous_friction * e.speed / c.kalman.motor.TorqueConstant();
      w[m] = e.speed;
    }
    const auto t = features::SampleTerms(std::span<const double>(i), std::span<const double>(w), c.energy);
    ASSERT_DOUBLE_EQ(s.ke, t.weighted_current / (t.abs_voltage * c.energy.nominal_current)) << "frame " << n;
  }
}

TEST(WheelEnergyFrontEnd, RefusesNonFiniteFramesNamingTheMotor) {
  WheelEnergyFrontEnd fe(OmniWheelFrontEndConfig());
  try {
    fe.Step(Frame(0.1, std::nan(""), 0.0, 1.0, 1.0, 1.0, 0.1, 0.0));
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("motor 1"), std::string::npos) << e.what();
  }
  EXPECT_THROW(fe.Step(Frame(0.1, 0.1, 0.1, 1.0, 1.0, 1.0, INFINITY, 0.0)), std::invalid_argument);
  auto bad = OmniWheelFrontEndConfig();
  bad.kalman.motor.resistance = -1.0;
  EXPECT_THROW(WheelEnergyFrontEnd{bad}, std::invalid_argument);
}

TEST(WheelEnergyFrontEnd, ConfigJsonRoundTripAndErrors) {
  auto c = OmniWheelFrontEndConfig();
  c.kalman.initial_covariance = std::array<double, 9>{1e-4, 0, 0, 0, 0.25, 0, 0, 0, 1e-6};
  const auto back = FrontEndConfigFromJson(ToJson(c));
  EXPECT_EQ(ToJson(back).dump(), ToJson(c).dump());
  auto j = ToJson(c);
  j["kalman"]["motor"]["inductance"] = -1.0;
  EXPECT_THROW(FrontEndConfigFromJson(j), std::invalid_argument);
  j = ToJson(c);
  j["kalman"]["process_noise"].erase(0);
  try {
    FrontEndConfigFromJson(j);
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("kalman.process_noise"), std::string::npos) << e.what();
  }
}

// K_e samples of a known harmonic model in every direction, with a deterministic +-0.05 ripple.
void Samples(const models::HarmonicSurfaceModel& m, std::vector<double>& alpha, std::vector<double>& ke,
             int per_direction = 4) {
  alpha.clear();
  ke.clear();
  for (int d = 0; d < 72; ++d)
    for (int k = 0; k < per_direction; ++k) {
      alpha.push_back(5.0 * d);
      ke.push_back(m.Evaluate(5.0 * d) + (k % 2 == 0 ? 0.05 : -0.05));
    }
}

TEST(SurfaceEntry, FitRecoversTheModelAndItsSpread) {
  models::HarmonicSurfaceModel truth;
  truth.amplitude = {2.0, 0.1, -0.08};
  std::vector<double> a, k;
  Samples(truth, a, k);
  const auto e = FitSurfaceEntry("gray", a, k);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(e.model.amplitude[i], truth.amplitude[i], 1e-12);
  EXPECT_NEAR(e.sigma, 0.05, 1e-12);  // the residual is exactly +-0.05 in every direction
  EXPECT_EQ(e.samples, a.size());
  EXPECT_TRUE(e.directions_deg.empty());
  const std::vector<double> ia = {0, 0, 40, 40, 95, 95, 130, 130}, ik = {2, 2.1, 2.2, 2.3, 1.9, 2.0, 2.4, 2.5};
  const auto id = FitSurfaceEntry("new", ia, ik, {}, "identified");
  EXPECT_EQ(id.directions_deg, (std::vector<double>{0, 40, 95, 130}));
  const std::vector<double> two = {0, 0, 90, 90};
  try {
    FitSurfaceEntry("short", two, std::vector<double>{1, 1, 2, 2});
    FAIL() << "no error";
  } catch (const std::invalid_argument& err) {
    EXPECT_NE(std::string(err.what()).find("surface 'short'"), std::string::npos) << err.what();
  }
}

SurfaceDatabase TwoSurfaces() {
  SurfaceDatabase db;
  SurfaceEntry a;
  a.name = "light";
  a.model.amplitude = {2.0, 0.0, 0.0};
  a.sigma = 0.2;
  a.samples = 100;
  SurfaceEntry b = a;
  b.name = "heavy";
  b.model.amplitude = {4.0, 0.1, 0.0};
  b.sigma = 0.4;
  b.source = "identified";
  b.directions_deg = {0, 40, 80};
  db.surfaces = {a, b};
  return db;
}

TEST(SurfaceDatabase, FileRoundTripUpsertAndTampering) {
  const auto dir = std::filesystem::temp_directory_path() / "underfoot_surface_db_test";
  std::filesystem::create_directories(dir);
  const auto path = dir / "db.model";
  auto db = TwoSurfaces();
  SaveSurfaceDatabase(path, db);
  EXPECT_EQ(LoadSurfaceDatabase(path), db);
  EXPECT_EQ(db.Find("heavy"), 1);
  EXPECT_EQ(db.Find("none"), -1);
  auto e = db.surfaces[0];
  e.sigma = 0.3;
  db.Upsert(e);
  EXPECT_EQ(db.surfaces.size(), 2u);
  EXPECT_EQ(db.surfaces[0].sigma, 0.3);
  e.name = "third";
  db.Upsert(e);
  EXPECT_EQ(db.Names(), (std::vector<std::string>{"light", "heavy", "third"}));

  const auto expect_error = [](nlohmann::json j, const std::string& part) {
    try {
      SurfaceDatabaseFromJson(j, "db.model");
      ADD_FAILURE() << "no error for " << part;
    } catch (const io::ModelFileError& err) {
      EXPECT_NE(std::string(err.what()).find(part), std::string::npos) << err.what();
    }
  };
  auto j = ToJson(TwoSurfaces());
  j["surfaces"][1]["sigma"] = -1.0;
  expect_error(j, "surfaces[1]: field 'sigma'");
  j = ToJson(TwoSurfaces());
  j["surfaces"][1]["name"] = "light";
  expect_error(j, "appears twice");
  j = ToJson(TwoSurfaces());
  j["surfaces"][0]["amplitude"] = {1.0, 2.0};
  expect_error(j, "surfaces[0]: field 'amplitude'");
  j = ToJson(TwoSurfaces());
  j["surfaces"][0]["source"] = "guessed";
  expect_error(j, "field 'source'");

  // A truncated file is refused by the envelope.
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string image = ss.str();
  std::ofstream(dir / "cut.model", std::ios::binary) << image.substr(0, image.size() - 7);
  EXPECT_THROW(LoadSurfaceDatabase(dir / "cut.model"), io::ModelFileError);
  std::filesystem::remove_all(dir);
}

TEST(DetectorFeatures, HandComputed) {
  SurfaceEntry s;
  s.model.amplitude = {2.0, 0.0, 0.0};  // f = 2 everywhere
  s.sigma = 0.5;
  // Deviations +0.5 and +1.0: mean 0.75 = 0.375 A0, in stds 1.5; sigma 0.5 = 0.25 A0; directions
  // 0 and 90: circular mean 45.
  const std::vector<double> alpha = {0.0, 90.0}, ke = {2.5, 3.0};
  const auto f = DetectorFeatures(alpha, ke, s);
  EXPECT_NEAR(f[0], 0.375, 1e-12);
  EXPECT_NEAR(f[1], 45.0, 1e-12);
  EXPECT_EQ(f[2], 0.25);
  EXPECT_NEAR(f[3], 1.5, 1e-12);
  // Below the model: the magnitude. Directions 350 and 10 average to 0, not 180.
  const auto g = DetectorFeatures(std::vector<double>{350.0, 10.0}, std::vector<double>{1.0, 1.5}, s);
  EXPECT_NEAR(g[0], 0.375, 1e-12);
  EXPECT_NEAR(std::fmod(g[1] + 180.0, 360.0) - 180.0, 0.0, 1e-9);
  EXPECT_THROW(DetectorFeatures(std::vector<double>{}, std::vector<double>{}, s), std::invalid_argument);
  EXPECT_EQ(DetectorFeatureNames().size(), kDetectorFeatureCount);
}

TEST(DetectUnknown, UnknownOnlyWhenDifferentFromEveryKnownModel) {
  // A detector that learned "different" = more than 3 stds off: windows of the two surfaces
  // (deviation in stds 0..2: same) and of others (4..10: different).
  std::vector<double> X;
  std::vector<std::int32_t> y;
  core::SplitMix64 rng(5);
  for (int i = 0; i < 400; ++i) {
    const bool diff = i % 2 == 1;
    const double z = diff ? 4.0 + 6.0 * rng.Uniform() : 2.0 * rng.Uniform();
    const double sigma = i % 4 < 2 ? 0.2 : 0.4;
    const double level = i % 4 < 2 ? 2.0 : 4.0;  // A0 of the two surfaces below
    X.insert(X.end(), {z * sigma / level, 360.0 * rng.Uniform(), sigma / level, z});
    y.push_back(diff ? kDetectorDifferent : 0);
  }
  models::train::GaussianNbClassifier det;
  det.Fit(X, y.size(), kDetectorFeatureCount, y, 2);
  const auto db = TwoSurfaces();
  const std::vector<double> alpha(60, 30.0);
  const auto window = [](double v) { return std::vector<double>(60, v); };
  // On "light" (f = 2): known (same as light, different from heavy).
  const auto on_light = DetectUnknown(det, alpha, window(2.05), db);
  EXPECT_FALSE(on_light.unknown);
  ASSERT_EQ(on_light.p_different.size(), 2u);
  EXPECT_LT(on_light.p_different[0], 0.5);
  EXPECT_GT(on_light.p_different[1], 0.5);
  // K_e 3.3: 6.5 stds from light, but |3.3 - 4.042| / 0.4 = 1.9 stds from heavy (f = 4 + 0.1 cos 65 deg): known.
  EXPECT_FALSE(DetectUnknown(det, alpha, window(3.3), db).unknown);
  // Far above both (K_e 7: light z = 25, heavy z ~ 7.6): unknown.
  const auto far = DetectUnknown(det, alpha, window(7.0), db);
  EXPECT_TRUE(far.unknown);
  EXPECT_GT(far.p_different[0], 0.5);
  EXPECT_GT(far.p_different[1], 0.5);
  EXPECT_THROW(DetectUnknown(det, alpha, window(2.0), SurfaceDatabase{}), std::invalid_argument);
}

std::vector<EnergyLeg> Legs(int surface, double level, std::size_t directions, std::size_t samples) {
  std::vector<EnergyLeg> legs;
  for (std::size_t d = 0; d < directions; ++d) {
    EnergyLeg l;
    l.surface = surface;
    l.direction_deg = 5.0 * static_cast<double>(d);
    l.speed_m_s = 0.2;
    for (std::size_t k = 0; k < samples; ++k) {
      l.alpha.push_back(l.direction_deg);
      l.ke.push_back(level + 0.001 * static_cast<double>(k) + 0.1 * static_cast<double>(d));
    }
    legs.push_back(l);
  }
  return legs;
}

TEST(DetectorDataset, WindowsSpanDistinctDirectionsAndTheSetIsBalanced) {
  const auto legs = Legs(0, 2.0, 12, 70);
  core::SplitMix64 rng(9);
  std::vector<double> a, k;
  SampleWindow(legs, 60, 7, rng, a, k);
  ASSERT_EQ(a.size(), 60u);
  std::set<double> dirs(a.begin(), a.end());
  EXPECT_EQ(dirs.size(), 7u);
  // Each direction's samples are one contiguous stretch of its leg (consecutive k steps of 0.001).
  for (std::size_t i = 1; i < a.size(); ++i) {
    if (a[i] == a[i - 1]) {
      EXPECT_NEAR(k[i] - k[i - 1], 0.001, 1e-12);
    }
  }
  EXPECT_THROW(SampleWindow(legs, 60, 13, rng, a, k), std::invalid_argument);                // 12 directions only
  EXPECT_THROW(SampleWindow(Legs(0, 2.0, 3, 10), 60, 1, rng, a, k), std::invalid_argument);  // legs too short

  std::vector<std::vector<EnergyLeg>> by_surface = {Legs(0, 2.0, 20, 70), Legs(1, 4.0, 20, 70), Legs(2, 1.2, 20, 70)};
  SurfaceDatabase db;
  std::vector<double> pa, pk;
  for (int s = 0; s < 3; ++s) {
    PoolLegs(by_surface[static_cast<std::size_t>(s)], pa, pk);
    db.surfaces.push_back(FitSurfaceEntry("s" + std::to_string(s), pa, pk));
  }
  DetectorWindowConfig wo;
  wo.windows_per_class = 50;
  const std::vector<int> surfaces = {0, 1, 2};
  const auto d = BuildDetectorDataset(by_surface, db, surfaces, wo);
  ASSERT_EQ(d.rows(), 3u * 2u * 50u);
  ASSERT_EQ(d.X.size(), d.rows() * kDetectorFeatureCount);
  std::size_t ones = 0;
  for (std::size_t i = 0; i < d.rows(); ++i) {
    EXPECT_EQ(d.y[i] == kDetectorDifferent, d.model_surface[i] != d.data_surface[i]) << i;
    EXPECT_GE(d.directions[i], 1);
    EXPECT_LE(d.directions[i], 10);
    ones += d.y[i] == kDetectorDifferent ? 1 : 0;
  }
  EXPECT_EQ(ones, d.rows() / 2);
  // Same seed, same set.
  EXPECT_EQ(BuildDetectorDataset(by_surface, db, surfaces, wo).X, d.X);
}

}  // namespace
}  // namespace underfoot::pipelines
