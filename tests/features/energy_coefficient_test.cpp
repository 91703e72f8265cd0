// The energy coefficient (src/features/include/underfoot/features/energy_coefficient.hpp): K_e against numpy
// (tests/fixtures/wheel_energy.json from tools/make_wheel_energy_fixture.py) over all samples, the
// last window and every prefix; by hand for constant current and speed; streaming == batch
// (bit for bit since reset, within ulps over a window, no drift over 10^6 samples); the direction
// of motion; errors naming the field.
#include "underfoot/features/energy_coefficient.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/fixture.hpp"
#include "underfoot/core/random.hpp"

namespace underfoot::features {
namespace {

using testing::Sci;

const nlohmann::json& Fixture() { return testing::LoadFixture("wheel_energy.json"); }

TEST(EnergyCoefficient, MotorVoltageAndDirection) {
  EXPECT_DOUBLE_EQ(MotorVoltage(0.2, 10.0, 5.0, 0.05), 0.2 * 5.0 + 0.5);
  EXPECT_DOUBLE_EQ(MotorVoltage(0.2, -10.0, 5.0, 0.05), -1.0 - 0.5);
  EXPECT_EQ(MotorVoltage(0.2, 0.0, 5.0, 0.05), 0.0);  // sign(0) = 0
  EXPECT_DOUBLE_EQ(MotionDirectionDegrees(1.0, 0.0), 0.0);
  EXPECT_DOUBLE_EQ(MotionDirectionDegrees(0.0, 1.0), 90.0);
  EXPECT_DOUBLE_EQ(MotionDirectionDegrees(-1.0, 0.0), 180.0);
  EXPECT_DOUBLE_EQ(MotionDirectionDegrees(0.0, -2.0), 270.0);
  EXPECT_DOUBLE_EQ(MotionDirectionDegrees(1.0, -1.0), 315.0);
  EXPECT_EQ(MotionDirectionDegrees(0.0, 0.0), 0.0);
}

TEST(EnergyCoefficient, ConstantCurrentAndSpeedByHand) {
  // Every motor at I = 0.2 A, w = 10 rad/s: U = 0.2 * 5.3351 + 0.0501 * 10 = 1.56802 V, and
  // K_e = n |U| I / (n |U| I_n) = I / I_n = 0.2 / 0.17, whatever the window.
  const std::vector<double> current(3 * 12, 0.2), speed(3 * 12, 10.0);
  for (const std::size_t window : {0, 5}) {
    const EnergyCoefficientConfig c{.window_length = static_cast<std::uint32_t>(window)};
    auto k = EnergyCoefficient<double>(current, speed, c);
    ASSERT_TRUE(k.has_value());
    EXPECT_NEAR(*k, 0.2 / 0.17, 1e-15);
  }
  // Two motors at different currents, same speed sign: K_e = (U1 I1 + U2 I2) / ((U1 + U2) I_n).
  const double u1 = 0.1 * 5.3351 + 0.0501 * 20.0, u2 = 0.3 * 5.3351 + 0.0501 * 20.0;
  const std::vector<double> i2 = {0.1, 0.3}, w2 = {20.0, 20.0};
  auto k = EnergyCoefficient<double>(i2, w2, {.num_motors = 2});
  ASSERT_TRUE(k.has_value());
  EXPECT_NEAR(*k, (u1 * 0.1 + u2 * 0.3) / ((u1 + u2) * 0.17), 1e-15);
  // Motors at rest without current: sum |U| = 0, K_e defined as 0.
  const std::vector<double> zero(3, 0.0);
  k = EnergyCoefficient<double>(zero, zero, {});
  ASSERT_TRUE(k.has_value());
  EXPECT_EQ(*k, 0.0);
}

TEST(EnergyCoefficient, MatchesNumpy) {
  const auto& e = Fixture().at("energy");
  const auto cur = e.at("currents").get<std::vector<double>>();
  const auto spd = e.at("speeds").get<std::vector<double>>();
  const std::size_t m = e.at("num_motors").get<std::size_t>();
  const std::size_t w = e.at("window").get<std::size_t>();
  auto all = EnergyCoefficient<double>(cur, spd, {.num_motors = static_cast<std::uint32_t>(m)});
  auto last = EnergyCoefficient<double>(
      cur, spd, {.num_motors = static_cast<std::uint32_t>(m), .window_length = static_cast<std::uint32_t>(w)});
  ASSERT_TRUE(all.has_value() && last.has_value());
  // numpy sums pairwise, we sum compensated: both within a few ulps of the exact sums.
  EXPECT_NEAR(*all, e.at("ke_all").get<double>(), 1e-14);
  EXPECT_NEAR(*last, e.at("ke_last_window").get<double>(), 1e-14);
  auto since_reset = EnergyCoefficientStream<double, 3, 64>::Make({.num_motors = static_cast<std::uint32_t>(m)});
  auto windowed = EnergyCoefficientStream<double, 3, 64>::Make(
      {.num_motors = static_cast<std::uint32_t>(m), .window_length = static_cast<std::uint32_t>(w)});
  ASSERT_TRUE(since_reset.has_value() && windowed.has_value());
  double worst = 0.0;
  const std::span<const double> cs(cur), ss(spd);
  for (std::size_t k = 0; k < cur.size() / m; ++k) {
    const double a = since_reset->Step(cs.subspan(k * m, m), ss.subspan(k * m, m));
    const double b = windowed->Step(cs.subspan(k * m, m), ss.subspan(k * m, m));
    const double wa = e.at("ke_prefix").at(k).get<double>();
    const double wb = e.at("ke_window_prefix").at(k).get<double>();
    worst = std::fmax(worst, std::fmax(std::fabs(a - wa), std::fabs(b - wb)));
    EXPECT_NEAR(a, wa, 1e-14) << k;
    EXPECT_NEAR(b, wb, 1e-14) << k;
  }
  EXPECT_EQ(windowed->count(), w);
  RecordProperty("worst_abs_difference", Sci(worst));
}

TEST(EnergyCoefficient, StreamingEqualsBatch) {
  core::SplitMix64 rng(77);
  const std::size_t m = 3, n = 400;
  std::vector<double> cur(m * n), spd(m * n);
  for (std::size_t i = 0; i < m * n; ++i) {
    cur[i] = 0.17 + 0.1 * (2.0 * rng.Uniform() - 1.0);
    spd[i] = 30.0 * (2.0 * rng.Uniform() - 1.0);
  }
  const std::span<const double> cs(cur), ss(spd);
  for (const std::size_t window : {0, 1, 7, 50}) {
    auto s = EnergyCoefficientStream<double, 3, 64>::Make({.window_length = static_cast<std::uint32_t>(window)});
    ASSERT_TRUE(s.has_value());
    for (std::size_t k = 0; k < n; ++k) {
      const double streamed = s->Step(cs.subspan(k * m, m), ss.subspan(k * m, m));
      auto batch = EnergyCoefficient<double>(cs.first((k + 1) * m), ss.first((k + 1) * m),
                                             {.window_length = static_cast<std::uint32_t>(window)});
      ASSERT_TRUE(batch.has_value());
      if (window == 0) {
        EXPECT_EQ(streamed, *batch) << k;  // the same compensated sums of the same terms
      } else {
        EXPECT_NEAR(streamed, *batch, 1e-13 * std::fabs(*batch)) << window << " " << k;
      }
    }
  }
}

TEST(EnergyCoefficient, NoDriftOverAMillionSamples) {
  core::SplitMix64 rng(5);
  auto s = EnergyCoefficientStream<float, 3, 32>::Make({.window_length = 32});
  ASSERT_TRUE(s.has_value());
  std::vector<float> cur, spd;
  const std::size_t n = 1000000;
  for (std::size_t k = 0; k < n; ++k) {
    const float c[3] = {static_cast<float>(0.2 + 0.05 * (2.0 * rng.Uniform() - 1.0)),
                        static_cast<float>(0.1 * (2.0 * rng.Uniform() - 1.0)),
                        static_cast<float>(0.3 + 0.1 * (2.0 * rng.Uniform() - 1.0))};
    const float w[3] = {static_cast<float>(40.0 * (2.0 * rng.Uniform() - 1.0)),
                        static_cast<float>(5.0 * (2.0 * rng.Uniform() - 1.0)),
                        static_cast<float>(-20.0 + (2.0 * rng.Uniform() - 1.0))};
    s->Step(c, w);
    if (k + 32 >= n) {
      cur.insert(cur.end(), c, c + 3);
      spd.insert(spd.end(), w, w + 3);
    }
  }
  auto batch = EnergyCoefficient<float>(cur, spd, {});
  ASSERT_TRUE(batch.has_value());
  EXPECT_NEAR(s->Value(), *batch, 1e-13 * *batch);
}

TEST(EnergyCoefficient, ErrorsNameTheField) {
  const std::vector<double> x(6, 0.1), y(5, 0.1);
  auto k = EnergyCoefficient<double>(x, y, {});
  ASSERT_FALSE(k.has_value());
  EXPECT_NE(std::string(k.error().message).find("differ in size"), std::string::npos);
  k = EnergyCoefficient<double>(x, x, {.num_motors = 4});
  ASSERT_FALSE(k.has_value());
  EXPECT_NE(std::string(k.error().message).find("num_motors"), std::string::npos);
  k = EnergyCoefficient<double>(x, x, {.nominal_current = 0.0});
  ASSERT_FALSE(k.has_value());
  EXPECT_NE(std::string(k.error().message).find("nominal_current"), std::string::npos);
  k = EnergyCoefficient<double>(x, x, {.back_emf_constant = -1.0});
  ASSERT_FALSE(k.has_value());
  EXPECT_NE(std::string(k.error().message).find("back_emf_constant"), std::string::npos);
  k = EnergyCoefficient<double>(x, x, {.resistance = -1.0});
  ASSERT_FALSE(k.has_value());
  EXPECT_NE(std::string(k.error().message).find("resistance"), std::string::npos);
  auto s = EnergyCoefficientStream<double, 3, 16>::Make({.window_length = 17});
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(std::string(s.error().message).find("window_length"), std::string::npos);
  s = EnergyCoefficientStream<double, 3, 16>::Make({.num_motors = 4});
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(std::string(s.error().message).find("num_motors"), std::string::npos);
  s = EnergyCoefficientStream<double, 3, 16>::Make({.num_motors = 0});
  ASSERT_FALSE(s.has_value());
  EXPECT_NE(std::string(s.error().message).find("num_motors"), std::string::npos);
}

}  // namespace
}  // namespace underfoot::features
