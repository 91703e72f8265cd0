#include "underfoot/models/train/gaussian_mixture.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

#include "underfoot/core/random.hpp"

namespace underfoot::models::train {
namespace {

using nlohmann::json;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kInf = std::numeric_limits<double>::infinity();

[[noreturn]] void Fail(std::string_view where, const std::string& what) {
  throw std::invalid_argument(fmt::format("{}: {}", where, what));
}

std::string_view CovarianceName(CovarianceType t) { return t == CovarianceType::kFull ? "full" : "diagonal"; }

/// Values per component in `covariances` (and `cholesky`).
std::size_t CovarianceStride(CovarianceType t, std::size_t dim) { return t == CovarianceType::kFull ? dim * dim : dim; }

void CheckMatrix(std::string_view where, std::span<const double> X, std::size_t rows, std::size_t dim) {
  if (rows == 0) Fail(where, "no rows");
  if (dim == 0) Fail(where, "dim must be > 0");
  if (X.size() != rows * dim) {
    Fail(where, fmt::format("X has {} values, expected rows * dim = {} * {} = {}", X.size(), rows, dim, rows * dim));
  }
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t j = 0; j < dim; ++j) {
      const double v = X[r * dim + j];
      if (!std::isfinite(v)) Fail(where, fmt::format("X[row {}, column {}] = {} is not finite", r, j, v));
    }
  }
}

/// Lower Cholesky factor L of the symmetric dim x dim matrix `a` (only its lower triangle is
/// read): L L^T = a, upper triangle of `l` set to 0. Returns false if `a` is not positive definite
/// (a pivot <= 0 or not finite).
bool CholeskyLower(const double* a, std::size_t dim, double* l) {
  for (std::size_t i = 0; i < dim; ++i) {
    for (std::size_t j = 0; j <= i; ++j) {
      double s = a[i * dim + j];
      for (std::size_t p = 0; p < j; ++p) s -= l[i * dim + p] * l[j * dim + p];
      if (i == j) {
        if (!(s > 0.0) || !std::isfinite(s)) return false;
        l[i * dim + i] = std::sqrt(s);
      } else {
        l[i * dim + j] = s / l[j * dim + j];
      }
    }
    for (std::size_t j = i + 1; j < dim; ++j) l[i * dim + j] = 0.0;
  }
  return true;
}

/// Factors of all k covariances into `out` (resized): full: Cholesky factors; diagonal: standard
/// deviations. Returns the index of the first component that is not positive definite, or k.
std::size_t FactorCovariances(std::span<const double> covariances, std::size_t k, std::size_t dim, CovarianceType type,
                              std::vector<double>& out) {
  const std::size_t stride = CovarianceStride(type, dim);
  out.assign(k * stride, 0.0);
  for (std::size_t c = 0; c < k; ++c) {
    const double* a = covariances.data() + c * stride;
    double* l = out.data() + c * stride;
    if (type == CovarianceType::kFull) {
      if (!CholeskyLower(a, dim, l)) return c;
    } else {
      for (std::size_t i = 0; i < dim; ++i) {
        if (!(a[i] > 0.0) || !std::isfinite(a[i])) return c;
        l[i] = std::sqrt(a[i]);
      }
    }
  }
  return k;
}

/// ln N(x | mu, Sigma) through the factor (header formula); `z` is dim values of scratch.
double LogGaussian(const double* x, const double* mu, const double* factor, std::size_t dim, CovarianceType type,
                   double* z) {
  double quad = 0.0;
  double log_det_half = 0.0;
  if (type == CovarianceType::kFull) {
    // Forward substitution L z = x - mu.
    for (std::size_t i = 0; i < dim; ++i) {
      double s = x[i] - mu[i];
      for (std::size_t p = 0; p < i; ++p) s -= factor[i * dim + p] * z[p];
      const double zi = s / factor[i * dim + i];
      z[i] = zi;
      quad += zi * zi;
      log_det_half += std::log(factor[i * dim + i]);
    }
  } else {
    for (std::size_t i = 0; i < dim; ++i) {
      const double zi = (x[i] - mu[i]) / factor[i];
      quad += zi * zi;
      log_det_half += std::log(factor[i]);
    }
  }
  const double log_2pi = std::log(2.0 * std::numbers::pi);
  return -0.5 * (static_cast<double>(dim) * log_2pi + quad) - log_det_half;
}

