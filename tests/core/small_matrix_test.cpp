// Fixed-size matrices (src/core/include/underfoot/core/small_matrix.hpp): the matrix exponential against
// scipy.linalg.expm (tests/fixtures/wheel_energy.json from tools/make_wheel_energy_fixture.py) at
// 1-norms that select every Pade degree and the scaling and squaring, and hand-computed cases
// (diagonal, nilpotent, rotation generator); the linear solve.
#include "underfoot/core/small_matrix.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/fixture.hpp"

namespace underfoot::core {
namespace {

using testing::Sci;

const nlohmann::json& Fixture() { return testing::LoadFixture("wheel_energy.json"); }

template <std::size_t N>
Matrix<double, N, N> FromJson(const nlohmann::json& rows) {
  Matrix<double, N, N> m;
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t j = 0; j < N; ++j) m(i, j) = rows.at(i).at(j).get<double>();
  return m;
}

// max |x - y| / max |y|: the error relative to the result's scale (entries of exp(A) may be tiny
// next to its norm, and only the normwise error is bounded by the algorithm).
template <std::size_t N>
double NormwiseDifference(const Matrix<double, N, N>& x, const Matrix<double, N, N>& y) {
  double diff = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < N * N; ++i) {
    diff = std::fmax(diff, std::fabs(x.a[i] - y.a[i]));
    scale = std::fmax(scale, std::fabs(y.a[i]));
  }
  return diff / scale;
}

template <std::size_t N>
void CheckExpmCase(const nlohmann::json& c, double& worst) {
  const auto a = FromJson<N>(c.at("a"));
  const auto want = FromJson<N>(c.at("expm"));
  const double d = NormwiseDifference(MatrixExponential(a), want);
  worst = std::fmax(worst, d);
  // Both are Higham's scaling and squaring in double: they agree to a few hundred ulps of the
  // result's scale, more with more squarings (each squaring can double the relative error).
  const double norm = c.at("norm1").get<double>();
  const double squarings = norm > 5.37 ? std::ceil(std::log2(norm / 5.37)) : 0.0;
  EXPECT_LT(d, 1e-13 * (1.0 + squarings)) << "norm1 " << norm;
}

TEST(MatrixExponential, MatchesScipyExpm) {
  const auto& cases = Fixture().at("expm");
  ASSERT_EQ(cases.size(), 8U);
  double worst = 0.0;
  for (const auto& c : cases) {
    if (c.at("a").size() == 4) {
      CheckExpmCase<4>(c, worst);
    } else {
      CheckExpmCase<3>(c, worst);
    }
  }
  RecordProperty("worst_normwise_difference", Sci(worst));
}

TEST(MatrixExponential, DiagonalIsElementwiseExp) {
  for (const double scale : {1e-3, 0.1, 1.0, 3.0, 30.0}) {
    const auto a = Matrix<double, 3, 3>::Diagonal({-2.0 * scale, 0.5 * scale, 1.0 * scale});
    const auto e = MatrixExponential(a);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(e(i, i), std::exp(a(i, i)), 4e-15 * std::exp(std::fabs(a(i, i))) * (1.0 + scale)) << scale;
      for (std::size_t j = 0; j < 3; ++j)
        if (i != j) {
          EXPECT_EQ(e(i, j), 0.0);
        }
    }
  }
}

TEST(MatrixExponential, NilpotentIsTheFiniteSeries) {
  // N strictly upper triangular: exp(N) = I + N + N^2 / 2 exactly (N^3 = 0).
  Matrix<double, 3, 3> n;
  n(0, 1) = 2.0;
  n(0, 2) = -1.0;
  n(1, 2) = 3.0;
  for (const double s : {0.01, 1.0, 10.0}) {
    const auto a = s * n;
    const auto want = Matrix<double, 3, 3>::Identity() + a + 0.5 * (a * a);
    EXPECT_LT(NormwiseDifference(MatrixExponential(a), want), 1e-14) << s;
  }
}

TEST(MatrixExponential, RotationGeneratorAndFloat) {
  // exp([[0, -t], [t, 0]]) = [[cos t, -sin t], [sin t, cos t]].
  for (const double t : {0.005, 0.7, 2.0, 12.0}) {
    Matrix<double, 2, 2> a;
    a(0, 1) = -t;
    a(1, 0) = t;
    const auto e = MatrixExponential(a);
    EXPECT_NEAR(e(0, 0), std::cos(t), 1e-14);
    EXPECT_NEAR(e(1, 0), std::sin(t), 1e-14);
    Matrix<float, 2, 2> af;
    af(0, 1) = static_cast<float>(-t);
    af(1, 0) = static_cast<float>(t);
    const auto ef = MatrixExponential(af);
    // float: the argument itself rounds by t * 6e-8, then a few ulps per squaring.
    EXPECT_NEAR(ef(0, 0), std::cos(t), 2e-6);
    EXPECT_NEAR(ef(1, 0), std::sin(t), 2e-6);
  }
}

TEST(SmallMatrix, SolveWithPivoting) {
  Matrix<double, 3, 3> a;
  a.a = {0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0};  // a(0,0) = 0 needs a row swap
  Matrix<double, 3, 1> x;
  x.a = {1.0, -2.0, 0.5};
  Matrix<double, 3, 1> b = a * x;
  ASSERT_TRUE(Solve(a, b));
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(b.a[i], x.a[i], 1e-15);
  Matrix<double, 2, 2> singular;
  singular.a = {1.0, 2.0, 2.0, 4.0};
  Matrix<double, 2, 1> rhs;
  EXPECT_FALSE(Solve(singular, rhs));
}

}  // namespace
}  // namespace underfoot::core
