#include "underfoot/models/train/fit_input.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <stdexcept>

#include "underfoot/core/compensated_sum.hpp"

namespace underfoot::models::train {

void ValidateFitInput(std::string_view where, std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                      std::span<const std::int32_t> y, std::size_t num_classes) {
  if (rows == 0) throw std::invalid_argument(fmt::format("{}: no training rows", where));
  if (dim == 0) throw std::invalid_argument(fmt::format("{}: dim must be > 0", where));
  if (num_classes == 0) throw std::invalid_argument(fmt::format("{}: num_classes must be > 0", where));
  if (X_row_major.size() != rows * dim) {
    throw std::invalid_argument(fmt::format("{}: X has {} values, expected rows * dim = {} * {} = {}", where,
                                            X_row_major.size(), rows, dim, rows * dim));
  }
  if (y.size() != rows)
    throw std::invalid_argument(fmt::format("{}: y has {} labels, expected one per row ({})", where, y.size(), rows));
  for (std::size_t r = 0; r < rows; ++r) {
    const double* row = X_row_major.data() + r * dim;
    for (std::size_t j = 0; j < dim; ++j) {
      if (!std::isfinite(row[j])) {
        throw std::invalid_argument(fmt::format("{}: X[row {}, column {}] = {} is not finite", where, r, j, row[j]));
      }
    }
    if (y[r] < 0 || static_cast<std::size_t>(y[r]) >= num_classes) {
      throw std::invalid_argument(fmt::format("{}: y[row {}] = {} is out of 0..{}", where, r, y[r], num_classes - 1));
    }
  }
}

void ColumnStandardisation(std::span<const double> X, std::size_t rows, std::size_t dim, std::size_t j, double& mean,
                           double& scale) {
  const double first = X[j];
  bool constant = true;
  core::CompensatedSum sum;
  for (std::size_t i = 0; i < rows; ++i) {
    const double v = X[i * dim + j];
    constant = constant && v == first;
    sum.Add(v);
  }
  if (constant) {
    mean = first;
    scale = 1.0;
    return;
  }
  const double n = static_cast<double>(rows);
  mean = sum.Value() / n;
  core::CompensatedSum squares;
  for (std::size_t i = 0; i < rows; ++i) {
    const double d = X[i * dim + j] - mean;
    squares.Add(d * d);
  }
  const double var = squares.Value() / n;
  constexpr double kEps = std::numeric_limits<double>::epsilon();
  const double bound = n * kEps * var + (n * mean * kEps) * (n * mean * kEps);
  scale = std::sqrt(var);
  if (var <= bound || !(scale > 0.0) || !std::isfinite(scale)) scale = 1.0;
}

}  // namespace underfoot::models::train