/// ln sum_k exp(a_k), stable (max shifted). `a` non-empty.
double LogSumExp(std::span<const double> a) {
  double m = -kInf;
  for (const double v : a) m = std::max(m, v);
  if (!std::isfinite(m)) return m;
  double s = 0.0;
  for (const double v : a) s += std::exp(v - m);
  return m + std::log(s);
}

/// Parameters of one EM run.
struct Mixture {
  std::vector<double> weights, means, covariances, factors;
};

/// E step (eq. 9.23 in log space) over all rows: fills resp (rows x k) and returns the mean
/// log-likelihood per sample (eq. 9.28 divided by N).
double EStep(std::span<const double> X, std::size_t rows, std::size_t dim, std::size_t k, CovarianceType type,
             const Mixture& m, std::vector<double>& resp, std::vector<double>& scratch) {
  const std::size_t stride = CovarianceStride(type, dim);
  std::vector<double> log_w(k);
  for (std::size_t c = 0; c < k; ++c) log_w[c] = std::log(m.weights[c]);
  double total = 0.0;
  for (std::size_t r = 0; r < rows; ++r) {
    const double* x = X.data() + r * dim;
    double* g = resp.data() + r * k;
    for (std::size_t c = 0; c < k; ++c) {
      g[c] =
          log_w[c] + LogGaussian(x, m.means.data() + c * dim, m.factors.data() + c * stride, dim, type, scratch.data());
    }
    const double lse = LogSumExp(std::span<const double>(g, k));
    for (std::size_t c = 0; c < k; ++c) g[c] = std::exp(g[c] - lse);
    total += lse;
  }
  return total / static_cast<double>(rows);
}

/// M step, eqs. 9.24-9.27, with sklearn's N_k + 10 eps and reg_covar on the diagonal. The full
/// covariance is accumulated on its lower triangle and mirrored, so it is exactly symmetric.
void MStep(std::span<const double> X, std::size_t rows, std::size_t dim, std::size_t k, CovarianceType type,
           double reg_covar, const std::vector<double>& resp, Mixture& m, std::vector<double>& diff) {
  const std::size_t stride = CovarianceStride(type, dim);
  std::vector<double> nk(k, 0.0);
  m.weights.assign(k, 0.0);
  m.means.assign(k * dim, 0.0);
  m.covariances.assign(k * stride, 0.0);
  for (std::size_t r = 0; r < rows; ++r) {
    const double* x = X.data() + r * dim;
    for (std::size_t c = 0; c < k; ++c) {
      const double g = resp[r * k + c];
      nk[c] += g;
      double* mu = m.means.data() + c * dim;
      for (std::size_t i = 0; i < dim; ++i) mu[i] += g * x[i];
    }
  }
  for (std::size_t c = 0; c < k; ++c) {
    nk[c] += 10.0 * kEps;
    double* mu = m.means.data() + c * dim;
    for (std::size_t i = 0; i < dim; ++i) mu[i] /= nk[c];
  }
  for (std::size_t r = 0; r < rows; ++r) {
    const double* x = X.data() + r * dim;
    for (std::size_t c = 0; c < k; ++c) {
      const double g = resp[r * k + c];
      const double* mu = m.means.data() + c * dim;
      double* cov = m.covariances.data() + c * stride;
      for (std::size_t i = 0; i < dim; ++i) diff[i] = x[i] - mu[i];
      if (type == CovarianceType::kFull) {
        for (std::size_t i = 0; i < dim; ++i) {
          const double gd = g * diff[i];
          for (std::size_t j = 0; j <= i; ++j) cov[i * dim + j] += gd * diff[j];
        }
      } else {
        for (std::size_t i = 0; i < dim; ++i) cov[i] += g * diff[i] * diff[i];
      }
    }
  }
  for (std::size_t c = 0; c < k; ++c) {
    double* cov = m.covariances.data() + c * stride;
    if (type == CovarianceType::kFull) {
      for (std::size_t i = 0; i < dim; ++i) {
        for (std::size_t j = 0; j <= i; ++j) cov[i * dim + j] /= nk[c];
        cov[i * dim + i] += reg_covar;
        for (std::size_t j = 0; j < i; ++j) cov[j * dim + i] = cov[i * dim + j];
      }
    } else {
      for (std::size_t i = 0; i < dim; ++i) cov[i] = cov[i] / nk[c] + reg_covar;
    }
    m.weights[c] = nk[c] / static_cast<double>(rows);
  }
}

