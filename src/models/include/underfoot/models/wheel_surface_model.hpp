#pragma once
/// The wheel-energy method's surface models (issue 5): the energy coefficient K_e of a surface as a
/// function of the direction of motion alpha (degrees), their fits, MAPE and spread. Heap-free, so
/// that identifying a new surface (a least-squares fit from K_e gathered in a few directions) can run
/// on the robot as well as on the host. Every model wraps alpha to [0, 360) first.
///
/// (a) HarmonicSurfaceModel, the published model:
///       f(alpha) = A0 + A1 cos(pi/180 (n1 alpha + phi1)) + A2 cos(pi/180 (n2 alpha + phi2))
///     with orders and phases (degrees) as parameters, published n1 = 2, phi1 = 5, n2 = 6, phi2 = 15;
///     A0..A2 by linear least squares (FitHarmonicSurfaceModel; numpy.linalg.lstsq in the tests).
/// (b) The DCT route (FitDctSurfaceModel): K_e averaged in the 72 direction bins 0, 5, ..., 355 deg
///     (bin n holds alpha within 2.5 deg of 5n), the DCT-II of that sequence
///       y_k = 2 sum_{n=0}^{N-1} x_n cos(pi k (2n + 1) / (2N)),  N = 72   (scipy.fft.dct type 2)
///     whose inverse is x_n = y_0 / (2N) + (1/N) sum_{k>=1} y_k cos(pi k (2n + 1) / (2N)). With
///     n = alpha / 5 the k-th basis function is cos(pi/180 ((k/2) alpha + 1.25 k)), so keeping the mean
///     and the two largest |y_k| gives exactly the harmonic model with A0 = y_0 / (2N), order k/2,
///     phase 1.25 k deg, amplitude y_k / N. The published formula is this with k = 4 and k = 12:
///     cos(pi/180 (2 alpha + 5)) and cos(pi/180 (6 alpha + 15)) - the phases 5 and 15 deg are not
///     fitted, they are the DCT-II's half-bin offset (2.5 deg) times the order. Odd k gives half-integer
///     orders (the DCT's even extension over 720 deg); the model then is not 360-periodic, which the
///     wrap to [0, 360) makes well defined. The mean is always kept (it is the largest coefficient for
///     any K_e > 0 that the other two do not exceed; "the 3 largest including the mean"); ties in
///     |y_k| go to the smaller k.
/// (c) PolynomialSurfaceModel: f(alpha) = sum_j c_j t^j in t = alpha / 180 - 1 in [-1, 1) (degree
///     configurable up to kMaxPolynomialDegree); the scaled variable keeps the fit well conditioned,
///     and the fitted values equal numpy.polyfit's in alpha (the same polynomial space).
/// MeanAbsolutePercentageError: 100 / n sum |K_e - f(alpha)| / |K_e| (percent).
/// DirectionalResidualStd: in each 5-degree bin that holds samples, the spread of the residuals
/// r = K_e - f(alpha) - about the model (root mean square of r: the spread the classifier's
/// N(K_e - f(alpha); 0, sigma) assumes, the default) or about the bin's mean residual (the
/// population std of K_e in that direction) - averaged over those bins.
#include <array>
#include <cmath>
#include <cstddef>
#include <span>
#include <utility>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/expected.hpp"
#include "underfoot/core/least_squares.hpp"

namespace underfoot::models {

inline constexpr std::size_t kDirectionBins = 72;
inline constexpr double kDirectionBinWidthDegrees = 5.0;
inline constexpr std::size_t kMaxPolynomialDegree = 10;
inline constexpr double kDegreesToRadians = 3.14159265358979323846 / 180.0;

/// alpha in degrees wrapped to [0, 360).
inline double WrapDegrees(double alpha) {
  double a = std::fmod(alpha, 360.0);
  if (a < 0.0) a += 360.0;
  return a >= 360.0 ? 0.0 : a;
}

/// The 5-degree bin of a direction: round(wrap(alpha) / 5) mod 72.
inline std::size_t DirectionBin(double alpha) {
  const auto b = static_cast<std::size_t>(std::floor(WrapDegrees(alpha) / kDirectionBinWidthDegrees + 0.5));
  return b % kDirectionBins;
}

/// Orders and phases (degrees) of the harmonic model's two cosines. Defaults: the published robot.
struct HarmonicBasis {
  double order1 = 2.0;
  double phase1_degrees = 5.0;
  double order2 = 6.0;
  double phase2_degrees = 15.0;

