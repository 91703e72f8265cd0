#pragma once
/// The one check of a training set shared by every trainer and Classifier::Fit.
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace underfoot::models::train {

/// Checks a row-major training set of `rows` x `dim` values with one label per row. Throws
/// std::invalid_argument whose message starts with `where` and names the problem: rows or dim 0,
/// X size != rows * dim, y size != rows, num_classes 0, a non-finite value (with its row and
/// column), a label outside 0..num_classes-1 (with its row). A class without rows is allowed: each
/// model documents what it does with it (it is never predicted).
void ValidateFitInput(std::string_view where, std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                      std::span<const std::int32_t> y, std::size_t num_classes);

/// Mean and scale of column j of a row-major rows x dim matrix as scikit-learn's StandardScaler:
/// population variance; a column whose variance is within the rounding bound of the two-pass
/// algorithm (sklearn's _is_constant_feature) gets scale 1, and an exactly constant one its value
/// as the mean, so that it standardises to exactly 0. Used by every standardising model.
void ColumnStandardisation(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::size_t j,
                           double& mean, double& scale);

}  // namespace underfoot::models::train