double SquaredDistance(const double* a, const double* b, std::size_t dim) {
  double s = 0.0;
  for (std::size_t i = 0; i < dim; ++i) {
    const double d = a[i] - b[i];
    s += d * d;
  }
  return s;
}

std::vector<std::size_t> SeedsUnchecked(std::span<const double> X, std::size_t rows, std::size_t dim, std::size_t k,
                                        std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  std::vector<std::size_t> chosen;
  chosen.reserve(k);
  std::vector<bool> taken(rows, false);
  const auto take = [&](std::size_t id) {
    chosen.push_back(id);
    taken[id] = true;
  };
  take(rng.UniformIndex(rows));
  std::vector<double> closest(rows), cumulative(rows), candidate(rows), best(rows);
  for (std::size_t r = 0; r < rows; ++r)
    closest[r] = SquaredDistance(X.data() + r * dim, X.data() + chosen[0] * dim, dim);
  const std::size_t trials = 2 + static_cast<std::size_t>(std::log(static_cast<double>(k)));
  while (chosen.size() < k) {
    double running = 0.0;
    for (std::size_t r = 0; r < rows; ++r) {
      running += closest[r];
      cumulative[r] = running;
    }
    const double potential = running;
    if (!(potential > 0.0)) {
      // Every row coincides with a seed: take the lowest-index row not chosen yet.
      std::size_t id = 0;
      while (taken[id]) ++id;
      take(id);
      continue;
    }
    double best_potential = kInf;
    std::size_t best_id = 0;
    for (std::size_t t = 0; t < trials; ++t) {
      const double target = rng.Uniform() * potential;
      auto it = std::upper_bound(cumulative.begin(), cumulative.end(), target);
      std::size_t id = static_cast<std::size_t>(it - cumulative.begin());
      id = std::min(id, rows - 1);
      double pot = 0.0;
      for (std::size_t r = 0; r < rows; ++r) {
        candidate[r] = std::min(closest[r], SquaredDistance(X.data() + r * dim, X.data() + id * dim, dim));
        pot += candidate[r];
      }
      if (pot < best_potential) {
        best_potential = pot;
        best_id = id;
        best.swap(candidate);
      }
    }
    take(best_id);
    closest.swap(best);
  }
  return chosen;
}

/// The k-means++ start: seeds, nearest-seed hard assignment (ties to the lowest seed index), M step.
Mixture SeededStart(std::span<const double> X, std::size_t rows, std::size_t dim, const GaussianMixtureParams& p,
                    std::uint64_t seed) {
  const std::size_t k = p.n_components;
  const std::vector<std::size_t> seeds = SeedsUnchecked(X, rows, dim, k, seed);
  std::vector<double> resp(rows * k, 0.0);
  for (std::size_t r = 0; r < rows; ++r) {
    std::size_t nearest = 0;
    double nearest_d = kInf;
    for (std::size_t c = 0; c < k; ++c) {
      const double d = SquaredDistance(X.data() + r * dim, X.data() + seeds[c] * dim, dim);
      if (d < nearest_d) {
        nearest_d = d;
        nearest = c;
      }
    }
    resp[r * k + nearest] = 1.0;
  }
  Mixture m;
  std::vector<double> diff(dim);
  MStep(X, rows, dim, k, p.covariance, p.reg_covar, resp, m, diff);
  return m;
}

void CheckWeights(std::string_view where, std::string_view field, std::span<const double> w) {
  double total = 0.0;
  for (std::size_t c = 0; c < w.size(); ++c) {
    if (!(w[c] >= 0.0 && w[c] <= 1.0)) Fail(where, fmt::format("{}[{}] = {} is not in [0, 1]", field, c, w[c]));
    total += w[c];
  }
  if (!(std::abs(total - 1.0) <= 1e-9)) Fail(where, fmt::format("{} sum to {}, not 1 (within 1e-9)", field, total));
}

void CheckFinite(std::string_view where, std::string_view field, std::span<const double> v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) Fail(where, fmt::format("{}[{}] = {} is not finite", field, i, v[i]));
  }
}