  bool operator==(const HarmonicBasis&) const = default;
};

struct HarmonicSurfaceModel {
  std::array<double, 3> amplitude{};  ///< A0, A1, A2 (K_e units)
  HarmonicBasis basis{};

  bool operator==(const HarmonicSurfaceModel&) const = default;

  /// The regressors [1, cos(pi/180 (n1 a + phi1)), cos(pi/180 (n2 a + phi2))] at a = wrap(alpha).
  [[nodiscard]] std::array<double, 3> Regressors(double alpha) const {
    const double a = WrapDegrees(alpha);
    return {1.0, std::cos(kDegreesToRadians * (basis.order1 * a + basis.phase1_degrees)),
            std::cos(kDegreesToRadians * (basis.order2 * a + basis.phase2_degrees))};
  }
  [[nodiscard]] double Evaluate(double alpha) const {
    const auto x = Regressors(alpha);
    return amplitude[0] * x[0] + amplitude[1] * x[1] + amplitude[2] * x[2];
  }
};

struct PolynomialSurfaceModel {
  std::array<double, kMaxPolynomialDegree + 1> coefficients{};  ///< c_0..c_degree in t = alpha/180 - 1
  std::size_t degree = 0;

  static double Scaled(double alpha) { return WrapDegrees(alpha) / 180.0 - 1.0; }
  [[nodiscard]] double Evaluate(double alpha) const {
    const double t = Scaled(alpha);
    double s = coefficients[degree];
    for (std::size_t j = degree; j-- > 0;) s = s * t + coefficients[j];
    return s;
  }
};

namespace detail {

inline core::Expected<bool> CheckSamples(std::span<const double> alpha, std::span<const double> ke) {
  if (alpha.size() != ke.size()) return core::Error{"surface model: alpha and K_e differ in size"};
  if (alpha.empty()) return core::Error{"surface model: no samples"};
  for (std::size_t i = 0; i < alpha.size(); ++i)
    if (!std::isfinite(alpha[i]) || !std::isfinite(ke[i])) return core::Error{"surface model: a sample is not finite"};
  return true;
}

// Distinct wrapped directions, counted up to `limit` (<= kMaxPolynomialDegree + 1), O(n limit).
inline std::size_t CountDistinctDirections(std::span<const double> alpha, std::size_t limit) {
  std::array<double, kMaxPolynomialDegree + 1> seen{};
  std::size_t n = 0;
  for (const double a : alpha) {
    const double w = WrapDegrees(a);
    bool found = false;
    for (std::size_t j = 0; j < n && !found; ++j) found = seen[j] == w;
    if (!found) {
      seen[n++] = w;
      if (n == limit) break;
    }
  }
  return n;
}

}  // namespace detail

/// A0..A2 of the harmonic model on `basis` by linear least squares (Givens QR). Refuses fewer than 3
/// distinct directions and direction sets that do not separate the three regressors (e.g. only
/// directions 180 deg apart, which give equal rows for even orders).
inline core::Expected<HarmonicSurfaceModel> FitHarmonicSurfaceModel(std::span<const double> alpha,
                                                                    std::span<const double> ke,
                                                                    const HarmonicBasis& basis = {}) {
  if (auto ok = detail::CheckSamples(alpha, ke); !ok) return ok.error();
  if (!std::isfinite(basis.order1) || !std::isfinite(basis.order2) || !std::isfinite(basis.phase1_degrees) ||
      !std::isfinite(basis.phase2_degrees))
    return core::Error{"HarmonicBasis: orders and phases must be finite"};
  if (detail::CountDistinctDirections(alpha, 3) < 3)
    return core::Error{"harmonic surface model: K_e from at least 3 distinct directions is needed"};
  HarmonicSurfaceModel m;
  m.basis = basis;
  core::GivensLeastSquares<3> ls(3);
  for (std::size_t i = 0; i < alpha.size(); ++i) ls.AddRow(m.Regressors(alpha[i]), ke[i]);
  if (!ls.Solve(m.amplitude))
    return core::Error{
        "harmonic surface model: the directions do not separate A0, A1, A2 (e.g. directions 180 deg apart "
        "give equal rows for even orders)"};
  return m;
}

/// The polynomial model of `degree` (<= kMaxPolynomialDegree) by least squares; refuses fewer than
/// degree + 1 distinct directions.
inline core::Expected<PolynomialSurfaceModel> FitPolynomialSurfaceModel(std::span<const double> alpha,
                                                                        std::span<const double> ke,
                                                                        std::size_t degree) {
  if (auto ok = detail::CheckSamples(alpha, ke); !ok) return ok.error();
  if (degree > kMaxPolynomialDegree)
    return core::Error{"polynomial surface model: degree must be <= kMaxPolynomialDegree"};
  if (detail::CountDistinctDirections(alpha, degree + 1) < degree + 1)
    return core::Error{"polynomial surface model: K_e from at least degree + 1 distinct directions is needed"};
  PolynomialSurfaceModel m;
  m.degree = degree;
  core::GivensLeastSquares<kMaxPolynomialDegree + 1> ls(degree + 1);
  std::array<double, kMaxPolynomialDegree + 1> row{};
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    const double t = PolynomialSurfaceModel::Scaled(alpha[i]);
    double p = 1.0;
    for (std::size_t j = 0; j <= degree; ++j, p *= t) row[j] = p;
    ls.AddRow(std::span<const double>(row.data(), degree + 1), ke[i]);
  }
  if (!ls.Solve(std::span<double>(m.coefficients.data(), degree + 1)))
    return core::Error{"polynomial surface model: the design matrix is rank-deficient"};
  return m;
}

