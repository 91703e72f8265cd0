// The per-motor Kalman filter (src/core/include/underfoot/core/motor_kalman.hpp): zero-order-hold
// discretisation against scipy.signal.cont2discrete, the filter against a numpy reference run
// (tests/fixtures/wheel_energy.json from tools/make_wheel_energy_fixture.py) in double and float,
// the set-point reset rule, the default initial covariance, and every configuration error.
#include "underfoot/core/motor_kalman.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "support/fixture.hpp"

namespace underfoot::core {
namespace {

using testing::Sci;

const nlohmann::json& Fixture() { return testing::LoadFixture("wheel_energy.json"); }

template <std::size_t N>
std::array<double, N> ArrayOf(const nlohmann::json& v) {
  std::array<double, N> a{};
  for (std::size_t i = 0; i < N; ++i) a[i] = v.at(i).get<double>();
  return a;
}

TEST(MotorModel, ContinuousMatricesFromParameters) {
  const MotorParameters p{};
  const auto m = MakeContinuousMotorModel(p);
  EXPECT_DOUBLE_EQ(m.a(0, 0), -5.3351 / 8.9e-3);
  EXPECT_DOUBLE_EQ(m.a(0, 1), -(1.0 + 0.0501) / 8.9e-3);
  EXPECT_DOUBLE_EQ(m.a(1, 0), 0.0501 / 7.1e-6);  // k_t defaults to C_e
  EXPECT_DOUBLE_EQ(m.a(1, 1), -1e-3 / 7.1e-6);
  EXPECT_DOUBLE_EQ(m.a(1, 2), -1.0 / 7.1e-6);
  for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(m.a(2, j), 0.0);
  EXPECT_DOUBLE_EQ(m.b(0, 0), 1.0 / 8.9e-3);
  EXPECT_EQ(m.b(1, 0), 0.0);
  EXPECT_EQ(m.c(0, 0), 1.0);
  EXPECT_EQ(m.c(1, 1), 1.0);
  EXPECT_EQ(m.c(0, 2), 0.0);
}

TEST(MotorModel, ZeroOrderHoldMatchesScipyCont2discrete) {
  const auto& cases = Fixture().at("zoh");
  ASSERT_EQ(cases.size(), 4U);
  double worst = 0.0;
  for (const auto& c : cases) {
    MotorParameters p;
    p.controller_gain = c.at("controller_gain").get<double>();
    if (!c.at("torque_constant").is_null()) p.torque_constant = c.at("torque_constant").get<double>();
    const double t = c.at("sample_period").get<double>();
    const auto d = DiscretiseMotorModel(p, t);
    // Entries range from 1e-18 to 1e2 (a stiff model: ||A T||_1 is 1e3..1e4), and both sides are
    // scaling and squaring with ~10 squarings, so compare each row relative to its largest entry:
    // 1e-12 (measured worst below; the fixture's own Ad(2,2) = 1 + 6e-15 shows scipy's error).
    for (std::size_t i = 0; i < 3; ++i) {
      double row_scale = std::fabs(c.at("bd").at(i).get<double>());
      for (std::size_t j = 0; j < 3; ++j)
        row_scale = std::fmax(row_scale, std::fabs(c.at("ad").at(i).at(j).get<double>()));
      for (std::size_t j = 0; j < 3; ++j) {
        const double diff = std::fabs(d.ad(i, j) - c.at("ad").at(i).at(j).get<double>()) / row_scale;
        worst = std::fmax(worst, diff);
        EXPECT_LT(diff, 1e-12) << "Ad(" << i << "," << j << ") T=" << t;
      }
      const double diff = std::fabs(d.bd(i, 0) - c.at("bd").at(i).get<double>()) / row_scale;
      worst = std::fmax(worst, diff);
      EXPECT_LT(diff, 1e-12) << "Bd(" << i << ") T=" << t;
    }
  }
  RecordProperty("worst_row_relative_difference", Sci(worst));
}

TEST(MotorModel, ZeroOrderHoldOfAScalarSystemByHand) {
  // dx/dt = -a x + b u: Ad = e^{-a T}, Bd = b (1 - e^{-a T}) / a.
  Matrix<double, 1, 1> a, b, ad, bd;
  a(0, 0) = -4.0;
  b(0, 0) = 2.0;
  DiscretiseZeroOrderHold(a, b, 0.3, ad, bd);
  EXPECT_NEAR(ad(0, 0), std::exp(-1.2), 1e-15);
  EXPECT_NEAR(bd(0, 0), 2.0 * (1.0 - std::exp(-1.2)) / 4.0, 1e-15);
  // A double integrator: Ad = [[1, T], [0, 1]], Bd = [T^2 / 2, T].
  Matrix<double, 2, 2> a2, ad2;
  Matrix<double, 2, 1> b2, bd2;
  a2(0, 1) = 1.0;
  b2(1, 0) = 1.0;
  DiscretiseZeroOrderHold(a2, b2, 0.5, ad2, bd2);
  EXPECT_NEAR(ad2(0, 1), 0.5, 1e-15);
  EXPECT_NEAR(bd2(0, 0), 0.125, 1e-15);
  EXPECT_NEAR(bd2(1, 0), 0.5, 1e-15);
}

MotorKalmanConfig FixtureConfig() {
  const auto& k = Fixture().at("kalman");
  MotorKalmanConfig c;
  c.sample_period = k.at("sample_period").get<double>();
  c.process_noise = ArrayOf<9>(k.at("process_noise"));
  c.measurement_noise = ArrayOf<4>(k.at("measurement_noise"));
  return c;  // initial_covariance left to its default, G R G^T + Q, as the fixture
}

template <class T>
void RunAgainstNumpy(double state_rel, double cov_rel, double& worst_state, double& worst_cov) {
  const auto& k = Fixture().at("kalman");
  auto f = MotorKalmanFilter<T>::Make(FixtureConfig());
  ASSERT_TRUE(f.has_value()) << f.error().message;
  const auto p0 = ArrayOf<9>(k.at("initial_covariance"));
  for (std::size_t i = 0; i < 9; ++i)
    EXPECT_NEAR(static_cast<double>(f->InitialCovariance().a[i]), p0[i], 1e-15 + 1e-6 * std::fabs(p0[i]));
  MotorKalmanState<T> s;
  std::size_t resets = 0;
  for (const auto& step : k.at("steps")) {
    const auto e =
        f->Step(s, static_cast<T>(step.at("current").get<double>()), static_cast<T>(step.at("speed").get<double>()),
                static_cast<T>(step.at("setpoint").get<double>()));
    const auto x = ArrayOf<3>(step.at("x"));
    const auto p = ArrayOf<9>(step.at("p"));
    const double got[3] = {static_cast<double>(e.current), static_cast<double>(e.speed),
                           static_cast<double>(e.load_torque)};
    // Each state against its own scale (current ~0.5 A, speed ~30 rad/s, torque ~4e-3 N m).
    const double scale[3] = {0.5, 30.0, 4e-3};
    for (std::size_t i = 0; i < 3; ++i) {
      const double d = std::fabs(got[i] - x[i]) / scale[i];
      worst_state = std::fmax(worst_state, d);
      EXPECT_LT(d, state_rel) << "state " << i;
    }
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t j = 0; j < 3; ++j) {
        // Covariance entries relative to sqrt(P_ii P_jj) (the correlation scale).
        const double sc = std::sqrt(p[i * 3 + i] * p[j * 3 + j]);
        const double d = std::fabs(static_cast<double>(s.p(i, j)) - p[i * 3 + j]) / sc;
        worst_cov = std::fmax(worst_cov, d);
        EXPECT_LT(d, cov_rel) << "P(" << i << "," << j << ")";
      }
    }
    resets += step.at("reset").get<bool>() ? 1 : 0;
  }
  EXPECT_EQ(resets, 3U);  // the first sample and two set-point changes
}

