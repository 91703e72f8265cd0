// The wheel-energy membership classifier (src/models/include/underfoot/models/surface_membership.hpp): a run
// against numpy/scipy.stats.norm.pdf (tests/fixtures/wheel_energy.json), normalisation, the 1e-3
// floor, the memory, argmax, errors.
#include "underfoot/models/surface_membership.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/fixture.hpp"
#include "underfoot/models/wheel_surface_model.hpp"

namespace underfoot::models {
namespace {

using testing::Sci;

const nlohmann::json& Fixture() { return testing::LoadFixture("wheel_energy.json"); }

using Classifier = SurfaceMembershipClassifier<HarmonicSurfaceModel, 8>;

TEST(SurfaceMembership, MatchesNumpy) {
  const auto& f = Fixture().at("membership");
  std::vector<HarmonicSurfaceModel> models;
  for (const auto& m : f.at("models"))
    models.push_back({.amplitude = {m.at(0).get<double>(), m.at(1).get<double>(), m.at(2).get<double>()}});
  const auto sigmas = f.at("sigmas").get<std::vector<double>>();
  auto c = Classifier::Make(models, sigmas, {.alpha = f.at("memory_coefficient").get<double>()});
  ASSERT_TRUE(c.has_value()) << c.error().message;
  std::array<double, 3> p{}, mem{};
  double worst = 0.0;
  for (const auto& s : f.at("steps")) {
    const double alpha = s.at("alpha").get<double>(), ke = s.at("ke").get<double>();
    c->Membership(ke, alpha, p);
    const auto label = c->Step(ke, alpha, mem);
    for (std::size_t j = 0; j < 3; ++j) {
      // Probabilities in [0, 1] from exp of O(10) arguments: 1e-13 absolute.
      worst = std::fmax(worst, std::fmax(std::fabs(p[j] - s.at("p").at(j).get<double>()),
                                         std::fabs(mem[j] - s.at("memory").at(j).get<double>())));
      EXPECT_NEAR(p[j], s.at("p").at(j).get<double>(), 1e-13);
      EXPECT_NEAR(mem[j], s.at("memory").at(j).get<double>(), 1e-13);
    }
    EXPECT_EQ(label, s.at("label").get<int>());
  }
  RecordProperty("worst_abs_difference", Sci(worst));
}

TEST(SurfaceMembership, NormalisedWithTheFloor) {
  const std::array<HarmonicSurfaceModel, 2> models = {HarmonicSurfaceModel{.amplitude = {1.0, 0.0, 0.0}},
                                                      HarmonicSurfaceModel{.amplitude = {2.0, 0.0, 0.0}}};
  const std::array<double, 2> sigmas = {0.1, 0.2};
  auto c = SurfaceMembershipClassifier<HarmonicSurfaceModel, 4>::Make(models, sigmas, {.alpha = 1.0});
  ASSERT_TRUE(c.has_value());
  std::array<double, 2> p{};
  // K_e on model 0: pdf_0 = 1 / (0.1 sqrt(2 pi)), pdf_1 = N(-1; 0, 0.2) = e^{-12.5} / (0.2 sqrt(2 pi)).
  EXPECT_EQ(c->Membership(1.0, 0.0, p), 0);
  const double k = 1.0 / std::sqrt(2.0 * 3.14159265358979323846);
  const double p0 = k / 0.1 + 1e-3, p1 = k / 0.2 * std::exp(-12.5) + 1e-3;
  EXPECT_NEAR(p[0], p0 / (p0 + p1), 1e-15);
  EXPECT_NEAR(p[1], p1 / (p0 + p1), 1e-15);
  EXPECT_NEAR(p[0] + p[1], 1.0, 1e-15);
  // Far from both: the pdfs underflow to 0 and the floor makes p uniform.
  c->Membership(1e3, 0.0, p);
  EXPECT_EQ(p[0], 0.5);
  EXPECT_EQ(p[1], 0.5);
}

TEST(SurfaceMembership, MemoryDelaysTheSwitch) {
  const std::array<HarmonicSurfaceModel, 2> models = {HarmonicSurfaceModel{.amplitude = {1.0, 0.0, 0.0}},
                                                      HarmonicSurfaceModel{.amplitude = {2.0, 0.0, 0.0}}};
  const std::array<double, 2> sigmas = {0.1, 0.1};
  auto c = SurfaceMembershipClassifier<HarmonicSurfaceModel, 4>::Make(models, sigmas, {.alpha = 0.2});
  ASSERT_TRUE(c.has_value());
  std::array<double, 2> m{};
  for (int i = 0; i < 10; ++i) EXPECT_EQ(c->Step(1.0, 0.0, m), 0);
  EXPECT_EQ(c->Step(2.0, 0.0, m), 0);  // one sample of surface 1: memory 0.8 * ~1 + 0.2 * ~0
  EXPECT_NEAR(m[0] + m[1], 1.0, 1e-15);
  int steps = 1;
  while (c->Step(2.0, 0.0, m) == 0) ++steps;
  EXPECT_EQ(steps, 3);  // 0.8^k < 0.5 first at k = 4 samples
  c->Reset();
  EXPECT_EQ(c->Step(1.0, 0.0, m), 0);  // a reset memory starts from this sample
  EXPECT_GT(m[0], 0.99);
}

TEST(SurfaceMembership, ErrorsNameTheProblem) {
  const std::array<HarmonicSurfaceModel, 2> models{};
  const auto message = [&](std::span<const HarmonicSurfaceModel> ms, std::span<const double> s, double a) {
    auto c = SurfaceMembershipClassifier<HarmonicSurfaceModel, 2>::Make(ms, s, {.alpha = a});
    return c ? std::string() : std::string(c.error().message);
  };
  const std::array<double, 2> ok = {0.1, 0.1}, bad = {0.1, 0.0};
  const std::array<double, 1> one = {0.1};
  EXPECT_NE(message({}, {}, 0.5).find("number of surfaces"), std::string::npos);
  EXPECT_NE(message(models, one, 0.5).find("one value per surface"), std::string::npos);
  EXPECT_NE(message(models, bad, 0.5).find("sigma must be > 0"), std::string::npos);
  EXPECT_NE(message(models, ok, 0.0).find("memory_coefficient"), std::string::npos);
  EXPECT_NE(message(models, ok, 1.5).find("memory_coefficient"), std::string::npos);
  EXPECT_EQ(message(models, ok, 1.0), "");
}

}  // namespace
}  // namespace underfoot::models
