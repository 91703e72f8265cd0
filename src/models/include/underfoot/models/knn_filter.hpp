#pragma once
/// kNN queries that skip the rows proven too far (issue 26): KNearestFiltered gives exactly the
/// neighbours of KNearest (models/knn.hpp), ties included, with the exact distance of only a few rows,
/// heap-free.
///
/// The filter. A coarse integer copy of the rows: with one scale s and a centre o_j per feature,
/// row a is the integer point qa_j = round((a_j - o_j) / s) (|qa_j| <= Q), which stands for the real
/// point c(a) = o + s qa, at most R_a from a (R_a: the largest ||a - c(a)|| over the rows, rounded up).
/// A query b gets qb (clipped to +-Q) and its own residual r_b = ||b - c(b)||. The integer distance
/// I = sum_j (qa_j - qb_j)^2 is exact (int32; Q is chosen so that dim (2Q)^2 < 2^31), and the triangle
/// inequality bounds the exact distance E = ||a - b||^2:
///   L = s sqrt(I) - R_a - r_b  <=  sqrt(E)  <=  s sqrt(I) + R_a + r_b = U.
/// The distance D that KNearest computes in floating point is within (Higham, Accuracy and Stability
/// of Numerical Algorithms, 2nd ed., 3.1 and 4.2: d nonnegative terms of one subtraction and one
/// product each)  |D - E| <= g E + h,  g = gamma_{d+2} = (d + 2) u / (1 - (d + 2) u) (u the unit
/// roundoff of T), h a few subnormals per term.
///
/// The rule. The k rows of smallest I so far have D <= (1 + g) U_k^2 + h (U_k: the k-th smallest U so
/// far), so the k-th smallest distance T of the whole scan is at most that. A row with L > B,
///   B = sqrt(((1 + g) U_k^2 + 2h) / (1 - g)),
/// has (1 - g) E - h > T, so D > T: strictly farther than the k-th neighbour, never one of the k
/// (not even in a tie, which needs D = T). Every other row (a candidate) gets its exact distance,
/// computed as KNearest computes it, and is offered in row order as KNearest offers it, so the k
/// nearest by (distance, row) come out the same. U_k only shrinks as rows are seen, so deciding with
/// the running U_k skips only rows the final one would skip. (U_k is taken from the k smallest of the
/// 16-row blocks' minima of I: the I of k distinct rows, so at least the k-th smallest I.) In integers: L > B iff I >
/// Ilim, with Ilim = ((B + R_a + r_b) / s)^2 rounded up (and enlarged by 1e-9 relative: the bound's own rounding).
///
/// Speed. I for 16 rows at a time from 16-bit integers (int16 differences, pairs of squares summed by
/// one multiply-add: AVX-512BW, AVX2, or plain loops elsewhere), a quarter of the float64 rows' bytes;
/// on the benchmark's 750 x 40 rows a query computes a few dozen exact distances instead of 750.
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"
#include "underfoot/models/knn.hpp"

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#include <immintrin.h>
#define UNDERFOOT_KNN_FILTER_X86 1
#endif

