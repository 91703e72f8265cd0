#include "underfoot/models/train/fit_input.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace underfoot::models::train {

void ValidateFitInput(std::string_view where, std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                      std::span<const std::int32_t> y, std::size_t num_classes) {
  if (rows == 0) throw std::invalid_argument(fmt::format("{}: no training rows", where));
  if (dim == 0) throw std::invalid_argument(fmt::format("{}: dim must be > 0", where));
  if (num_classes == 0) throw std::invalid_argument(fmt::format("{}: num_classes must be > 0", where));
  if (X_row_major.size() != rows * dim) {
    throw std::invalid_argument(
        fmt::format("{}: X has {} values, expected rows * dim = {} * {} = {}", where, X_row_major.size(), rows, dim, rows * dim));
  }
  if (y.size() != rows) throw std::invalid_argument(fmt::format("{}: y has {} labels, expected one per row ({})", where, y.size(), rows));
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

}  // namespace underfoot::models::train
