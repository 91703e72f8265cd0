// Temporal smoothing against hand-computed values.
#include "underfoot/models/temporal_smoothing.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>

namespace underfoot::models {
namespace {

TEST(EmaSmoother, FollowsTheRecursion) {
  auto s = *EmaSmoother<4>::Make(2, {.alpha = 0.25});
  std::array<double, 2> out{};
  s.Step(std::array<double, 2>{1.0, 0.0}, out);
  EXPECT_DOUBLE_EQ(out[0], 1.0);  // s_0 = p_0
  s.Step(std::array<double, 2>{0.0, 1.0}, out);
  EXPECT_DOUBLE_EQ(out[0], 0.75);
  EXPECT_DOUBLE_EQ(out[1], 0.25);
  s.Step(std::array<double, 2>{0.0, 1.0}, out);
  EXPECT_DOUBLE_EQ(out[0], 0.5625);
  s.Reset();
  s.Step(std::array<double, 2>{0.2, 0.8}, out);
  EXPECT_DOUBLE_EQ(out[0], 0.2);
  EXPECT_FALSE(EmaSmoother<4>::Make(2, {.alpha = 0.0}).has_value());
  EXPECT_FALSE(EmaSmoother<4>::Make(5, {.alpha = 0.5}).has_value());
}

TEST(HmmForwardFilter, MatchesAHandComputedStep) {
  const std::array<double, 2> prior = {0.75, 0.25};
  auto f = *HmmForwardFilter<4>::Make(prior, {.switch_probability = 0.1});
  std::array<double, 2> out{};
  // Step 1 from b_{-1} = prior:
  // predicted_0 = 0.9 * 0.75 + 0.1 * 0.25 = 0.7, predicted_1 = 0.9 * 0.25 + 0.1 * 0.75 = 0.3.
  // e = p + 1e-3 = (0.201, 0.801); b = (0.1407, 0.2403) / 0.381.
  f.Step(std::array<double, 2>{0.2, 0.8}, out);
  EXPECT_NEAR(out[0], 0.1407 / 0.381, 1e-12);
  EXPECT_NEAR(out[1], 0.2403 / 0.381, 1e-12);
  // Step 2: predicted_0 = 0.9 b0 + 0.1 b1, e = (0.901, 0.101).
  const double b0 = 0.1407 / 0.381, b1 = 0.2403 / 0.381;
  const double u0 = (0.9 * b0 + 0.1 * b1) * 0.901, u1 = (0.9 * b1 + 0.1 * b0) * 0.101;
  f.Step(std::array<double, 2>{0.9, 0.1}, out);
  EXPECT_NEAR(out[0], u0 / (u0 + u1), 1e-12);
  EXPECT_NEAR(out[0] + out[1], 1.0, 1e-15);
}

TEST(HmmForwardFilter, HoldsThroughAGlitchAndSwitchesOnEvidence) {
  const std::array<double, 3> prior = {1.0 / 3, 1.0 / 3, 1.0 / 3};
  auto f = *HmmForwardFilter<4>::Make(prior, {.switch_probability = 0.01});
  std::array<double, 3> out{};
  for (int i = 0; i < 20; ++i) f.Step(std::array<double, 3>{0.8, 0.1, 0.1}, out);
  f.Step(std::array<double, 3>{0.1, 0.8, 0.1}, out);  // one contrary window
  EXPECT_GT(out[0], out[1]);
  int steps = 0;
  while (out[1] <= out[0] && steps < 50) {
    f.Step(std::array<double, 3>{0.1, 0.8, 0.1}, out);
    ++steps;
  }
  EXPECT_GE(steps, 1);
  EXPECT_LT(steps, 10);  // sustained evidence wins within a few windows
  EXPECT_FALSE(HmmForwardFilter<4>::Make(std::array<double, 2>{0.5, 0.0}, {.switch_probability = 0.1}).has_value());
  EXPECT_FALSE(HmmForwardFilter<4>::Make(std::array<double, 2>{0.5, 0.5}, {.switch_probability = 1.0}).has_value());
}

// Memory function of the impact pad: s_{k+1,i} = f1(s_{k,i}) + f2(p_{k+1,i}), normalised.
TEST(MemoryFunction, ExponentialFormMatchesTheHandComputedSteps) {
  auto m = MemoryFunction<4>::Make(2, {MemoryForm::kExponential, 3.0, 8.0});
  ASSERT_TRUE(m.has_value());
  std::array<double, 2> s{};
  m->Step(std::array<double, 2>{0.9, 0.1}, s);  // s_0 = p_0
  EXPECT_DOUBLE_EQ(s[0], 0.9);
  m->Step(std::array<double, 2>{0.2, 0.8}, s);
  const double a = std::exp(3 * 0.9) + std::exp(8 * 0.2), b = std::exp(3 * 0.1) + std::exp(8 * 0.8);
  EXPECT_NEAR(s[0], a / (a + b), 1e-15);
  EXPECT_NEAR(s[1], b / (a + b), 1e-15);
  EXPECT_NEAR(s[0] + s[1], 1.0, 1e-15);
  m->Reset();
  m->Step(std::array<double, 2>{0.3, 0.7}, s);
  EXPECT_DOUBLE_EQ(s[1], 0.7);
}

TEST(MemoryFunction, LinearAndPolynomialForms) {
  auto lin = MemoryFunction<4>::Make(2, {MemoryForm::kLinear, 1.0, 1.0});
  auto poly = MemoryFunction<4>::Make(2, {MemoryForm::kPolynomial, 2.0, 3.0});
  ASSERT_TRUE(lin.has_value() && poly.has_value());
  std::array<double, 2> s{}, t{};
  lin->Step(std::array<double, 2>{1.0, 0.0}, s);
  lin->Step(std::array<double, 2>{0.0, 1.0}, s);  // (s + p) / 2: an even blend
  EXPECT_DOUBLE_EQ(s[0], 0.5);
  poly->Step(std::array<double, 2>{0.6, 0.4}, t);
  poly->Step(std::array<double, 2>{0.5, 0.5}, t);
  const double a = 0.36 + 0.125, b = 0.16 + 0.125;
  EXPECT_NEAR(t[0], a / (a + b), 1e-15);
  EXPECT_FALSE(MemoryFunction<4>::Make(5, {}).has_value());
  EXPECT_FALSE(MemoryFunction<4>::Make(2, {MemoryForm::kExponential, 0.0, 8.0}).has_value());
  // A form that is none of the three (an integer cast into the enum) is refused, not run as "return s".
  const auto bad = MemoryFunction<4>::Make(2, {static_cast<MemoryForm>(7), 1.0, 1.0});
  ASSERT_FALSE(bad.has_value());
  EXPECT_STREQ(bad.error().message, "memory function form must be linear, polynomial or exponential");
}

}  // namespace
}  // namespace underfoot::models
