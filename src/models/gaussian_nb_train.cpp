#include "underfoot/models/train/gaussian_nb_train.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::models::train {
namespace {

constexpr std::string_view kWhere = "TrainGaussianNb";

/// Neumaier's compensated sum.
struct Sum {
  double s = 0.0, c = 0.0;
  void Add(double v) {
    const double t = s + v;
    c += std::abs(s) >= std::abs(v) ? (s - t) + v : (v - t) + s;
    s = t;
  }
  [[nodiscard]] double Value() const { return s + c; }
};

}  // namespace

GaussianNbModel TrainGaussianNb(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                std::span<const std::int32_t> y, std::size_t num_classes,
                                const GaussianNbParams& params) {
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  if (!(params.var_smoothing >= 0.0) || !std::isfinite(params.var_smoothing)) {
    throw std::invalid_argument(
        fmt::format("{}: var_smoothing = {} must be finite and >= 0", kWhere, params.var_smoothing));
  }
  const double* X = X_row_major.data();
  // epsilon = var_smoothing * max_j Var(X_j) over all rows.
  double max_var = 0.0;
  for (std::size_t j = 0; j < dim; ++j) {
    Sum s;
    for (std::size_t i = 0; i < rows; ++i) s.Add(X[i * dim + j]);
    const double mu = s.Value() / static_cast<double>(rows);
    Sum q;
    for (std::size_t i = 0; i < rows; ++i) {
      const double d = X[i * dim + j] - mu;
      q.Add(d * d);
    }
    max_var = std::max(max_var, q.Value() / static_cast<double>(rows));
  }
  const double epsilon = params.var_smoothing * max_var;

  GaussianNbModel m;
  m.dim = dim;
  m.prior.assign(num_classes, 0.0);
  m.mean.assign(num_classes * dim, 0.0);
  m.var.assign(num_classes * dim, 0.0);
  std::vector<std::size_t> count(num_classes, 0);
  for (std::size_t i = 0; i < rows; ++i) ++count[static_cast<std::size_t>(y[i])];
  std::vector<Sum> sums(num_classes * dim);
  for (std::size_t i = 0; i < rows; ++i) {
    const std::size_t c = static_cast<std::size_t>(y[i]);
    for (std::size_t j = 0; j < dim; ++j) sums[c * dim + j].Add(X[i * dim + j]);
  }
  for (std::size_t c = 0; c < num_classes; ++c) {
    for (std::size_t j = 0; j < dim; ++j) {
      m.mean[c * dim + j] = count[c] > 0 ? sums[c * dim + j].Value() / static_cast<double>(count[c]) : 0.0;
      sums[c * dim + j] = Sum{};
    }
  }
  for (std::size_t i = 0; i < rows; ++i) {
    const std::size_t c = static_cast<std::size_t>(y[i]);
    for (std::size_t j = 0; j < dim; ++j) {
      const double d = X[i * dim + j] - m.mean[c * dim + j];
      sums[c * dim + j].Add(d * d);
    }
  }
  for (std::size_t c = 0; c < num_classes; ++c) {
    m.prior[c] = static_cast<double>(count[c]) / static_cast<double>(rows);
    for (std::size_t j = 0; j < dim; ++j) {
      const double v = count[c] > 0 ? sums[c * dim + j].Value() / static_cast<double>(count[c]) + epsilon : 1.0;
      if (!(v > 0.0)) {
        throw std::invalid_argument(fmt::format(
            "{}: variance of feature {} in class {} is 0 even after smoothing (epsilon = {} * largest feature "
            "variance {}): every feature is constant or var_smoothing is 0",
            kWhere, j, c, params.var_smoothing, max_var));
      }
      m.var[c * dim + j] = v;
    }
  }
  return m;
}

}  // namespace underfoot::models::train