/// Symmetry (full) and positive definiteness of k covariances; fills `factors`.
void CheckCovariances(std::string_view where, std::string_view field, std::span<const double> cov, std::size_t k,
                      std::size_t dim, CovarianceType type, std::vector<double>& factors) {
  CheckFinite(where, field, cov);
  if (type == CovarianceType::kFull) {
    for (std::size_t c = 0; c < k; ++c) {
      const double* a = cov.data() + c * dim * dim;
      for (std::size_t i = 0; i < dim; ++i) {
        for (std::size_t j = 0; j < i; ++j) {
          const double scale = std::sqrt(std::abs(a[i * dim + i] * a[j * dim + j]));
          if (!(std::abs(a[i * dim + j] - a[j * dim + i]) <= 1e-8 * scale)) {
            Fail(where, fmt::format("{}: component {} is not symmetric ([{}][{}] = {} vs [{}][{}] = {})", field, c, i,
                                    j, a[i * dim + j], j, i, a[j * dim + i]));
          }
        }
      }
    }
  }
  const std::size_t bad = FactorCovariances(cov, k, dim, type, factors);
  if (bad < k) Fail(where, fmt::format("{}: the covariance of component {} is not positive definite", field, bad));
}

void CheckModelShape(std::string_view where, const GaussianMixtureModel& m) {
  if (m.dim == 0 || m.n_components == 0) Fail(where, "the model is empty (dim or n_components 0)");
  const std::size_t stride = CovarianceStride(m.covariance, m.dim);
  if (m.weights.size() != m.n_components || m.means.size() != m.n_components * m.dim ||
      m.covariances.size() != m.n_components * stride) {
    Fail(where, fmt::format("inconsistent model: {} weights, {} means, {} covariance values for k = {}, dim = {} ({})",
                            m.weights.size(), m.means.size(), m.covariances.size(), m.n_components, m.dim,
                            CovarianceName(m.covariance)));
  }
}

/// The factors to use: the cached ones if their size fits, otherwise computed into `local`.
const std::vector<double>& ModelFactors(std::string_view where, const GaussianMixtureModel& m,
                                        std::vector<double>& local) {
  CheckModelShape(where, m);
  if (m.cholesky.size() == m.covariances.size()) return m.cholesky;
  const std::size_t bad = FactorCovariances(m.covariances, m.n_components, m.dim, m.covariance, local);
  if (bad < m.n_components) Fail(where, fmt::format("the covariance of component {} is not positive definite", bad));
  return local;
}

void CheckPoint(std::string_view where, const GaussianMixtureModel& m, std::span<const double> x) {
  if (x.size() != m.dim) Fail(where, fmt::format("x has {} values, the model has dim = {}", x.size(), m.dim));
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i])) Fail(where, fmt::format("x[{}] = {} is not finite", i, x[i]));
  }
}

void WeightedLogProbUnchecked(const GaussianMixtureModel& m, const std::vector<double>& factors, const double* x,
                              double* out, double* scratch) {
  const std::size_t stride = CovarianceStride(m.covariance, m.dim);
  for (std::size_t c = 0; c < m.n_components; ++c) {
    out[c] = std::log(m.weights[c]) +
             LogGaussian(x, m.means.data() + c * m.dim, factors.data() + c * stride, m.dim, m.covariance, scratch);
  }
}

// ---- JSON helpers

constexpr std::string_view kFromJson = "GaussianMixtureFromJson";

const json& Field(const json& j, const char* name) {
  const auto it = j.find(name);
  if (it == j.end()) Fail(kFromJson, fmt::format("missing field '{}'", name));
  return *it;
}

std::size_t GetSize(const json& j, const char* name) {
  const json& v = Field(j, name);
  if (!v.is_number_unsigned()) Fail(kFromJson, fmt::format("field '{}' must be a non-negative integer", name));
  return v.get<std::size_t>();
}

double GetDouble(const json& j, const char* name) {
  const json& v = Field(j, name);
  if (!v.is_number()) Fail(kFromJson, fmt::format("field '{}' must be a number", name));
  const double d = v.get<double>();
  if (!std::isfinite(d)) Fail(kFromJson, fmt::format("field '{}' = {} is not finite", name, d));
  return d;
}

std::vector<double> GetDoubles(const json& j, const char* name, std::size_t expected) {
  const json& a = Field(j, name);
  if (!a.is_array()) Fail(kFromJson, fmt::format("field '{}' must be an array", name));
  if (a.size() != expected)
    Fail(kFromJson, fmt::format("field '{}' has {} values, expected {}", name, a.size(), expected));
  std::vector<double> out(expected);
  for (std::size_t i = 0; i < expected; ++i) {
    if (!a[i].is_number()) Fail(kFromJson, fmt::format("field '{}'[{}] must be a number", name, i));
    out[i] = a[i].get<double>();
  }
  return out;
}

}  // namespace

