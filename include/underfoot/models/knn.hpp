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
#include <cstring>
#include <span>

#include "underfoot/core/expected.hpp"

/// On x86-64 Linux hosts the neighbour search (with its distance kernels inlined) is compiled twice, for AVX2+FMA (x86-64-v3) and for
/// the baseline, and the loader picks the one the CPU supports (GCC function multi-versioning).
/// Elsewhere (the microcontroller) they are compiled once for the target.
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__clang__)
#define UNDERFOOT_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define UNDERFOOT_SIMD_CLONES
#endif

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

namespace detail {

/// Eight interleaved partial sums of squared differences as two 4-lane vectors (GCC/Clang vector
/// extensions: AVX2 lanes where available, plain scalar code on a microcontroller). Lane l of acc0
/// sums elements j = 8i + l, of acc1 elements j = 8i + 4 + l.
using Lanes = double __attribute__((vector_size(32)));

// Vectors travel by reference only: passing them by value would depend on the -m flags (psabi).
inline void AccumulateSquaredDiff(Lanes& acc0, Lanes& acc1, const double* a, const double* b) {
  Lanes a0, a1, b0, b1;
  std::memcpy(&a0, a, sizeof a0);
  std::memcpy(&a1, a + 4, sizeof a1);
  std::memcpy(&b0, b, sizeof b0);
  std::memcpy(&b1, b + 4, sizeof b1);
  const Lanes d0 = a0 - b0, d1 = a1 - b1;
  acc0 += d0 * d0;
  acc1 += d1 * d1;
}

inline double SumLanes(const Lanes& acc0, const Lanes& acc1, const double* a, const double* b, std::size_t j,
                       std::size_t dim) {
  const Lanes acc = acc0 + acc1;
  double s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
  for (; j < dim; ++j) {
    const double d = a[j] - b[j];
    s += d * d;
  }
  return s;
}

}  // namespace detail

/// Squared Euclidean distance between two dim-vectors.
inline double SquaredDistance(const double* a, const double* b, std::size_t dim) {
  detail::Lanes acc0 = {0, 0, 0, 0}, acc1 = {0, 0, 0, 0};
  std::size_t j = 0;
  for (; j + 8 <= dim; j += 8) {
    detail::AccumulateSquaredDiff(acc0, acc1, a + j, b + j);
  }
  return detail::SumLanes(acc0, acc1, a, b, j, dim);
}

/// SquaredDistance of four rows at once (rows a, a + stride, ...) against b, each summed exactly as
/// SquaredDistance sums it; four independent chains keep the floating-point units busy.
inline void SquaredDistance4(const double* a, std::size_t stride, const double* b, std::size_t dim, double* out) {
  detail::Lanes p0 = {0, 0, 0, 0}, q0 = {0, 0, 0, 0}, p1 = {0, 0, 0, 0}, q1 = {0, 0, 0, 0};
  detail::Lanes p2 = {0, 0, 0, 0}, q2 = {0, 0, 0, 0}, p3 = {0, 0, 0, 0}, q3 = {0, 0, 0, 0};
  const double* a1 = a + stride;
  const double* a2 = a1 + stride;
  const double* a3 = a2 + stride;
  std::size_t j = 0;
  for (; j + 8 <= dim; j += 8) {
    detail::AccumulateSquaredDiff(p0, q0, a + j, b + j);
    detail::AccumulateSquaredDiff(p1, q1, a1 + j, b + j);
    detail::AccumulateSquaredDiff(p2, q2, a2 + j, b + j);
    detail::AccumulateSquaredDiff(p3, q3, a3 + j, b + j);
  }
  out[0] = detail::SumLanes(p0, q0, a, b, j, dim);
  out[1] = detail::SumLanes(p1, q1, a1, b, j, dim);
  out[2] = detail::SumLanes(p2, q2, a2, b, j, dim);
  out[3] = detail::SumLanes(p3, q3, a3, b, j, dim);
}

struct Neighbour {
  double squared_distance;
  std::size_t row;
};

/// The k nearest rows to x, nearest first, written into out[0..k). Requires 1 <= k <= min(kMaxK, rows).
/// (Early abandoning of far rows was measured slower here: its branch is unpredictable.)
UNDERFOOT_SIMD_CLONES inline void KNearest(const KnnModelView& m, std::size_t k, std::span<const double> x,
                                           std::span<Neighbour> out) {
  assert(k >= 1 && k <= kMaxK && k <= m.rows() && out.size() >= k && x.size() == m.dim);
  std::size_t filled = 0;
  const auto offer = [&](double d2, std::size_t r) {
    if (filled == k && !(d2 < out[k - 1].squared_distance)) return;  // ties keep the earlier row
    std::size_t pos = filled < k ? filled++ : k - 1;
    while (pos > 0 && d2 < out[pos - 1].squared_distance) {
      out[pos] = out[pos - 1];
      --pos;
    }
    out[pos] = Neighbour{d2, r};
  };
  const std::size_t rows = m.rows();
  std::size_t r = 0;
  double d4[4];
  for (; r + 4 <= rows; r += 4) {
    SquaredDistance4(m.features.data() + r * m.dim, m.dim, x.data(), m.dim, d4);
    for (std::size_t q = 0; q < 4; ++q) offer(d4[q], r + q);
  }
  for (; r < rows; ++r) offer(SquaredDistance(m.features.data() + r * m.dim, x.data(), m.dim), r);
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
