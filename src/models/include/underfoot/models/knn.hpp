#pragma once
/// k-nearest-neighbour inference with Euclidean distance over a plain-data model, heap-free.
///
/// Neighbours are ordered by (squared distance, training row): equal distances go to the earlier
/// row. The class is the one with the most of the k votes; a tie between classes goes to the
/// smallest class index, as scikit-learn's KNeighborsClassifier (uniform weights, argmax of the
/// vote shares) does. Probabilities are the vote shares votes_c / k (scikit-learn predict_proba).
/// Online recognition in the foot-force method is this same function with k = 1 over one
/// reference pattern per class.
///
/// The scalar type T of features and queries is double (bit-for-bit scikit-learn parity, the host
/// default) or float (half the memory traffic and twice the SIMD lanes; the only precision with a
/// hardware FPU on a Cortex-M4F). Distances are accumulated in T.
#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"

/// On x86-64 Linux hosts the neighbour search (with its distance kernels inlined) is compiled twice, for AVX2+FMA
/// (x86-64-v3) and for the baseline, and the loader picks the one the CPU supports (GCC function multi-versioning).
/// Elsewhere (the microcontroller) they are compiled once for the target.
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__clang__)
#define UNDERFOOT_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define UNDERFOOT_SIMD_CLONES
#endif

/// The distance kernels are forced inline so that they are compiled inside each KNearest clone
/// (a kernel left out of line would run the baseline instruction set).
#if defined(__GNUC__)
#define UNDERFOOT_ALWAYS_INLINE __attribute__((always_inline))
#else
#define UNDERFOOT_ALWAYS_INLINE
#endif

namespace underfoot::models {

/// Largest k supported without allocation.
inline constexpr std::size_t kMaxK = 64;
/// Largest number of classes supported without allocation.
inline constexpr std::size_t kMaxClasses = 32;

/// A kNN model as plain numbers: `rows` training vectors of `dim` values (row-major) and labels.
template <class T>
struct BasicKnnModelView {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>, "kNN features are double or float");
  std::span<const T> features;
  std::span<const std::int32_t> labels;
  std::size_t dim = 0;
  std::size_t num_classes = 0;

  [[nodiscard]] std::size_t rows() const { return labels.size(); }
};
using KnnModelView = BasicKnnModelView<double>;
using KnnModelViewF32 = BasicKnnModelView<float>;

/// Checks a model view once, so that prediction can run unchecked.
template <class T>
core::Expected<BasicKnnModelView<T>> ValidateKnnModel(const BasicKnnModelView<T>& m) {
  if (m.dim == 0) return core::Error{"kNN model: dim must be > 0"};
  if (m.num_classes == 0 || m.num_classes > kMaxClasses)
    return core::Error{"kNN model: num_classes must be in 1..kMaxClasses"};
  if (m.labels.empty()) return core::Error{"kNN model: no training rows"};
  if (m.features.size() != m.labels.size() * m.dim) return core::Error{"kNN model: features size != rows * dim"};
  for (const std::int32_t y : m.labels) {
    if (y < 0 || static_cast<std::size_t>(y) >= m.num_classes)
      return core::Error{"kNN model: label out of 0..num_classes-1"};
  }
  return m;
}