TEST(MotorKalman, MatchesNumpyReferenceInDouble) {
  double ws = 0.0, wc = 0.0;
  // Double: the same algorithm in another operation order (numpy inverts S, we solve with it):
  // measured 2.4e-13 of the state scales and 3.4e-14 of the covariance scales; the load torque's
  // coupling 1/J = 1.4e5 amplifies rounding, so 1e-11 (40x the measured) is the bound.
  RunAgainstNumpy<double>(1e-11, 1e-11, ws, wc);
  RecordProperty("worst_state", Sci(ws));
  RecordProperty("worst_cov", Sci(wc));
}

TEST(MotorKalman, MatchesNumpyReferenceInFloat) {
  double ws = 0.0, wc = 0.0;
  // Float (the Cortex-M4F path): 2^-24 = 6e-8 per operation, inputs rounded to float, through a
  // filter whose Ad has entries of 1e2 next to 1e-7 (the model itself is discretised in double).
  // Measured 4.6e-7 of the state scales and 2.4e-7 of the covariance scales; bound 2e-5.
  RunAgainstNumpy<float>(2e-5, 2e-5, ws, wc);
  RecordProperty("worst_state", Sci(ws));
  RecordProperty("worst_cov", Sci(wc));
}

TEST(MotorKalman, ResetsToTheMeasurementWhenTheSetpointChanges) {
  auto f = MotorKalmanFilter<double>::Make({});
  ASSERT_TRUE(f.has_value());
  MotorKalmanState<double> s;
  auto e = f->Step(s, 0.3, 20.0, 20.0);  // fresh: initialised from the measurement
  EXPECT_EQ(e.current, 0.3);
  EXPECT_EQ(e.speed, 20.0);
  EXPECT_DOUBLE_EQ(e.load_torque, 0.0501 * 0.3 - 1e-3 * 20.0);
  for (std::size_t i = 0; i < 9; ++i) EXPECT_EQ(s.p.a[i], f->InitialCovariance().a[i]);
  e = f->Step(s, 0.31, 20.5, 20.0);  // same set-point: filtered, not equal to the measurement
  EXPECT_NE(e.current, 0.31);
  EXPECT_TRUE(s.started);
  e = f->Step(s, 0.5, 30.0, 30.0);  // set-point changed: back to the measurement
  EXPECT_EQ(e.current, 0.5);
  EXPECT_EQ(e.speed, 30.0);
  EXPECT_DOUBLE_EQ(e.load_torque, 0.0501 * 0.5 - 1e-3 * 30.0);
  EXPECT_EQ(s.setpoint, 30.0);
  for (std::size_t i = 0; i < 9; ++i) EXPECT_EQ(s.p.a[i], f->InitialCovariance().a[i]);
  // Reset() makes the next sample initialise even with an unchanged set-point.
  f->Reset(s);
  e = f->Step(s, 0.7, 31.0, 30.0);
  EXPECT_EQ(e.current, 0.7);
}