/// The DCT route's result: the model and what it was made from.
struct DctSurfaceFit {
  HarmonicSurfaceModel model{};
  std::array<double, kDirectionBins> bin_mean{};  ///< x_n: mean K_e in bin n (5n deg)
  std::array<double, kDirectionBins> dct{};       ///< y_k, scipy.fft.dct(x, type=2) (unnormalised)
  std::array<std::size_t, 2> kept{};              ///< the two kept k >= 1, larger |y_k| first
};

/// The DCT route (header comment, (b)). Every one of the 72 direction bins needs a sample.
inline core::Expected<DctSurfaceFit> FitDctSurfaceModel(std::span<const double> alpha, std::span<const double> ke) {
  if (auto ok = detail::CheckSamples(alpha, ke); !ok) return ok.error();
  std::array<core::CompensatedSum, kDirectionBins> sum{};
  std::array<std::size_t, kDirectionBins> count{};
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    const std::size_t b = DirectionBin(alpha[i]);
    sum[b].Add(ke[i]);
    ++count[b];
  }
  DctSurfaceFit fit;
  for (std::size_t n = 0; n < kDirectionBins; ++n) {
    if (count[n] == 0)
      return core::Error{"DCT surface model: every one of the 72 direction bins (0..355 step 5 deg) needs a sample"};
    fit.bin_mean[n] = sum[n].Value() / static_cast<double>(count[n]);
  }
  constexpr double kN = static_cast<double>(kDirectionBins);
  for (std::size_t k = 0; k < kDirectionBins; ++k) {
    core::CompensatedSum y;
    for (std::size_t n = 0; n < kDirectionBins; ++n) {
      // cos(pi k (2n+1) / (2N)) with the angle reduced exactly: k (2n+1) mod 4N.
      const std::size_t m = (k * (2 * n + 1)) % (4 * kDirectionBins);
      y.Add(2.0 * fit.bin_mean[n] * std::cos(3.14159265358979323846 * static_cast<double>(m) / (2.0 * kN)));
    }
    fit.dct[k] = y.Value();
  }
  std::size_t first = 1, second = 2;
  if (std::fabs(fit.dct[second]) > std::fabs(fit.dct[first])) std::swap(first, second);
  for (std::size_t k = 3; k < kDirectionBins; ++k) {
    const double v = std::fabs(fit.dct[k]);
    if (v > std::fabs(fit.dct[first])) {
      second = first;
      first = k;
    } else if (v > std::fabs(fit.dct[second])) {
      second = k;
    }
  }
  fit.kept = {first, second};
  fit.model.amplitude = {fit.dct[0] / (2.0 * kN), fit.dct[first] / kN, fit.dct[second] / kN};
  fit.model.basis = {.order1 = 0.5 * static_cast<double>(first),
                     .phase1_degrees = 1.25 * static_cast<double>(first),
                     .order2 = 0.5 * static_cast<double>(second),
                     .phase2_degrees = 1.25 * static_cast<double>(second)};
  return fit;
}