namespace underfoot::models {

/// Rows per block of the integer copy.
inline constexpr std::size_t kKnnFilterLanes = 16;
/// Largest |q|: differences of two values fit in int16.
inline constexpr std::int32_t kKnnFilterMaxQ = 16383;
/// Largest |value| of a row or query the filter takes (squares and sums stay far from overflow); a
/// query beyond it runs KNearest.
template <class T>
inline constexpr double kKnnFilterMaxValue = std::is_same_v<T, float> ? 1e15 : 1e150;

/// The integer copy of a kNN model's rows (build it with train::BuildKnnFilter from the very model
/// it is used with). Block b holds rows 16 b .. 16 b + 15; inside it, dimension pair p (dims 2p and
/// 2p + 1, an odd dim padded with 0) is 32 int16: row r's two values at 2r and 2r + 1.
struct KnnFilterView {
  std::span<const std::int16_t> blocks;
  /// Per feature: the centre o_j (dim values).
  std::span<const double> centre;
  double scale = 0;
  /// The largest quantisation residual ||a - c(a)|| over the rows, rounded up.
  double row_residual = 0;
  /// Largest |q| (the query is clipped to it).
  std::int32_t q_max = 0;
  std::size_t rows = 0;
  std::size_t dim = 0;
  [[nodiscard]] std::size_t dim_pairs() const { return (dim + 1) / 2; }
  [[nodiscard]] std::size_t num_blocks() const { return (rows + kKnnFilterLanes - 1) / kKnnFilterLanes; }
};

/// Checks a filter against the model it serves (sizes, scale, Q bound) once.
template <class T>
core::Expected<KnnFilterView> ValidateKnnFilter(const BasicKnnModelView<T>& m, const KnnFilterView& f) {
  if (f.rows != m.rows() || f.dim != m.dim) return core::Error{"kNN filter: rows or dim differ from the model's"};
  if (f.centre.size() != f.dim) return core::Error{"kNN filter: one centre per feature"};
  if (f.blocks.size() != f.num_blocks() * f.dim_pairs() * 2 * kKnnFilterLanes)
    return core::Error{"kNN filter: blocks size != blocks * dim pairs * 32"};
  if (!(f.scale > 0) || !std::isfinite(f.scale) || !(f.row_residual >= 0) || !std::isfinite(f.row_residual))
    return core::Error{"kNN filter: scale must be > 0 and the residual >= 0, both finite"};
  if (f.q_max < 1 || f.q_max > kKnnFilterMaxQ || static_cast<double>(f.dim) * 4.0 * f.q_max * f.q_max >= 2147483647.0)
    return core::Error{"kNN filter: q_max must be in 1..16383 with dim (2 q_max)^2 < 2^31"};
  return f;
}

namespace detail {

/// I of the 16 rows of each of `count` blocks from `blk` on (dim_pairs pairs each) against the query
/// pairs qb (dim_pairs int32, each the two int16 of a pair), into out[16 count], and the smallest I of
/// each block into mins[count].
inline void FilterBlocksGeneric(const std::int16_t* blk, std::size_t count, const std::int32_t* qb, std::size_t pairs,
                                std::int32_t* out, std::int32_t* mins) {
  for (std::size_t c = 0; c < count; ++c, blk += pairs * 2 * kKnnFilterLanes, out += kKnnFilterLanes) {
    std::int32_t acc[kKnnFilterLanes] = {};
    for (std::size_t p = 0; p < pairs; ++p) {
      std::int16_t b[2];
      std::memcpy(b, &qb[p], sizeof b);
      const std::int16_t* v = blk + p * 2 * kKnnFilterLanes;
      for (std::size_t r = 0; r < kKnnFilterLanes; ++r) {
        const std::int32_t d0 = static_cast<std::int16_t>(v[2 * r] - b[0]);
        const std::int32_t d1 = static_cast<std::int16_t>(v[2 * r + 1] - b[1]);
        acc[r] += d0 * d0 + d1 * d1;
      }
    }
    std::memcpy(out, acc, sizeof acc);
    mins[c] = *std::min_element(acc, acc + kKnnFilterLanes);
  }
}

#ifdef UNDERFOOT_KNN_FILTER_X86
__attribute__((target("avx512f,avx512bw"))) inline void FilterBlocks512(const std::int16_t* blk, std::size_t count,
                                                                        const std::int32_t* qb, std::size_t pairs,
                                                                        std::int32_t* out, std::int32_t* mins) {
  for (std::size_t c = 0; c < count; ++c, blk += pairs * 2 * kKnnFilterLanes, out += kKnnFilterLanes) {
    __m512i acc0 = _mm512_setzero_si512(), acc1 = _mm512_setzero_si512();
    std::size_t p = 0;
    for (; p + 2 <= pairs; p += 2) {  // two chains
      const __m512i d0 = _mm512_sub_epi16(_mm512_loadu_si512(blk + p * 2 * kKnnFilterLanes), _mm512_set1_epi32(qb[p]));
      const __m512i d1 =
          _mm512_sub_epi16(_mm512_loadu_si512(blk + (p + 1) * 2 * kKnnFilterLanes), _mm512_set1_epi32(qb[p + 1]));
      acc0 = _mm512_add_epi32(acc0, _mm512_madd_epi16(d0, d0));
      acc1 = _mm512_add_epi32(acc1, _mm512_madd_epi16(d1, d1));
    }
    if (p < pairs) {
      const __m512i d0 = _mm512_sub_epi16(_mm512_loadu_si512(blk + p * 2 * kKnnFilterLanes), _mm512_set1_epi32(qb[p]));
      acc0 = _mm512_add_epi32(acc0, _mm512_madd_epi16(d0, d0));
    }
    const __m512i acc = _mm512_add_epi32(acc0, acc1);
    _mm512_storeu_si512(out, acc);
    // The horizontal minimum in vector extensions (GCC 12's masked AVX-512 intrinsics, min and
    // shuffles among them, warn -Wmaybe-uninitialized inside its own header).
    typedef std::int32_t I16 __attribute__((vector_size(64)));  // NOLINT(modernize-use-using)
    I16 v;
    std::memcpy(&v, &acc, sizeof v);
    I16 w = __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15, 0, 1, 2, 3, 4, 5, 6, 7);
    v = v < w ? v : w;
    w = __builtin_shufflevector(v, v, 4, 5, 6, 7, 0, 1, 2, 3, 12, 13, 14, 15, 8, 9, 10, 11);
    v = v < w ? v : w;
    w = __builtin_shufflevector(v, v, 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13);
    v = v < w ? v : w;
    w = __builtin_shufflevector(v, v, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14);
    v = v < w ? v : w;
    mins[c] = v[0];
  }
}

__attribute__((target("avx2"))) inline void FilterBlocks256(const std::int16_t* blk, std::size_t count,
                                                            const std::int32_t* qb, std::size_t pairs,
                                                            std::int32_t* out, std::int32_t* mins) {
  for (std::size_t c = 0; c < count; ++c, blk += pairs * 2 * kKnnFilterLanes, out += kKnnFilterLanes) {
    __m256i lo = _mm256_setzero_si256(), hi = _mm256_setzero_si256();
    for (std::size_t p = 0; p < pairs; ++p) {
      const std::int16_t* v = blk + p * 2 * kKnnFilterLanes;
      const __m256i b = _mm256_set1_epi32(qb[p]);
      const __m256i d0 = _mm256_sub_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(v)), b);
      const __m256i d1 = _mm256_sub_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(v + 16)), b);
      lo = _mm256_add_epi32(lo, _mm256_madd_epi16(d0, d0));
      hi = _mm256_add_epi32(hi, _mm256_madd_epi16(d1, d1));
    }
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), lo);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out + 8), hi);
    __m256i mn = _mm256_min_epi32(lo, hi);
    mn = _mm256_min_epi32(mn, _mm256_permute2x128_si256(mn, mn, 1));
    mn = _mm256_min_epi32(mn, _mm256_shuffle_epi32(mn, 0x4e));
    mn = _mm256_min_epi32(mn, _mm256_shuffle_epi32(mn, 0xb1));
    mins[c] = _mm256_cvtsi256_si32(mn);
  }
}
#endif

