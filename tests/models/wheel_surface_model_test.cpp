// The wheel-energy surface models (src/models/include/underfoot/models/wheel_surface_model.hpp) against numpy
// (tests/fixtures/wheel_energy.json from tools/make_wheel_energy_fixture.py): harmonic least squares
// (numpy.linalg.lstsq), polynomial (numpy.polyfit / polyval), the DCT route (scipy.fft.dct type 2),
// MAPE and per-direction spreads; exact recovery of noise-free models; the DCT-to-published-formula
// relation; degenerate direction sets refused with the reason.
#include "underfoot/models/wheel_surface_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/fixture.hpp"

namespace underfoot::models {
namespace {

using testing::Sci;

const nlohmann::json& Fixture() { return testing::LoadFixture("wheel_energy.json"); }

std::vector<double> Alpha() { return Fixture().at("surface_samples").at("alpha").get<std::vector<double>>(); }
std::vector<double> Ke() { return Fixture().at("surface_samples").at("ke").get<std::vector<double>>(); }

// Least-squares solutions by QR (ours) and by SVD (numpy) of a well-conditioned 216 x 3 or x 7
// problem agree to cond * eps; the fitted values are O(1), so 1e-12 absolute is ~1e4 ulps of margin.
constexpr double kFitTolerance = 1e-12;

TEST(HarmonicSurfaceModel, EvaluatesThePublishedFormula) {
  const HarmonicSurfaceModel m{.amplitude = {1.2, 0.1, -0.05}};
  const double d = 3.14159265358979323846 / 180.0;
  for (const double a : {0.0, 33.0, 180.0, 359.0}) {
    EXPECT_NEAR(m.Evaluate(a), 1.2 + 0.1 * std::cos(d * (2 * a + 5)) - 0.05 * std::cos(d * (6 * a + 15)), 1e-15);
  }
  EXPECT_NEAR(m.Evaluate(-30.0), m.Evaluate(330.0), 1e-15);  // wrapped to [0, 360)
  EXPECT_NEAR(m.Evaluate(725.0), m.Evaluate(5.0), 1e-12);
}

TEST(HarmonicSurfaceModel, LeastSquaresMatchesNumpyLstsq) {
  const auto alpha = Alpha(), ke = Ke();
  double worst = 0.0;
  for (const auto& h : Fixture().at("harmonic")) {
    const auto b = h.at("basis");
    const HarmonicBasis basis{.order1 = b.at(0).get<double>(),
                              .phase1_degrees = b.at(1).get<double>(),
                              .order2 = b.at(2).get<double>(),
                              .phase2_degrees = b.at(3).get<double>()};
    auto m = FitHarmonicSurfaceModel(alpha, ke, basis);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    for (std::size_t i = 0; i < 3; ++i) {
      const double want = h.at("amplitude").at(i).get<double>();
      worst = std::fmax(worst, std::fabs(m->amplitude[i] - want));
      EXPECT_NEAR(m->amplitude[i], want, kFitTolerance) << i;
    }
    auto mape = MeanAbsolutePercentageError(*m, alpha, ke);
    auto sm = DirectionalResidualStd(*m, alpha, ke);
    auto sd = DirectionalResidualStd(*m, alpha, ke, ResidualSpread::kAboutDirectionMean);
    ASSERT_TRUE(mape.has_value() && sm.has_value() && sd.has_value());
    EXPECT_NEAR(*mape, h.at("mape").get<double>(), 1e-10);  // percent
    EXPECT_NEAR(*sm, h.at("std_about_model").get<double>(), 1e-12);
    EXPECT_NEAR(*sd, h.at("std_about_mean").get<double>(), 1e-12);
  }
  RecordProperty("worst_amplitude_difference", Sci(worst));
}

TEST(HarmonicSurfaceModel, IdentificationFromFourDirections) {
  const auto& f = Fixture().at("harmonic_few_directions");
  const auto alpha = f.at("alpha").get<std::vector<double>>(), ke = f.at("ke").get<std::vector<double>>();
  auto m = FitHarmonicSurfaceModel(alpha, ke);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(m->amplitude[i], f.at("amplitude").at(i).get<double>(), kFitTolerance);
  auto mape = MeanAbsolutePercentageError(*m, alpha, ke);
  ASSERT_TRUE(mape.has_value());
  EXPECT_NEAR(*mape, f.at("mape").get<double>(), 1e-10);
}

TEST(HarmonicSurfaceModel, RecoversANoiseFreeModelFromThreeDirections) {
  const HarmonicSurfaceModel truth{.amplitude = {0.9, -0.2, 0.07}};
  const std::vector<double> alpha = {0.0, 40.0, 100.0};
  std::vector<double> ke;
  for (const double a : alpha) ke.push_back(truth.Evaluate(a));
  auto m = FitHarmonicSurfaceModel(alpha, ke);
  ASSERT_TRUE(m.has_value()) << m.error().message;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(m->amplitude[i], truth.amplitude[i], 1e-13);
  auto mape = MeanAbsolutePercentageError(*m, alpha, ke);
  ASSERT_TRUE(mape.has_value());
  EXPECT_LT(*mape, 1e-11);
}

TEST(HarmonicSurfaceModel, RefusesDegenerateDirectionSets) {
  const auto fit = [](std::vector<double> alpha) {
    const std::vector<double> ke(alpha.size(), 1.0);
    auto m = FitHarmonicSurfaceModel(alpha, ke);
    return m ? std::string() : std::string(m.error().message);
  };
  EXPECT_NE(fit({10.0, 10.0, 50.0, 50.0}).find("at least 3 distinct directions"), std::string::npos);
  EXPECT_NE(fit({10.0, 370.0, 50.0}).find("at least 3 distinct directions"), std::string::npos);  // 370 = 10
  // Four distinct directions, but in pairs 180 deg apart: orders 2 and 6 give equal rows, rank 2.
  EXPECT_NE(fit({20.0, 200.0, 110.0, 290.0}).find("do not separate"), std::string::npos);
  EXPECT_EQ(fit({10.0, 50.0, 130.0}), "");
  const std::vector<double> a = {1.0, 2.0}, k = {1.0};
  auto m = FitHarmonicSurfaceModel(a, k);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(std::string(m.error().message).find("differ in size"), std::string::npos);
}

TEST(PolynomialSurfaceModel, FittedValuesMatchNumpyPolyfit) {
  const auto alpha = Alpha(), ke = Ke();
  double worst = 0.0;
  for (const auto& p : Fixture().at("polynomial")) {
    const auto degree = p.at("degree").get<std::size_t>();
    auto m = FitPolynomialSurfaceModel(alpha, ke, degree);
    ASSERT_TRUE(m.has_value()) << m.error().message;
    // The same least-squares polynomial in another basis (t = alpha/180 - 1 against polyfit's raw
    // alpha with column scaling): compare the fitted values. polyfit's Vandermonde in alpha up to
    // 360^6 is conditioned ~1e8 after its column scaling, which bounds numpy's own error.
    for (std::size_t i = 0; i < alpha.size(); ++i) {
      const double want = p.at("fitted").at(i).get<double>();
      worst = std::fmax(worst, std::fabs(m->Evaluate(alpha[i]) - want));
      EXPECT_NEAR(m->Evaluate(alpha[i]), want, 1e-9) << degree << " " << i;
    }
    auto mape = MeanAbsolutePercentageError(*m, alpha, ke);
    auto sm = DirectionalResidualStd(*m, alpha, ke);
    auto sd = DirectionalResidualStd(*m, alpha, ke, ResidualSpread::kAboutDirectionMean);
    ASSERT_TRUE(mape.has_value() && sm.has_value() && sd.has_value());
    EXPECT_NEAR(*mape, p.at("mape").get<double>(), 1e-7);
    EXPECT_NEAR(*sm, p.at("std_about_model").get<double>(), 1e-9);
    EXPECT_NEAR(*sd, p.at("std_about_mean").get<double>(), 1e-9);
  }
  RecordProperty("worst_fitted_difference", Sci(worst));
}

TEST(PolynomialSurfaceModel, ExactForAPolynomialAndRefusesTooFewDirections) {
  // K = 2 - 0.001 alpha + 3e-6 alpha^2 is a quadratic in t as well: recovered exactly by degree 2.
  std::vector<double> alpha, ke;
  for (const double a : {0.0, 45.0, 90.0, 200.0, 300.0}) {
    alpha.push_back(a);
    ke.push_back(2.0 - 0.001 * a + 3e-6 * a * a);
  }
  auto m = FitPolynomialSurfaceModel(alpha, ke, 2);
  ASSERT_TRUE(m.has_value());
  for (const double a : {10.0, 123.0, 359.0}) EXPECT_NEAR(m->Evaluate(a), 2.0 - 0.001 * a + 3e-6 * a * a, 1e-13);
  auto bad =
      FitPolynomialSurfaceModel(std::span<const double>(alpha).first(3), std::span<const double>(ke).first(3), 3);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.error().message).find("degree + 1 distinct directions"), std::string::npos);
  bad = FitPolynomialSurfaceModel(alpha, ke, kMaxPolynomialDegree + 1);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.error().message).find("degree must be"), std::string::npos);
}

