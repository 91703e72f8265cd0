#pragma once
/// k-nearest-neighbour inference with Euclidean distance over a plain-data model, heap-free.
///
/// Neighbours are ordered by (squared distance, training row): equal distances go to the earlier
/// row. The class is the one with the most of the k votes; a tie between classes goes to the
/// smallest class index, as scikit-learn's KNeighborsClassifier (uniform weights, argmax of the
/// vote shares) does. Probabilities are the vote shares votes_c / k (scikit-learn predict_proba).
/// Online recognition in the foot-force method is this same function with k = 1 over one
/// reference pattern per class.
#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

/// Largest k supported without allocation.
inline constexpr std::size_t kMaxK = 64;
/// Largest number of classes supported without allocation.
inline constexpr std::size_t kMaxClasses = 32;

/// A kNN model as plain numbers: `rows` training vectors of `dim` values (row-major) and labels.
struct KnnModelView {
  std::span<const double> features;
  std::span<const std::int32_t> labels;
  std::size_t dim = 0;
  std::size_t num_classes = 0;

  [[nodiscard]] std::size_t rows() const { return labels.size(); }
};

/// Checks a model view once, so that prediction can run unchecked.
inline core::Expected<KnnModelView> ValidateKnnModel(const KnnModelView& m) {
  if (m.dim == 0) return core::Error{"kNN model: dim must be > 0"};
  if (m.num_classes == 0 || m.num_classes > kMaxClasses) return core::Error{"kNN model: num_classes must be in 1..kMaxClasses"};
  if (m.labels.empty()) return core::Error{"kNN model: no training rows"};
  if (m.features.size() != m.labels.size() * m.dim) return core::Error{"kNN model: features size != rows * dim"};
  for (const std::int32_t y : m.labels) {
    if (y < 0 || static_cast<std::size_t>(y) >= m.num_classes) return core::Error{"kNN model: label out of 0..num_classes-1"};
  }
  return m;
}

/// Squared Euclidean distance between two dim-vectors.
inline double SquaredDistance(const double* a, const double* b, std::size_t dim) {
  double s = 0.0;
  for (std::size_t j = 0; j < dim; ++j) {
    const double diff = a[j] - b[j];
    s += diff * diff;
  }
  return s;
}

struct Neighbour {
  double squared_distance;
  std::size_t row;
};

/// The k nearest rows to x, nearest first, written into out[0..k). Requires 1 <= k <= min(kMaxK, rows).
inline void KNearest(const KnnModelView& m, std::size_t k, std::span<const double> x, std::span<Neighbour> out) {
  assert(k >= 1 && k <= kMaxK && k <= m.rows() && out.size() >= k && x.size() == m.dim);
  std::size_t filled = 0;
  const double* row_ptr = m.features.data();
  for (std::size_t r = 0; r < m.rows(); ++r, row_ptr += m.dim) {
    const double d2 = SquaredDistance(row_ptr, x.data(), m.dim);
    if (filled == k && !(d2 < out[k - 1].squared_distance)) continue;  // ties keep the earlier row
    std::size_t pos = filled < k ? filled++ : k - 1;
    while (pos > 0 && d2 < out[pos - 1].squared_distance) {
      out[pos] = out[pos - 1];
      --pos;
    }
    out[pos] = Neighbour{d2, r};
  }
}

/// Predicts the class of x and writes the vote shares (num_classes values) into proba.
inline std::int32_t KnnPredictProba(const KnnModelView& m, std::size_t k, std::span<const double> x,
                                    std::span<double> proba) {
  assert(proba.size() >= m.num_classes);
  std::array<Neighbour, kMaxK> nn{};
  KNearest(m, k, x, nn);
  std::array<std::uint32_t, kMaxClasses> votes{};
  for (std::size_t i = 0; i < k; ++i) ++votes[static_cast<std::size_t>(m.labels[nn[i].row])];
  std::int32_t best = 0;
  for (std::size_t c = 0; c < m.num_classes; ++c) {
    proba[c] = static_cast<double>(votes[c]) / static_cast<double>(k);
    if (votes[c] > votes[static_cast<std::size_t>(best)]) best = static_cast<std::int32_t>(c);
  }
  return best;
}

}  // namespace underfoot::models