namespace detail {

/// 32-byte vectors of T (GCC/Clang vector extensions: AVX2 lanes where available, plain scalar code
/// on a microcontroller): 4 doubles or 8 floats.
template <class T>
struct LanesOf;
template <>
struct LanesOf<double> {
  typedef double type __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute placement
  static constexpr std::size_t kCount = 4;
};
template <>
struct LanesOf<float> {
  typedef float type __attribute__((vector_size(32)));  // NOLINT(modernize-use-using): attribute placement
  static constexpr std::size_t kCount = 8;
};
template <class T>
using Lanes = typename LanesOf<T>::type;

// Vectors travel by reference only: passing them by value would depend on the -m flags (psabi).
template <class T>
UNDERFOOT_ALWAYS_INLINE inline void AccumulateOne(Lanes<T>& acc, const T* a, const T* b) {
  Lanes<T> va, vb;
  std::memcpy(&va, a, sizeof va);
  std::memcpy(&vb, b, sizeof vb);
  const Lanes<T> d = va - vb;
  acc += d * d;
}

// The same update with the query's vector already loaded (shared by the rows of a block).
template <class T>
UNDERFOOT_ALWAYS_INLINE inline void AccumulateLoaded(Lanes<T>& acc, const T* a, const Lanes<T>& vb) {
  Lanes<T> va;
  std::memcpy(&va, a, sizeof va);
  const Lanes<T> d = va - vb;
  acc += d * d;
}

/// The one summation order of every distance: elements 2L i + l go to lane l of acc0, 2L i + L + l
/// to lane l of acc1 (L lanes), one more vector into acc0 if it fits, the scalar rest last; then a
/// fixed pairwise reduction of the lanes.
template <class T>
UNDERFOOT_ALWAYS_INLINE inline T FinishDistance(Lanes<T>& acc0, const Lanes<T>& acc1, const T* a, const T* b,
                                                std::size_t j, std::size_t dim) {
  constexpr std::size_t kL = LanesOf<T>::kCount;
  if (j + kL <= dim) {
    AccumulateOne<T>(acc0, a + j, b + j);
    j += kL;
  }
  const Lanes<T> acc = acc0 + acc1;
  T lane[kL];
  std::memcpy(lane, &acc, sizeof lane);
  for (std::size_t width = kL / 2; width >= 1; width /= 2) {
    for (std::size_t i = 0; i < width; ++i) lane[i] = lane[2 * i] + lane[2 * i + 1];
  }
  T s = lane[0];
  for (; j < dim; ++j) {
    const T d = a[j] - b[j];
    s += d * d;
  }
  return s;
}

/// The lane reduction of FinishDistance for four rows at once, as a transposition by shuffles:
/// out[r] = ((l0 + l1) + (l2 + l3)) of row r (doubles), or the same pairwise tree over 8 lanes
/// (floats) - bit for bit the single-row result, without a store and reload per row.
UNDERFOOT_ALWAYS_INLINE inline void ReduceFourRows(const Lanes<double>& a, const Lanes<double>& b,
                                                   const Lanes<double>& c, const Lanes<double>& d, Lanes<double>& out) {
  const Lanes<double> ab = __builtin_shufflevector(a, b, 0, 4, 2, 6) + __builtin_shufflevector(a, b, 1, 5, 3, 7);
  const Lanes<double> cd = __builtin_shufflevector(c, d, 0, 4, 2, 6) + __builtin_shufflevector(c, d, 1, 5, 3, 7);
  out = __builtin_shufflevector(ab, cd, 0, 1, 4, 5) + __builtin_shufflevector(ab, cd, 2, 3, 6, 7);
}
UNDERFOOT_ALWAYS_INLINE inline void ReduceFourRows(const Lanes<float>& a, const Lanes<float>& b, const Lanes<float>& c,
                                                   const Lanes<float>& d, Lanes<float>& out) {
  const Lanes<float> ab = __builtin_shufflevector(a, b, 0, 2, 4, 6, 8, 10, 12, 14) +
                          __builtin_shufflevector(a, b, 1, 3, 5, 7, 9, 11, 13, 15);  // a01 a23 a45 a67 b01 ..
  const Lanes<float> cd = __builtin_shufflevector(c, d, 0, 2, 4, 6, 8, 10, 12, 14) +
                          __builtin_shufflevector(c, d, 1, 3, 5, 7, 9, 11, 13, 15);
  const Lanes<float> u = __builtin_shufflevector(ab, cd, 0, 2, 4, 6, 8, 10, 12, 14) +
                         __builtin_shufflevector(ab, cd, 1, 3, 5, 7, 9, 11, 13, 15);  // a0-3 a4-7 b0-3 ..
  out = __builtin_shufflevector(u, u, 0, 2, 4, 6, 0, 2, 4, 6) + __builtin_shufflevector(u, u, 1, 3, 5, 7, 1, 3, 5, 7);
}

}  // namespace detail