TEST(DctSurfaceModel, MatchesScipyDct) {
  const auto alpha = Alpha(), ke = Ke();
  const auto& d = Fixture().at("dct");
  auto fit = FitDctSurfaceModel(alpha, ke);
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  double worst = 0.0;
  for (std::size_t n = 0; n < kDirectionBins; ++n) {
    EXPECT_NEAR(fit->bin_mean[n], d.at("bin_mean").at(n).get<double>(), 1e-15);
    // y_k sums 72 terms of size ~2.6: scipy's FFT-based DCT and our direct sum differ by ~1e-14.
    const double diff = std::fabs(fit->dct[n] - d.at("dct").at(n).get<double>());
    worst = std::fmax(worst, diff);
    EXPECT_LT(diff, 1e-12) << n;
  }
  EXPECT_EQ(fit->kept[0], d.at("kept").at(0).get<std::size_t>());
  EXPECT_EQ(fit->kept[1], d.at("kept").at(1).get<std::size_t>());
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(fit->model.amplitude[i], d.at("amplitude").at(i).get<double>(), 1e-14);
  EXPECT_EQ(fit->model.basis.order1, d.at("basis").at(0).get<double>());
  EXPECT_EQ(fit->model.basis.phase1_degrees, d.at("basis").at(1).get<double>());
  EXPECT_EQ(fit->model.basis.order2, d.at("basis").at(2).get<double>());
  EXPECT_EQ(fit->model.basis.phase2_degrees, d.at("basis").at(3).get<double>());
  auto mape = MeanAbsolutePercentageError(fit->model, alpha, ke);
  auto sm = DirectionalResidualStd(fit->model, alpha, ke);
  ASSERT_TRUE(mape.has_value() && sm.has_value());
  EXPECT_NEAR(*mape, d.at("mape").get<double>(), 1e-10);
  EXPECT_NEAR(*sm, d.at("std_about_model").get<double>(), 1e-12);
  RecordProperty("worst_dct_difference", Sci(worst));
}

