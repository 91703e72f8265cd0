#pragma once
/// Builds the integer filter of a kNN model (models/knn_filter.hpp, issue 26) on the host.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "underfoot/models/knn.hpp"
#include "underfoot/models/knn_filter.hpp"

namespace underfoot::models::train {

/// The owning arrays behind a KnnFilterView.
struct KnnFilterStorage {
  std::vector<std::int16_t> blocks;
  std::vector<double> centre;
  double scale = 0, row_residual = 0;
  std::int32_t q_max = 0;
  std::size_t rows = 0, dim = 0;
  [[nodiscard]] KnnFilterView View() const { return {blocks, centre, scale, row_residual, q_max, rows, dim}; }
};

/// The filter of m (validated): centre = the middle of each feature's range, one scale for all
/// features (the widest half-range / Q), Q = min(16383, floor(sqrt((2^31 - 1) / dim) / 2)). None when
/// m holds a value beyond kKnnFilterMaxValue or a non-finite one, or dim > 1024.
template <class T>
std::optional<KnnFilterStorage> BuildKnnFilter(const BasicKnnModelView<T>& m);

}  // namespace underfoot::models::train