/// Squared Euclidean distance between two dim-vectors.
template <class T>
UNDERFOOT_ALWAYS_INLINE inline T SquaredDistance(const T* a, const T* b, std::size_t dim) {
  constexpr std::size_t kL = detail::LanesOf<T>::kCount;
  detail::Lanes<T> acc0 = {}, acc1 = {};
  std::size_t j = 0;
  for (; j + 2 * kL <= dim; j += 2 * kL) {
    detail::AccumulateOne<T>(acc0, a + j, b + j);
    detail::AccumulateOne<T>(acc1, a + j + kL, b + j + kL);
  }
  return detail::FinishDistance<T>(acc0, acc1, a, b, j, dim);
}

namespace detail {
/// 64-byte vectors of T: the two accumulators acc0 and acc1 of the one summation order side by side
/// (elements 2L i .. 2L i + 2L - 1 of a row, L lanes each), so one AVX-512 operation does the work of
/// two 32-byte ones on the same lanes: the same operations on the same numbers, bit for bit (on a
/// target without 64-byte registers the compiler splits them back into the 32-byte or smaller ones).
template <class T>
struct WideLanesOf;
template <>
struct WideLanesOf<double> {
  typedef double type __attribute__((vector_size(64)));  // NOLINT(modernize-use-using): attribute placement
};
template <>
struct WideLanesOf<float> {
  typedef float type __attribute__((vector_size(64)));  // NOLINT(modernize-use-using): attribute placement
};
template <class T>
using WideLanes = typename WideLanesOf<T>::type;

template <class T>
UNDERFOOT_ALWAYS_INLINE inline void AccumulateWide(WideLanes<T>& acc, const T* a, const WideLanes<T>& vb) {
  WideLanes<T> va;
  std::memcpy(&va, a, sizeof va);
  const WideLanes<T> d = va - vb;
  acc += d * d;
}

/// acc0 + acc1 of a wide accumulator, after `extra` (the one more vector of FinishDistance, or zero
/// lanes) has gone into acc0: FinishDistance's order.
UNDERFOOT_ALWAYS_INLINE inline void FoldWide(const WideLanes<double>& w, const Lanes<double>& extra,
                                             Lanes<double>& out) {
  const Lanes<double> lo = __builtin_shufflevector(w, w, 0, 1, 2, 3) + extra;
  out = lo + __builtin_shufflevector(w, w, 4, 5, 6, 7);
}
UNDERFOOT_ALWAYS_INLINE inline void FoldWide(const WideLanes<float>& w, const Lanes<float>& extra, Lanes<float>& out) {
  const Lanes<float> lo = __builtin_shufflevector(w, w, 0, 1, 2, 3, 4, 5, 6, 7) + extra;
  out = lo + __builtin_shufflevector(w, w, 8, 9, 10, 11, 12, 13, 14, 15);
}
}  // namespace detail