TEST(DctSurfaceModel, ThePublishedFormulaIsTheDctWithCoefficients4And12) {
  // K_e exactly the published model at the 72 bin centres: the DCT-II keeps k = 4 and k = 12, i.e.
  // orders 2 and 6 with phases 5 and 15 deg, and the amplitudes come back. (Sampled at the centres
  // the published cosines are DCT-II basis vectors, so the other 69 coefficients vanish.)
  const HarmonicSurfaceModel truth{.amplitude = {1.4, 0.15, -0.06}};
  std::vector<double> alpha, ke;
  for (std::size_t n = 0; n < kDirectionBins; ++n) {
    alpha.push_back(5.0 * static_cast<double>(n));
    ke.push_back(truth.Evaluate(alpha.back()));
  }
  auto fit = FitDctSurfaceModel(alpha, ke);
  ASSERT_TRUE(fit.has_value());
  EXPECT_EQ(fit->kept[0], 4U);
  EXPECT_EQ(fit->kept[1], 12U);
  EXPECT_EQ(fit->model.basis.order1, 2.0);
  EXPECT_EQ(fit->model.basis.phase1_degrees, 5.0);
  EXPECT_EQ(fit->model.basis.order2, 6.0);
  EXPECT_EQ(fit->model.basis.phase2_degrees, 15.0);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(fit->model.amplitude[i], truth.amplitude[i], 1e-14);
  for (std::size_t k = 1; k < kDirectionBins; ++k)
    if (k != 4 && k != 12) {
      EXPECT_NEAR(fit->dct[k], 0.0, 1e-12) << k;
    }
  // A missing bin is refused.
  alpha.pop_back();
  ke.pop_back();
  auto bad = FitDctSurfaceModel(alpha, ke);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.error().message).find("72 direction bins"), std::string::npos);
}

TEST(SurfaceModelMetrics, ByHandAndErrors) {
  const HarmonicSurfaceModel flat{.amplitude = {1.0, 0.0, 0.0}};
  // Residuals +0.1 and -0.1 in bin 0, +0.2 in bin 18 (90 deg).
  const std::vector<double> alpha = {0.0, 1.0, 90.0}, ke = {1.1, 0.9, 1.2};
  auto mape = MeanAbsolutePercentageError(flat, alpha, ke);
  ASSERT_TRUE(mape.has_value());
  EXPECT_NEAR(*mape, 100.0 / 3.0 * (0.1 / 1.1 + 0.1 / 0.9 + 0.2 / 1.2), 1e-12);
  auto about_model = DirectionalResidualStd(flat, alpha, ke);
  auto about_mean = DirectionalResidualStd(flat, alpha, ke, ResidualSpread::kAboutDirectionMean);
  ASSERT_TRUE(about_model.has_value() && about_mean.has_value());
  EXPECT_NEAR(*about_model, (0.1 + 0.2) / 2.0, 1e-15);  // rms per bin: 0.1 and 0.2
  EXPECT_NEAR(*about_mean, (0.1 + 0.0) / 2.0, 1e-15);   // std per bin: 0.1 and 0
  EXPECT_EQ(DirectionBin(357.6), 0U);
  EXPECT_EQ(DirectionBin(2.4), 0U);
  EXPECT_EQ(DirectionBin(2.6), 1U);
  EXPECT_EQ(DirectionBin(-5.0), 71U);
  const std::vector<double> zero = {1.0, 0.0, 1.0};
  auto bad = MeanAbsolutePercentageError(flat, alpha, zero);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.error().message).find("K_e is 0"), std::string::npos);
  const std::vector<double> nan = {1.0, std::nan(""), 1.0};
  bad = DirectionalResidualStd(flat, alpha, nan);
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(std::string(bad.error().message).find("not finite"), std::string::npos);
}

}  // namespace
}  // namespace underfoot::models
