#include "underfoot/models/train/knn_filter_build.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace underfoot::models::train {

template <class T>
std::optional<KnnFilterStorage> BuildKnnFilter(const BasicKnnModelView<T>& m) {
  const std::size_t rows = m.rows(), dim = m.dim;
  if (rows == 0 || dim == 0 || dim > 1024) return std::nullopt;
  std::vector<double> lo(dim, std::numeric_limits<double>::infinity()),
      hi(dim, -std::numeric_limits<double>::infinity());
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t j = 0; j < dim; ++j) {
      const auto v = static_cast<double>(m.features[r * dim + j]);
      if (!(std::fabs(v) <= kKnnFilterMaxValue<T>)) return std::nullopt;
      lo[j] = std::min(lo[j], v);
      hi[j] = std::max(hi[j], v);
    }
  }
  KnnFilterStorage f;
  f.rows = rows;
  f.dim = dim;
  f.q_max = static_cast<std::int32_t>(
      std::min<double>(kKnnFilterMaxQ, std::floor(std::sqrt(2147483647.0 / static_cast<double>(dim)) / 2.0)));
  if (f.q_max < 1) return std::nullopt;
  f.centre.resize(dim);
  double half = 0.0;
  for (std::size_t j = 0; j < dim; ++j) {
    f.centre[j] = lo[j] + (hi[j] - lo[j]) / 2.0;
    half = std::max({half, hi[j] - f.centre[j], f.centre[j] - lo[j]});
  }
  f.scale = half > 0.0 ? half / static_cast<double>(f.q_max) : 1.0;
  const std::size_t pairs = (dim + 1) / 2;
  const std::size_t blocks = (rows + kKnnFilterLanes - 1) / kKnnFilterLanes;
  f.blocks.assign(blocks * pairs * 2 * kKnnFilterLanes, 0);
  const double u = std::numeric_limits<double>::epsilon() / 2;
  const auto qmax = static_cast<double>(f.q_max);
  for (std::size_t r = 0; r < rows; ++r) {
    double res2 = 0.0;
    for (std::size_t j = 0; j < dim; ++j) {
      const auto v = static_cast<double>(m.features[r * dim + j]);
      const double q = std::clamp(std::nearbyint((v - f.centre[j]) / f.scale), -qmax, qmax);
      const double c = f.centre[j] + f.scale * q;
      // |v - c| and the rounding of c's and the difference's own computation.
      const double e = std::fabs(v - c) + 4.0 * u * (std::fabs(v) + std::fabs(c) + std::fabs(f.centre[j]));
      res2 += e * e;
      const std::size_t b = r / kKnnFilterLanes, lane = r % kKnnFilterLanes;
      f.blocks[(b * pairs + j / 2) * 2 * kKnnFilterLanes + 2 * lane + j % 2] = static_cast<std::int16_t>(q);
    }
    f.row_residual = std::max(f.row_residual, std::sqrt(res2));
  }
  f.row_residual *= 1.0 + 1e-9;
  return f;
}

template std::optional<KnnFilterStorage> BuildKnnFilter<double>(const BasicKnnModelView<double>&);
template std::optional<KnnFilterStorage> BuildKnnFilter<float>(const BasicKnnModelView<float>&);

}  // namespace underfoot::models::train