TEST(MotorKalman, ThresholdIgnoresSmallSetpointChanges) {
  auto f = MotorKalmanFilter<double>::Make({.setpoint_change_threshold = 0.5});
  ASSERT_TRUE(f.has_value());
  MotorKalmanState<double> s;
  f->Step(s, 0.3, 20.0, 20.0);
  auto e = f->Step(s, 0.3, 20.0, 20.4);  // |change| 0.4 <= 0.5: filtered
  EXPECT_NE(e.speed, 20.0);
  e = f->Step(s, 0.3, 20.0, 20.6);  // 0.6 from the set-point the filter started with: reset
  EXPECT_EQ(e.speed, 20.0);
  EXPECT_EQ(s.setpoint, 20.6);
}

TEST(MotorKalman, ConvergesToTheLoadTorqueOfASimulatedMotor) {
  // The filter's own model as the plant, noise-free: the estimate of an unmeasured constant load
  // torque converges to it (observability of M_load through the speed equation).
  const MotorKalmanConfig config{};
  auto f = MotorKalmanFilter<double>::Make(config);
  ASSERT_TRUE(f.has_value());
  const auto d = DiscretiseMotorModel(config.motor, config.sample_period);
  Vector<double, 3> truth;
  truth(2, 0) = 3e-3;
  MotorKalmanState<double> s;
  MotorEstimate<double> e{};
  for (int k = 0; k < 300; ++k) {
    Vector<double, 3> bu = d.bd;
    for (auto& v : bu.a) v *= 25.0;
    truth = d.ad * truth + bu;
    e = f->Step(s, truth(0, 0), truth(1, 0), 25.0);
  }
  EXPECT_NEAR(e.load_torque, 3e-3, 1e-6);
  EXPECT_NEAR(e.speed, truth(1, 0), 1e-6);
}

TEST(MotorKalman, ErrorsNameTheField) {
  const auto message = [](const MotorKalmanConfig& c) {
    auto f = MotorKalmanFilter<double>::Make(c);
    return f ? std::string() : std::string(f.error().message);
  };
  const auto has = [](const std::string& m, std::string_view field) { return m.find(field) != std::string::npos; };
  MotorKalmanConfig c;
  c.motor.inertia = 0.0;
  EXPECT_TRUE(has(message(c), "motor.inertia"));
  c = {};
  c.motor.viscous_friction = -1.0;
  EXPECT_TRUE(has(message(c), "motor.viscous_friction"));
  c = {};
  c.motor.inductance = std::nan("");
  EXPECT_TRUE(has(message(c), "motor.inductance"));
  c = {};
  c.motor.resistance = 0.0;
  EXPECT_TRUE(has(message(c), "motor.resistance"));
  c = {};
  c.motor.back_emf_constant = -0.05;
  EXPECT_TRUE(has(message(c), "motor.back_emf_constant"));
  c = {};
  c.motor.torque_constant = 0.0;
  EXPECT_TRUE(has(message(c), "motor.torque_constant"));
  c = {};
  c.motor.controller_gain = -1.0;
  EXPECT_TRUE(has(message(c), "motor.controller_gain"));
  c = {};
  c.sample_period = 0.0;
  EXPECT_TRUE(has(message(c), "sample_period"));
  c = {};
  c.process_noise = {1e-5, 1e-3, 0, 0, 1e-2, 0, 0, 0, 1e-8};  // not symmetric
  EXPECT_TRUE(has(message(c), "process_noise"));
  c = {};
  c.process_noise = {1, 2, 0, 2, 1, 0, 0, 0, 1};  // symmetric, indefinite (minor 1 - 4 < 0)
  EXPECT_TRUE(has(message(c), "process_noise"));
  c = {};
  c.measurement_noise = {1e-4, 0, 0, 0.0};  // singular
  EXPECT_TRUE(has(message(c), "measurement_noise"));
  c = {};
  c.initial_covariance = std::array<double, 9>{-1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_TRUE(has(message(c), "initial_covariance"));
  c = {};
  c.setpoint_change_threshold = -0.1;
  EXPECT_TRUE(has(message(c), "setpoint_change_threshold"));
  // Valid: PSD with a zero eigenvalue, and an explicit initial covariance.
  c = {};
  c.process_noise = {0, 0, 0, 0, 1e-2, 0, 0, 0, 1e-8};
  c.initial_covariance = std::array<double, 9>{1e-2, 0, 0, 0, 1, 0, 0, 0, 1e-6};
  EXPECT_EQ(message(c), "");
}

}  // namespace
}  // namespace underfoot::core