// ---- model

void GaussianMixtureModel::UpdateCholesky() {
  constexpr std::string_view kWhere = "GaussianMixtureModel::UpdateCholesky";
  CheckModelShape(kWhere, *this);
  std::vector<double> f;
  const std::size_t bad = FactorCovariances(covariances, n_components, dim, covariance, f);
  if (bad < n_components) Fail(kWhere, fmt::format("the covariance of component {} is not positive definite", bad));
  cholesky = std::move(f);
}

void GaussianMixtureModel::WeightedLogProb(std::span<const double> x, std::span<double> out) const {
  constexpr std::string_view kWhere = "GaussianMixtureModel::WeightedLogProb";
  std::vector<double> local;
  const std::vector<double>& f = ModelFactors(kWhere, *this, local);
  CheckPoint(kWhere, *this, x);
  if (out.size() != n_components)
    Fail(kWhere, fmt::format("out has {} values, expected n_components = {}", out.size(), n_components));
  std::vector<double> scratch(dim);
  WeightedLogProbUnchecked(*this, f, x.data(), out.data(), scratch.data());
}

double GaussianMixtureModel::ScoreSample(std::span<const double> x) const {
  constexpr std::string_view kWhere = "GaussianMixtureModel::ScoreSample";
  std::vector<double> local;
  const std::vector<double>& f = ModelFactors(kWhere, *this, local);
  CheckPoint(kWhere, *this, x);
  std::vector<double> scratch(dim), a(n_components);
  WeightedLogProbUnchecked(*this, f, x.data(), a.data(), scratch.data());
  return LogSumExp(a);
}

double GaussianMixtureModel::Score(std::span<const double> X_row_major, std::size_t rows) const {
  constexpr std::string_view kWhere = "GaussianMixtureModel::Score";
  std::vector<double> local;
  const std::vector<double>& f = ModelFactors(kWhere, *this, local);
  CheckMatrix(kWhere, X_row_major, rows, dim);
  std::vector<double> scratch(dim), a(n_components);
  double total = 0.0;
  for (std::size_t r = 0; r < rows; ++r) {
    WeightedLogProbUnchecked(*this, f, X_row_major.data() + r * dim, a.data(), scratch.data());
    total += LogSumExp(a);
  }
  return total / static_cast<double>(rows);
}

void GaussianMixtureModel::PredictProba(std::span<const double> x, std::span<double> out) const {
  constexpr std::string_view kWhere = "GaussianMixtureModel::PredictProba";
  std::vector<double> local;
  const std::vector<double>& f = ModelFactors(kWhere, *this, local);
  CheckPoint(kWhere, *this, x);
  if (out.size() != n_components)
    Fail(kWhere, fmt::format("out has {} values, expected n_components = {}", out.size(), n_components));
  std::vector<double> scratch(dim);
  WeightedLogProbUnchecked(*this, f, x.data(), out.data(), scratch.data());
  const double lse = LogSumExp(out);
  for (double& v : out) v = std::exp(v - lse);
}

std::int32_t GaussianMixtureModel::Predict(std::span<const double> x) const {
  constexpr std::string_view kWhere = "GaussianMixtureModel::Predict";
  std::vector<double> local;
  const std::vector<double>& f = ModelFactors(kWhere, *this, local);
  CheckPoint(kWhere, *this, x);
  std::vector<double> scratch(dim), a(n_components);
  WeightedLogProbUnchecked(*this, f, x.data(), a.data(), scratch.data());
  std::size_t best = 0;
  for (std::size_t c = 1; c < n_components; ++c) {
    if (a[c] > a[best]) best = c;
  }
  return static_cast<std::int32_t>(best);
}

// ---- seeding and fit

std::vector<std::size_t> KMeansPlusPlusSeeds(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                             std::size_t k, std::uint64_t seed) {
  constexpr std::string_view kWhere = "KMeansPlusPlusSeeds";
  CheckMatrix(kWhere, X_row_major, rows, dim);
  if (k == 0) Fail(kWhere, "k must be > 0");
  if (k > rows) Fail(kWhere, fmt::format("k = {} exceeds rows = {}", k, rows));
  if (rows >= (std::size_t{1} << 32)) Fail(kWhere, fmt::format("rows = {} must be < 2^32", rows));
  return SeedsUnchecked(X_row_major, rows, dim, k, seed);
}