/// SquaredDistance of four rows at once (rows a, a + stride, ...) against b, each summed exactly as
/// SquaredDistance sums it (acc0 and acc1 side by side in one 64-byte vector); four independent
/// chains keep the floating-point units busy.
template <class T>
UNDERFOOT_ALWAYS_INLINE inline void SquaredDistance4(const T* a, std::size_t stride, const T* b, std::size_t dim,
                                                     T* out) {
  constexpr std::size_t kL = detail::LanesOf<T>::kCount;
  detail::WideLanes<T> w0 = {}, w1 = {}, w2 = {}, w3 = {};
  const T* a1 = a + stride;
  const T* a2 = a1 + stride;
  const T* a3 = a2 + stride;
  std::size_t j = 0;
  for (; j + 2 * kL <= dim; j += 2 * kL) {
    detail::WideLanes<T> vb;
    std::memcpy(&vb, b + j, sizeof vb);
    detail::AccumulateWide<T>(w0, a + j, vb);
    detail::AccumulateWide<T>(w1, a1 + j, vb);
    detail::AccumulateWide<T>(w2, a2 + j, vb);
    detail::AccumulateWide<T>(w3, a3 + j, vb);
  }
  // The rest exactly as FinishDistance does it: one more vector into acc0 if it fits, acc0 + acc1,
  // the pairwise reduction, the scalar tail.
  detail::Lanes<T> e0 = {}, e1 = {}, e2 = {}, e3 = {};
  if (j + kL <= dim) {
    detail::AccumulateOne<T>(e0, a + j, b + j);
    detail::AccumulateOne<T>(e1, a1 + j, b + j);
    detail::AccumulateOne<T>(e2, a2 + j, b + j);
    detail::AccumulateOne<T>(e3, a3 + j, b + j);
    j += kL;
  }
  detail::Lanes<T> s0, s1, s2, s3, sums;
  detail::FoldWide(w0, e0, s0);
  detail::FoldWide(w1, e1, s1);
  detail::FoldWide(w2, e2, s2);
  detail::FoldWide(w3, e3, s3);
  detail::ReduceFourRows(s0, s1, s2, s3, sums);
  const T* rows[4] = {a, a1, a2, a3};
  for (std::size_t r = 0; r < 4; ++r) {
    T s = sums[r];
    for (std::size_t t = j; t < dim; ++t) {
      const T diff = rows[r][t] - b[t];
      s += diff * diff;
    }
    out[r] = s;
  }
}

namespace detail {
/// SquaredDistance with plain loops over arrays of lanes instead of vector registers: the same
/// operations in the same order (lane l of acc0 sums elements 2L i + l, ...; the same pairwise
/// reduction and scalar tail), so bit for bit the same value (a test), in a fraction of the code
/// where the target has no 32-byte vectors (a microcontroller: the vector code is emulated lane by
/// lane with the accumulators spilled).
template <class T>
inline T SquaredDistanceLaneLoops(const T* a, const T* b, std::size_t dim) {
  constexpr std::size_t kL = LanesOf<T>::kCount;
  T acc0[kL] = {}, acc1[kL] = {};
  std::size_t j = 0;
  for (; j + 2 * kL <= dim; j += 2 * kL) {
    for (std::size_t l = 0; l < kL; ++l) {
      const T d0 = a[j + l] - b[j + l];
      acc0[l] += d0 * d0;
      const T d1 = a[j + kL + l] - b[j + kL + l];
      acc1[l] += d1 * d1;
    }
  }
  if (j + kL <= dim) {
    for (std::size_t l = 0; l < kL; ++l) {
      const T d0 = a[j + l] - b[j + l];
      acc0[l] += d0 * d0;
    }
    j += kL;
  }
  T lane[kL];
  for (std::size_t l = 0; l < kL; ++l) lane[l] = acc0[l] + acc1[l];
  for (std::size_t width = kL / 2; width >= 1; width /= 2) {
    for (std::size_t i = 0; i < width; ++i) lane[i] = lane[2 * i] + lane[2 * i + 1];
  }
  T s = lane[0];
  for (; j < dim; ++j) {
    const T d = a[j] - b[j];
    s += d * d;
  }
  return s;
}
}  // namespace detail

template <class T>
struct BasicNeighbour {
  T squared_distance;
  std::size_t row;
};
using Neighbour = BasicNeighbour<double>;