/// (16-bit differences wrap exactly as the int16 SIMD subtraction does; they never overflow: |q| <= Q
/// and 2Q < 2^15.)
using FilterBlocksFn = void (*)(const std::int16_t*, std::size_t, const std::int32_t*, std::size_t, std::int32_t*,
                                std::int32_t*);

inline FilterBlocksFn ChooseFilterBlocks() {
#ifdef UNDERFOOT_KNN_FILTER_X86
  if (__builtin_cpu_supports("avx512bw")) return FilterBlocks512;
  if (__builtin_cpu_supports("avx2")) return FilterBlocks256;
#endif
  return FilterBlocksGeneric;
}

/// Blocks whose I one kernel call computes (a 4 KiB stack array).
inline constexpr std::size_t kFilterChunkBlocks = 64;

template <class T>
constexpr double UnitRoundoff() {
  return std::numeric_limits<T>::epsilon() / 2;
}

}  // namespace detail

/// The k nearest rows to x, nearest first, into out[0..k): exactly KNearest's (same distances, same
/// order, ties to the earlier row). Requires 1 <= k <= min(kMaxK, rows) and a filter validated for m.
/// A query with a non-finite value, or one beyond kKnnFilterMaxValue, runs KNearest itself. Returns the number of exact
/// distances computed (rows not skipped).
template <class T>
UNDERFOOT_SIMD_CLONES std::size_t KNearestFiltered(const BasicKnnModelView<T>& m, const KnnFilterView& f, std::size_t k,
                                                   std::type_identity_t<std::span<const T>> x,
                                                   std::type_identity_t<std::span<BasicNeighbour<T>>> out) {
  assert(k >= 1 && k <= kMaxK && k <= m.rows() && out.size() >= k && x.size() == m.dim);
  const std::size_t dim = m.dim, pairs = f.dim_pairs();
  // The query's integer point (pairs packed as int32) and its residual, rounded up: plain loops the
  // compiler vectorises, the squares summed in four lanes (any order: the bound allows for rounding).
  constexpr std::size_t kMaxPairs = 512;
  if (dim > 2 * kMaxPairs) {
    KNearest<T>(m, k, x, out);
    return m.rows();
  }
  bool finite = true;
  for (std::size_t j = 0; j < dim; ++j) finite &= std::fabs(static_cast<double>(x[j])) <= kKnnFilterMaxValue<T>;
  if (!finite) {  // also NaN
    KNearest<T>(m, k, x, out);
    return m.rows();
  }
  std::int16_t qs[2 * kMaxPairs];
  double lane[4] = {0, 0, 0, 0};
  const double qmax = f.q_max, inv_scale = 1.0 / f.scale, margin = 4.0 * detail::UnitRoundoff<double>();
  const double* centre = f.centre.data();
  for (std::size_t j = 0; j < dim; ++j) {
    const double v = static_cast<double>(x[j]);
    // Any integer near (v - o) / s will do (the residual is measured from it): round half away, clipped.
    const double t = std::clamp((v - centre[j]) * inv_scale, -qmax, qmax);
    const auto qi = static_cast<std::int32_t>(t + (t < 0 ? -0.5 : 0.5));
    const double c = centre[j] + f.scale * static_cast<double>(qi);
    const double e = std::fabs(v - c) + margin * (std::fabs(v) + std::fabs(c) + std::fabs(centre[j]));
    lane[j % 4] += e * e;
    qs[j] = static_cast<std::int16_t>(qi);
  }
  if (dim % 2 != 0) qs[dim] = 0;
  std::int32_t qb[kMaxPairs];
  std::memcpy(qb, qs, pairs * sizeof(std::int32_t));  // pair p: dims 2p (low half) and 2p + 1
  const double rb2 = (lane[0] + lane[1]) + (lane[2] + lane[3]);
  const double residual = (std::sqrt(rb2) * (1.0 + 1e-9) + f.row_residual) * (1.0 + 1e-12);
  const double u = detail::UnitRoundoff<T>();
  const double nd = static_cast<double>(dim) + 2.0;
  const double g = nd * u / (1.0 - nd * u) * 1.01;
  const double h = nd * 4.0 * static_cast<double>(std::numeric_limits<T>::denorm_min());
  const double ratio = (1.0 + g) / (1.0 - g);

  // The limit from the k-th smallest I so far: B <= sqrt(ratio) U_k + sqrt(2h / (1 - g)) (sqrt(a + b) <=
  // sqrt(a) + sqrt(b)), so (B + R) / s <= alpha sqrt(I_k) + beta, and Ilim is its square, rounded up.
  const double alpha = std::sqrt(ratio) * (1.0 + 1e-12);
  const double beta = (alpha * residual + std::sqrt(2.0 * h / (1.0 - g)) + residual) / f.scale * (1.0 + 1e-12);
  const auto limit = [&](std::int32_t ik) {
    const double root = alpha * std::sqrt(static_cast<double>(ik)) + beta;
    const double lim = root * root * (1.0 + 1e-9) + 1.0;
    return lim >= 2147483647.0 ? std::numeric_limits<std::int32_t>::max() : static_cast<std::int32_t>(lim);
  };

  // Per chunk of rows: every row's I and each block's smallest; the k smallest block minima so far
  // (the I of k distinct rows, so the k-th of them is at least the k-th smallest I: a valid U_k, a
  // little looser, for 47 values instead of 750); the limit from it (valid: it only shrinks as rows
  // come); then the exact distances of the rows within it, offered in row order.
  static const detail::FilterBlocksFn blocks_fn = detail::ChooseFilterBlocks();
  const std::int16_t* blocks = f.blocks.data();
  const T* features = m.features.data();
  std::array<std::int32_t, kMaxK> small{};
  std::size_t seen = 0, filled = 0, exact = 0;
  std::int32_t iv[detail::kFilterChunkBlocks * kKnnFilterLanes], mins[detail::kFilterChunkBlocks];
  const std::size_t num_blocks = f.num_blocks(), rows = m.rows();
  for (std::size_t chunk = 0; chunk < num_blocks; chunk += detail::kFilterChunkBlocks) {
    const std::size_t count = std::min(detail::kFilterChunkBlocks, num_blocks - chunk);
    blocks_fn(blocks + chunk * pairs * 2 * kKnnFilterLanes, count, qb, pairs, iv, mins);
    const std::size_t first_row = chunk * kKnnFilterLanes;
    const std::size_t valid = std::min(count * kKnnFilterLanes, rows - first_row);
    if (valid < count * kKnnFilterLanes) {  // the last block is not full: its minimum over real rows only
      const std::size_t b = count - 1;
      const std::int32_t* ib = iv + b * kKnnFilterLanes;
      mins[b] = *std::min_element(ib, ib + (valid - b * kKnnFilterLanes));
    }
    for (std::size_t b = 0; b < count; ++b) {
      const std::int32_t i = mins[b];
      if (seen >= k && !(i < small[k - 1])) continue;
      std::size_t pos = seen < k ? seen++ : k - 1;
      while (pos > 0 && i < small[pos - 1]) {
        small[pos] = small[pos - 1];
        --pos;
      }
      small[pos] = i;
    }
    const std::int32_t ilim = seen >= k ? limit(small[k - 1]) : std::numeric_limits<std::int32_t>::max();
    for (std::size_t b = 0; b < count; ++b) {
      const std::int32_t* ib = iv + b * kKnnFilterLanes;
      if (mins[b] > ilim) continue;  // (a padding lane only makes this pass)
      const std::size_t lanes = std::min(kKnnFilterLanes, valid - b * kKnnFilterLanes);
      for (std::size_t l = 0; l < lanes; ++l) {
        if (ib[l] > ilim) continue;  // proven farther than the k-th neighbour
        const std::size_t r = first_row + b * kKnnFilterLanes + l;
        detail::OfferNeighbour<T>(out, k, filled, SquaredDistance<T>(features + r * dim, x.data(), dim), r);
        ++exact;
      }
    }
  }
  return exact;
}

/// KnnPredictProba over KNearestFiltered: the same label and probabilities.
template <class T, class P = double>
std::int32_t KnnPredictProbaFiltered(const BasicKnnModelView<T>& m, const KnnFilterView& f, std::size_t k,
                                     std::type_identity_t<std::span<const T>> x,
                                     std::type_identity_t<std::span<P>> proba) {
  assert(proba.size() >= m.num_classes);
  std::array<BasicNeighbour<T>, kMaxK> nn{};
  KNearestFiltered<T>(m, f, k, x, nn);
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