GaussianMixtureModel FitGaussianMixture(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                        const GaussianMixtureParams& params, const GaussianMixtureInit* init) {
  constexpr std::string_view kWhere = "FitGaussianMixture";
  CheckMatrix(kWhere, X_row_major, rows, dim);
  const std::size_t k = params.n_components;
  const CovarianceType type = params.covariance;
  if (type != CovarianceType::kFull && type != CovarianceType::kDiagonal) {
    Fail(kWhere, fmt::format("params.covariance = {} is not kFull or kDiagonal", static_cast<int>(type)));
  }
  if (k == 0) Fail(kWhere, "params.n_components must be > 0");
  if (k > rows) Fail(kWhere, fmt::format("params.n_components = {} exceeds rows = {}", k, rows));
  if (rows >= (std::size_t{1} << 32)) Fail(kWhere, fmt::format("rows = {} must be < 2^32", rows));
  if (!(params.reg_covar >= 0.0) || !std::isfinite(params.reg_covar)) {
    Fail(kWhere, fmt::format("params.reg_covar = {} must be finite and >= 0", params.reg_covar));
  }
  if (!(params.tol >= 0.0) || !std::isfinite(params.tol))
    Fail(kWhere, fmt::format("params.tol = {} must be finite and >= 0", params.tol));
  if (params.max_iter < 0) Fail(kWhere, fmt::format("params.max_iter = {} must be >= 0", params.max_iter));
  if (params.n_init < 1) Fail(kWhere, fmt::format("params.n_init = {} must be >= 1", params.n_init));

  const std::size_t stride = CovarianceStride(type, dim);
  bool all_given = false;
  std::vector<double> init_factors;
  if (init != nullptr) {
    const auto check_size = [&](std::string_view field, std::size_t got, std::size_t expected, std::string_view shape) {
      if (got != 0 && got != expected) {
        Fail(kWhere, fmt::format("init->{} has {} values, expected 0 or {} ({})", field, got, expected, shape));
      }
    };
    check_size("weights", init->weights.size(), k, "n_components");
    check_size("means", init->means.size(), k * dim, "n_components x dim");
    check_size("covariances", init->covariances.size(), k * stride,
               type == CovarianceType::kFull ? "n_components x dim x dim" : "n_components x dim");
    if (!init->weights.empty()) CheckWeights(kWhere, "init->weights", init->weights);
    CheckFinite(kWhere, "init->means", init->means);
    if (!init->covariances.empty())
      CheckCovariances(kWhere, "init->covariances", init->covariances, k, dim, type, init_factors);
    all_given = !init->weights.empty() && !init->means.empty() && !init->covariances.empty();
  }

  std::vector<double> resp(rows * k), scratch(dim);
  Mixture best;
  double best_bound = -kInf;
  bool have_best = false;
  bool best_converged = false;
  int best_iter = 0;
  const int starts = all_given ? 1 : params.n_init;
  // Start s seeds k-means++ with the s-th output of a generator seeded with params.seed (mixed
  // outputs: seeding with seed + s would give streams shifted by one draw).
  core::SplitMix64 start_seeds(params.seed);
  for (int s = 0; s < starts; ++s) {
    Mixture m;
    const std::uint64_t start_seed = start_seeds.Next();
    if (!all_given) m = SeededStart(X_row_major, rows, dim, params, start_seed);
    if (init != nullptr) {
      if (!init->weights.empty()) m.weights = init->weights;
      if (!init->means.empty()) m.means = init->means;
      if (!init->covariances.empty()) m.covariances = init->covariances;
    }
    const std::size_t bad_start = FactorCovariances(m.covariances, k, dim, type, m.factors);
    if (bad_start < k) {
      Fail(kWhere,
           fmt::format(
               "the starting covariance of component {} (start {}) is not positive definite with params.reg_covar = "
               "{}: fewer than dim + 1 = {} distinct rows are nearest to its seed",
               bad_start, s, params.reg_covar, dim + 1));
    }
    double bound = -kInf;
    bool converged = false;
    int iter = 0;
    if (params.max_iter == 0) {
      bound = EStep(X_row_major, rows, dim, k, type, m, resp, scratch);
    }
    for (int it = 1; it <= params.max_iter; ++it) {
      const double previous = bound;
      bound = EStep(X_row_major, rows, dim, k, type, m, resp, scratch);
      MStep(X_row_major, rows, dim, k, type, params.reg_covar, resp, m, scratch);
      const std::size_t bad = FactorCovariances(m.covariances, k, dim, type, m.factors);
      if (bad < k) {
        Fail(kWhere,
             fmt::format(
                 "the covariance of component {} is not positive definite after iteration {} (start {}) even with "
                 "params.reg_covar = {}: the component collapsed onto fewer than dim + 1 = {} distinct rows; "
                 "increase reg_covar",
                 bad, it, s, params.reg_covar, dim + 1));
      }
      iter = it;
      if (!std::isfinite(bound)) {
        Fail(kWhere, fmt::format("the log-likelihood is not finite ({}) at iteration {} (start {}): the data overflow",
                                 bound, it, s));
      }
      if (std::abs(bound - previous) < params.tol) {
        converged = true;
        break;
      }
    }
    if (!have_best || bound > best_bound) {
      have_best = true;
      best_bound = bound;
      best = std::move(m);
      best_converged = converged;
      best_iter = iter;
    }
  }

  GaussianMixtureModel model;
  model.dim = dim;
  model.n_components = k;
  model.covariance = type;
  model.weights = std::move(best.weights);
  model.means = std::move(best.means);
  model.covariances = std::move(best.covariances);
  model.cholesky = std::move(best.factors);
  model.converged = best_converged;
  model.n_iter = best_iter;
  model.lower_bound = best_bound;
  return model;
}