namespace detail {

// Row r at squared distance d2 enters the sorted list out[0..filled) of at most k neighbours if
// it is nearer than the worst; ties keep the earlier row.
template <class T>
UNDERFOOT_ALWAYS_INLINE inline void OfferNeighbour(std::span<BasicNeighbour<T>> out, std::size_t k, std::size_t& filled,
                                                   T d2, std::size_t r) {
  if (filled == k && !(d2 < out[k - 1].squared_distance)) return;
  std::size_t pos = filled < k ? filled++ : k - 1;
  while (pos > 0 && d2 < out[pos - 1].squared_distance) {
    out[pos] = out[pos - 1];
    --pos;
  }
  out[pos] = BasicNeighbour<T>{d2, r};
}

// The neighbour search for a given dim; forced inline so that a constant dim specialises it.
template <class T>
UNDERFOOT_ALWAYS_INLINE inline void KNearestDim(const BasicKnnModelView<T>& m, std::size_t k, const T* x,
                                                std::span<BasicNeighbour<T>> out, std::size_t dim) {
  std::size_t filled = 0;
  const auto offer = [&](T d2, std::size_t r) { OfferNeighbour<T>(out, k, filled, d2, r); };
  const std::size_t rows = m.rows();
  const T* features = m.features.data();
  std::size_t r = 0;
  T d4[4];
  for (; r + 4 <= rows; r += 4) {
    SquaredDistance4<T>(features + r * dim, dim, x, dim, d4);
    if (filled == k) {
      // Most blocks hold no new neighbour: one well-predicted test for all four (bitwise, no branches).
      const T worst = out[k - 1].squared_distance;
      const bool any = (d4[0] < worst) | (d4[1] < worst) | (d4[2] < worst) | (d4[3] < worst);
      if (!any) continue;
    }
    for (std::size_t q = 0; q < 4; ++q) offer(d4[q], r + q);
  }
  for (; r < rows; ++r) offer(SquaredDistance<T>(features + r * dim, x, dim), r);
}

}  // namespace detail

/// The k nearest rows to x, nearest first, written into out[0..k). Requires 1 <= k <= min(kMaxK, rows).
/// On x86-64 the feature sizes of the foot-force setup (20 and 40: d = 20 points, one or both feet)
/// get code specialised for their constant dim (unrolled, the query in registers); any other dim,
/// and every dim elsewhere, runs the same code with a run-time dim, summing in the same order.
/// (Abandoning far rows early, per row or per block of four, was measured slower on the benchmark
/// data: the branch is unpredictable.)
template <class T>
UNDERFOOT_SIMD_CLONES inline void KNearest(const BasicKnnModelView<T>& m, std::size_t k,
                                           std::type_identity_t<std::span<const T>> x,
                                           std::type_identity_t<std::span<BasicNeighbour<T>>> out) {
  assert(k >= 1 && k <= kMaxK && k <= m.rows() && out.size() >= k && x.size() == m.dim);
#if defined(__x86_64__)
  switch (m.dim) {
    case 40:
      detail::KNearestDim<T>(m, k, x.data(), out, 40);
      break;
    case 20:
      detail::KNearestDim<T>(m, k, x.data(), out, 20);
      break;
    default:
      detail::KNearestDim<T>(m, k, x.data(), out, m.dim);
      break;
  }
#else
  // A microcontroller: one row at a time with the lane loops (flash matters more than the
  // unrolling): the same distances, the same neighbours.
  std::size_t filled = 0;
  for (std::size_t r = 0; r < m.rows(); ++r)
    detail::OfferNeighbour<T>(out, k, filled,
                              detail::SquaredDistanceLaneLoops<T>(m.features.data() + r * m.dim, x.data(), m.dim), r);
#endif
}

/// Predicts the class of x and writes the vote shares (num_classes values) into proba; P is the
/// probabilities' type (double, or float on a microcontroller without a double-precision FPU).
template <class T, class P = double>
std::int32_t KnnPredictProba(const BasicKnnModelView<T>& m, std::size_t k, std::type_identity_t<std::span<const T>> x,
                             std::type_identity_t<std::span<P>> proba) {
  assert(proba.size() >= m.num_classes);
  std::array<BasicNeighbour<T>, kMaxK> nn{};
  KNearest<T>(m, k, x, nn);
  std::array<std::uint32_t, kMaxClasses> votes{};
  for (std::size_t i = 0; i < k; ++i) ++votes[static_cast<std::size_t>(m.labels[nn[i].row])];
  std::int32_t best = 0;
  for (std::size_t c = 0; c < m.num_classes; ++c) {
    proba[c] = static_cast<P>(votes[c]) / static_cast<P>(k);
    if (votes[c] > votes[static_cast<std::size_t>(best)]) best = static_cast<std::int32_t>(c);
  }
  return best;
}

}  // namespace underfoot::models