/// MAPE in percent of any model with Evaluate(alpha); refuses a K_e of 0.
template <class Model>
core::Expected<double> MeanAbsolutePercentageError(const Model& model, std::span<const double> alpha,
                                                   std::span<const double> ke) {
  if (auto ok = detail::CheckSamples(alpha, ke); !ok) return ok.error();
  core::CompensatedSum s;
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    if (ke[i] == 0.0) return core::Error{"MAPE: a sample's K_e is 0 (the percentage error is undefined)"};
    s.Add(std::fabs((ke[i] - model.Evaluate(alpha[i])) / ke[i]));
  }
  return 100.0 * s.Value() / static_cast<double>(alpha.size());
}

enum class ResidualSpread {
  kAboutModel,          ///< root mean square of K_e - f(alpha) in the bin (default)
  kAboutDirectionMean,  ///< population std of K_e - f(alpha) in the bin (numpy.std, ddof = 0)
};

/// The model's residual spread per 5-degree direction bin, averaged over the bins holding samples.
template <class Model>
core::Expected<double> DirectionalResidualStd(const Model& model, std::span<const double> alpha,
                                              std::span<const double> ke,
                                              ResidualSpread spread = ResidualSpread::kAboutModel) {
  if (auto ok = detail::CheckSamples(alpha, ke); !ok) return ok.error();
  std::array<core::CompensatedSum, kDirectionBins> sum{};
  std::array<std::size_t, kDirectionBins> count{};
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    const std::size_t b = DirectionBin(alpha[i]);
    sum[b].Add(ke[i] - model.Evaluate(alpha[i]));
    ++count[b];
  }
  std::array<double, kDirectionBins> centre{};
  if (spread == ResidualSpread::kAboutDirectionMean)
    for (std::size_t b = 0; b < kDirectionBins; ++b)
      if (count[b] > 0) centre[b] = sum[b].Value() / static_cast<double>(count[b]);
  std::array<core::CompensatedSum, kDirectionBins> sq{};
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    const std::size_t b = DirectionBin(alpha[i]);
    const double d = ke[i] - model.Evaluate(alpha[i]) - centre[b];
    sq[b].Add(d * d);
  }
  core::CompensatedSum total;
  std::size_t bins = 0;
  for (std::size_t b = 0; b < kDirectionBins; ++b) {
    if (count[b] == 0) continue;
    total.Add(std::sqrt(sq[b].Value() / static_cast<double>(count[b])));
    ++bins;
  }
  return total.Value() / static_cast<double>(bins);
}

}  // namespace underfoot::models