// ---- JSON

json GaussianMixtureToJson(const GaussianMixtureModel& m) {
  return json{{"type", "gaussian_mixture"},
              {"dim", m.dim},
              {"n_components", m.n_components},
              {"covariance", std::string(CovarianceName(m.covariance))},
              {"weights", m.weights},
              {"means", m.means},
              {"covariances", m.covariances},
              {"converged", m.converged},
              {"n_iter", m.n_iter},
              {"lower_bound", m.lower_bound}};
}

GaussianMixtureModel GaussianMixtureFromJson(const json& j) {
  if (!j.is_object()) Fail(kFromJson, "the payload is not a JSON object");
  const json& type = Field(j, "type");
  if (!type.is_string() || type.get<std::string>() != "gaussian_mixture") {
    Fail(kFromJson, fmt::format("field 'type' = {} is not \"gaussian_mixture\"", type.dump()));
  }
  GaussianMixtureModel m;
  m.dim = GetSize(j, "dim");
  m.n_components = GetSize(j, "n_components");
  if (m.dim == 0) Fail(kFromJson, "field 'dim' must be > 0");
  if (m.n_components == 0) Fail(kFromJson, "field 'n_components' must be > 0");
  const json& cov = Field(j, "covariance");
  if (cov == "full") {
    m.covariance = CovarianceType::kFull;
  } else if (cov == "diagonal") {
    m.covariance = CovarianceType::kDiagonal;
  } else {
    Fail(kFromJson, fmt::format("field 'covariance' = {} is not \"full\" or \"diagonal\"", cov.dump()));
  }
  m.weights = GetDoubles(j, "weights", m.n_components);
  m.means = GetDoubles(j, "means", m.n_components * m.dim);
  m.covariances = GetDoubles(j, "covariances", m.n_components * CovarianceStride(m.covariance, m.dim));
  CheckFinite(kFromJson, "field 'weights'", m.weights);
  CheckWeights(kFromJson, "field 'weights'", m.weights);
  CheckFinite(kFromJson, "field 'means'", m.means);
  CheckCovariances(kFromJson, "field 'covariances'", m.covariances, m.n_components, m.dim, m.covariance, m.cholesky);
  const json& conv = Field(j, "converged");
  if (!conv.is_boolean()) Fail(kFromJson, "field 'converged' must be true or false");
  m.converged = conv.get<bool>();
  const json& it = Field(j, "n_iter");
  if (!it.is_number_integer() || it.get<std::int64_t>() < 0 ||
      it.get<std::int64_t>() > std::numeric_limits<int>::max()) {
    Fail(kFromJson, "field 'n_iter' must be an integer in 0..INT_MAX");
  }
  m.n_iter = it.get<int>();
  m.lower_bound = GetDouble(j, "lower_bound");
  return m;
}

}  // namespace underfoot::models::train
