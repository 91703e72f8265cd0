#pragma once
/// RBF support-vector-machine inference for the microcontroller core, heap-free: the predictions
/// of LIBSVM 3.24 (C.-C. Chang and C.-J. Lin, "LIBSVM: A library for support vector machines",
/// ACM TIST 2(3):27, 2011, below "Chang & Lin") over the plain arrays of a model trained by
/// models/train/svm_train.hpp (an SvmModel, turned into these views by train/svm_mcu_build.hpp).
///
/// Model. k trained classes label[0] < ... < label[k-1] (class indices in 0..num_classes-1; the
/// other classes are never predicted), l support vectors s_t (rows of dim values in the
/// standardised space) grouped by class, n_sv[c] of them for trained class c, coefficients
/// sv_coef ((k - 1) x l, row-major) and an offset rho_p for every pair p = (c, d), c < d, of
/// trained classes, in the order (0,1), (0,2), ..., (0,k-1), (1,2), ..., i.e.
///   p(c, d) = c k - c (c + 1) / 2 + (d - c - 1).
///
/// Decision values (Chang & Lin, "Multi-class classification"; libsvm's svm_predict_values). With
/// z_j = (x_j - mean_j) / scale_j (z = x without standardisation) and the RBF kernel
///   K_t = K(z, s_t) = exp(-gamma ||z - s_t||^2)   (squares summed over j in order),
/// the decision value of pair (c, d) is
///   f_cd(x) = sum_{t in class c} sv_coef[d-1][t] K_t + sum_{t in class d} sv_coef[c][t] K_t - rho_cd.
/// Every K_t is computed once, from x directly (the standardisation is done inside the distance,
/// so there is no dim-sized buffer and no limit on dim), and added, in support-vector order, to
/// the k - 1 pair sums its class takes part in. Each pair sum therefore adds the same products in
/// the same order as libsvm does (class c's vectors, then class d's, from 0, rho subtracted last):
/// in double, with glibc's exp as libsvm uses and no FMA contraction (the project builds with
/// -ffp-contract=off), the decision values are libsvm's bit for bit.
///
/// Vote (svm_predict): f_cd > 0 votes for c, anything else (0, NaN) for d; the class with the most
/// votes wins, a tie going to the smallest class.
///
/// Probabilities (Chang & Lin, "Probability Estimates"; svm_predict_probability). Each pair has a
/// Platt sigmoid (Platt 2000, as Lin, Lin & Weng 2007, "A note on Platt's probabilistic outputs
/// for support vector machines", Machine Learning 68, evaluated in their overflow-free form)
///   r_cd = 1 / (1 + exp(A f_cd + B)) = exp(-(A f + B)) / (1 + exp(-(A f + B)))  when A f + B >= 0,
/// clipped to [1e-7, 1 - 1e-7] (libsvm's min_prob; the clip keeps every r_cd > 0 so the coupling
/// below is well posed, and sends a NaN to 1e-7 as libsvm's max(r, min_prob) does), r_dc = 1 - r_cd.
/// Two trained classes: p = (r_01, r_10). More: the class probabilities p solve the pairwise
/// coupling problem of Wu, Lin & Weng 2004 ("Probability estimates for multi-class classification
/// by pairwise coupling", JMLR 5:975-1005, their second approach)
///   min_p 1/2 p^T Q p  subject to  sum_i p_i = 1,   Q_ii = sum_{s != i} r_si^2,  Q_ij = -r_ji r_ij,
/// (the matrix form of min_p sum_i sum_{j != i} (r_ji p_i - r_ij p_j)^2), by their fixed-point
/// iteration from p = 1/k: for t = 0..k-1 in turn
///   p_t <- p_t + (p^T Q p - (Q p)_t) / Q_tt,  then p <- p / sum p  (the sum is 1 + that step),
/// with Q p and p^T Q p updated alongside and recomputed at the start of every sweep, stopping when
/// max_t |(Q p)_t - p^T Q p| < 0.005 / k (the optimality condition: (Q p)_t is the same for all t)
/// or after max(100, k) sweeps - libsvm's multiclass_probability, operation for operation. The
/// probabilities are scattered to class indices (untrained classes 0) and the label is their
/// argmax, a tie going to the smallest class (as SvmPredictor::PredictProba). Without sigmoids
/// (prob_a empty) the probabilities are the one-hot of the vote; one trained class is predicted
/// with probability 1.
///
/// The scalar type T of parameters and queries is double (libsvm's numbers) or float (Cortex-M4F:
/// the same operations in float, expf for exp). All working storage is fixed-size std::array on
/// the stack, sized by kSvmMaxClasses: the pair sums (kSvmMaxPairs values) and, for the coupling,
/// Q (kSvmMaxClasses^2 values): at most about 1.8 KB of stack in float on a Cortex-M4 (GCC
/// -fstack-usage of SvmRbfPredictProba and the coupling), about twice that in double.
#include <array>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

/// Largest number of trained classes supported without allocation.
inline constexpr std::size_t kSvmMaxClasses = 16;
/// Pairs of kSvmMaxClasses classes: the size of the decision-value buffer.
inline constexpr std::size_t kSvmMaxPairs = kSvmMaxClasses * (kSvmMaxClasses - 1) / 2;

/// An RBF C-SVC as plain numbers (the layout of train::SvmModel and of libsvm's svm_model).
template <class T>
struct SvmRbfView {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>, "SVM parameters are double or float");
  /// l x dim, row-major, in the standardised space, grouped by class in `label` order.
  std::span<const T> support_vectors;
  /// (k - 1) x l, row-major.
  std::span<const T> sv_coef;
  /// k (k - 1) / 2 offsets, pair order (0,1), (0,2), ..., (1,2), ...
  std::span<const T> rho;
  /// Platt sigmoid A and B per pair; both empty: no probabilities.
  std::span<const T> prob_a, prob_b;
  /// The k trained classes, ascending class indices.
  std::span<const std::int32_t> label;
  /// Support vectors per trained class, summing to l.
  std::span<const std::int32_t> n_sv;
  /// z_j = (x_j - mean_j) / scale_j; both empty: no standardisation.
  std::span<const T> mean, scale;
  /// K(u, v) = exp(-gamma ||u - v||^2).
  T gamma = 0;
  std::size_t dim = 0;
  std::size_t num_classes = 0;

  [[nodiscard]] std::size_t NumTrainedClasses() const { return label.size(); }
  [[nodiscard]] std::size_t NumPairs() const { return label.size() < 2 ? 0 : label.size() * (label.size() - 1) / 2; }
  [[nodiscard]] std::size_t NumSupportVectors() const { return dim == 0 ? 0 : support_vectors.size() / dim; }
  [[nodiscard]] bool HasProbabilities() const { return !prob_a.empty(); }
};

namespace detail {

/// size == a * b, without overflow.
constexpr bool SvmSizeIs(std::size_t size, std::size_t a, std::size_t b) {
  if (a == 0 || b == 0) return size == 0;
  return size % a == 0 && size / a == b;
}

template <class T>
inline bool SvmAllFinite(std::span<const T> v) {
  for (const T e : v) {
    if (!std::isfinite(e)) return false;
  }
  return true;
}

/// p(c, d) of the file comment, c < d < k.
constexpr std::size_t SvmPairIndex(std::size_t c, std::size_t d, std::size_t k) {
  return c * k - c * (c + 1) / 2 + (d - c - 1);
}

/// K(z(x), s) = exp(-gamma ||z(x) - s||^2), z standardised on the fly: libsvm's k_function for RBF
/// on dense rows (x - s per feature, squares summed in feature order, exp(-gamma * sum)).
template <class T>
inline T SvmRbfKernel(const SvmRbfView<T>& m, const T* x, const T* s) {
  T sum = 0;
  if (m.mean.empty()) {
    for (std::size_t j = 0; j < m.dim; ++j) {
      const T d = x[j] - s[j];
      sum += d * d;
    }
  } else {
    const T* mean = m.mean.data();
    const T* scale = m.scale.data();
    for (std::size_t j = 0; j < m.dim; ++j) {
      const T d = (x[j] - mean[j]) / scale[j] - s[j];
      sum += d * d;
    }
  }
  return std::exp(-m.gamma * sum);
}

/// The decision values f_p of all pairs into dec[0..k(k-1)/2), k >= 2: each kernel value once,
/// accumulated into the pair sums of its class in support-vector order (file comment).
template <class T>
inline void SvmRbfPairSums(const SvmRbfView<T>& m, const T* x, T* dec) {
  const std::size_t k = m.label.size();
  const std::size_t pairs = m.NumPairs();
  const std::size_t l = m.NumSupportVectors();
  for (std::size_t p = 0; p < pairs; ++p) dec[p] = 0;
  std::size_t t = 0;
  for (std::size_t c = 0; c < k; ++c) {
    const auto count = static_cast<std::size_t>(m.n_sv[c]);
    for (std::size_t u = 0; u < count; ++u, ++t) {
      const T kv = SvmRbfKernel(m, x, m.support_vectors.data() + t * m.dim);
      // Pairs (e, c), e < c: this vector is of the second class, its coefficient row is e.
      for (std::size_t e = 0; e < c; ++e) dec[SvmPairIndex(e, c, k)] += m.sv_coef[e * l + t] * kv;
      // Pairs (c, d), d > c: of the first class, coefficient row d - 1.
      for (std::size_t d = c + 1; d < k; ++d) dec[SvmPairIndex(c, d, k)] += m.sv_coef[(d - 1) * l + t] * kv;
    }
  }
  for (std::size_t p = 0; p < pairs; ++p) dec[p] -= m.rho[p];
}

/// The one-vs-one vote over the decision values: index (in `label`) of the winning class.
template <class T>
inline std::size_t SvmVoteIndex(const T* dec, std::size_t k) {
  std::array<std::size_t, kSvmMaxClasses> votes{};
  std::size_t p = 0;
  for (std::size_t c = 0; c < k; ++c) {
    for (std::size_t d = c + 1; d < k; ++d, ++p) ++votes[dec[p] > 0 ? c : d];
  }
  std::size_t best = 0;
  for (std::size_t c = 1; c < k; ++c) {
    if (votes[c] > votes[best]) best = c;
  }
  return best;
}

/// Platt's r = 1 / (1 + exp(A f + B)) in the form that cannot overflow (libsvm's sigmoid_predict),
/// clipped to [1e-7, 1 - 1e-7] with libsvm's comparisons (a NaN becomes 1e-7).
template <class T>
inline T SvmPairwiseProbability(T f, T a, T b) {
  const T min_prob = static_cast<T>(1e-7);
  const T a_f_plus_b = f * a + b;
  T r;
  if (a_f_plus_b >= 0) {
    const T e = std::exp(-a_f_plus_b);
    r = e / (T{1} + e);
  } else {
    r = T{1} / (T{1} + std::exp(a_f_plus_b));
  }
  r = r > min_prob ? r : min_prob;
  return r < T{1} - min_prob ? r : T{1} - min_prob;
}

/// Wu, Lin & Weng's second approach by their fixed-point iteration (file comment), k >= 2 classes,
/// r[p(c, d)] = r_cd for c < d (r_dc = 1 - r_cd): writes p[0..k).
template <class T>
inline void SvmCoupleProbabilities(const T* r, std::size_t k, T* p) {
  const auto pairwise = [&](std::size_t i, std::size_t j) -> T {  // r_ij, i != j
    return i < j ? r[SvmPairIndex(i, j, k)] : T{1} - r[SvmPairIndex(j, i, k)];
  };
  std::array<std::array<T, kSvmMaxClasses>, kSvmMaxClasses> q;  // Q
  std::array<T, kSvmMaxClasses> qp;
  for (std::size_t t = 0; t < k; ++t) {
    p[t] = T{1} / static_cast<T>(k);
    q[t][t] = 0;
    for (std::size_t j = 0; j < t; ++j) {
      const T rjt = pairwise(j, t);
      q[t][t] += rjt * rjt;
      q[t][j] = q[j][t];
    }
    for (std::size_t j = t + 1; j < k; ++j) {
      const T rjt = pairwise(j, t);
      q[t][t] += rjt * rjt;
      q[t][j] = -rjt * pairwise(t, j);
    }
  }
  const std::size_t max_iter = k > 100 ? k : 100;
  const T eps = static_cast<T>(0.005) / static_cast<T>(k);  // in double libsvm's 0.005 / k
  for (std::size_t iter = 0; iter < max_iter; ++iter) {
    // Q p and p^T Q p afresh at every sweep (the updates below drift).
    T pqp = 0;
    for (std::size_t t = 0; t < k; ++t) {
      qp[t] = 0;
      for (std::size_t j = 0; j < k; ++j) qp[t] += q[t][j] * p[j];
      pqp += p[t] * qp[t];
    }
    T max_error = 0;
    for (std::size_t t = 0; t < k; ++t) {
      const T error = std::fabs(qp[t] - pqp);
      if (error > max_error) max_error = error;
    }
    if (max_error < eps) break;
    for (std::size_t t = 0; t < k; ++t) {
      const T diff = (-qp[t] + pqp) / q[t][t];
      p[t] += diff;
      // p^T Q p and Q p of the renormalised p = p' / (1 + diff), p' = p + diff e_t.
      pqp = (pqp + diff * (diff * q[t][t] + T{2} * qp[t])) / (T{1} + diff) / (T{1} + diff);
      for (std::size_t j = 0; j < k; ++j) {
        qp[j] = (qp[j] + diff * q[t][j]) / (T{1} + diff);
        p[j] /= (T{1} + diff);
      }
    }
  }
}

}  // namespace detail

/// Checks a view once, so that prediction can run unchecked: dim > 0; 1..kSvmMaxClasses trained
/// classes, ascending, in 0..num_classes-1; n_sv >= 0 per trained class, summing to l; the sizes
/// l x dim, (k - 1) x l, k (k - 1) / 2 (rho, and prob_a, prob_b unless both are empty), dim (mean,
/// scale unless both are empty); every number finite, gamma >= 0, scale > 0.
template <class T>
core::Expected<SvmRbfView<T>> ValidateSvmRbf(const SvmRbfView<T>& m) {
  if (m.dim == 0) return core::Error{"svm_rbf: dim must be > 0"};
  if (m.num_classes == 0) return core::Error{"svm_rbf: num_classes must be > 0"};
  const std::size_t k = m.label.size();
  if (k == 0 || k > kSvmMaxClasses)
    return core::Error{"svm_rbf: the number of trained classes (label) must be in 1..kSvmMaxClasses"};
  if (k > m.num_classes) return core::Error{"svm_rbf: more trained classes (label) than num_classes"};
  for (std::size_t c = 0; c < k; ++c) {
    if (m.label[c] < 0 || static_cast<std::size_t>(m.label[c]) >= m.num_classes)
      return core::Error{"svm_rbf: label out of 0..num_classes-1"};
    if (c > 0 && m.label[c] <= m.label[c - 1]) return core::Error{"svm_rbf: labels must increase"};
  }
  if (m.n_sv.size() != k) return core::Error{"svm_rbf: n_sv size != number of trained classes"};
  std::size_t l = 0;
  for (const std::int32_t n : m.n_sv) {
    if (n < 0) return core::Error{"svm_rbf: n_sv must be >= 0"};
    l += static_cast<std::size_t>(n);
  }
  if (!detail::SvmSizeIs(m.support_vectors.size(), m.dim, l))
    return core::Error{"svm_rbf: support_vectors size != sum(n_sv) * dim"};
  if (!detail::SvmSizeIs(m.sv_coef.size(), k - 1, l))
    return core::Error{"svm_rbf: sv_coef size != (k - 1) * sum(n_sv)"};
  const std::size_t pairs = m.NumPairs();
  if (m.rho.size() != pairs) return core::Error{"svm_rbf: rho size != k (k - 1) / 2"};
  if (m.prob_a.size() != m.prob_b.size()) return core::Error{"svm_rbf: prob_a and prob_b sizes differ"};
  if (!m.prob_a.empty() && m.prob_a.size() != pairs)
    return core::Error{"svm_rbf: prob_a, prob_b must be empty or k (k - 1) / 2"};
  if (m.mean.size() != m.scale.size()) return core::Error{"svm_rbf: mean and scale sizes differ"};
  if (!m.mean.empty() && m.mean.size() != m.dim) return core::Error{"svm_rbf: mean, scale must be empty or dim"};
  if (!std::isfinite(m.gamma) || !(m.gamma >= 0)) return core::Error{"svm_rbf: gamma must be finite and >= 0"};
  if (!detail::SvmAllFinite(m.support_vectors)) return core::Error{"svm_rbf: support_vectors not finite"};
  if (!detail::SvmAllFinite(m.sv_coef)) return core::Error{"svm_rbf: sv_coef not finite"};
  if (!detail::SvmAllFinite(m.rho)) return core::Error{"svm_rbf: rho not finite"};
  if (!detail::SvmAllFinite(m.prob_a) || !detail::SvmAllFinite(m.prob_b))
    return core::Error{"svm_rbf: prob_a, prob_b not finite"};
  if (!detail::SvmAllFinite(m.mean)) return core::Error{"svm_rbf: mean not finite"};
  for (const T s : m.scale) {
    if (!std::isfinite(s) || !(s > 0)) return core::Error{"svm_rbf: scale must be finite and > 0"};
  }
  return m;
}

/// Writes f_cd(x) of every pair of trained classes (NumPairs() values, the order of rho) into out
/// and returns their number (0 with one trained class). x: dim raw (unstandardised) values.
/// libsvm's svm_predict_values.
template <class T>
std::size_t SvmRbfDecisionValues(const SvmRbfView<T>& m, std::type_identity_t<std::span<const T>> x,
                                 std::type_identity_t<std::span<T>> out) {
  assert(x.size() == m.dim && out.size() >= m.NumPairs());
  if (m.label.size() < 2) return 0;
  detail::SvmRbfPairSums(m, x.data(), out.data());
  return m.NumPairs();
}

/// The one-vs-one vote (libsvm's svm_predict): the class index (label[...]) with the most votes, a
/// tie to the smallest; the only trained class if there is one.
template <class T>
std::int32_t SvmRbfVote(const SvmRbfView<T>& m, std::type_identity_t<std::span<const T>> x) {
  assert(x.size() == m.dim);
  const std::size_t k = m.label.size();
  if (k < 2) return m.label[0];
  std::array<T, kSvmMaxPairs> dec;
  detail::SvmRbfPairSums(m, x.data(), dec.data());
  return m.label[detail::SvmVoteIndex(dec.data(), k)];
}

/// Writes num_classes probabilities into out (file comment: Platt sigmoids and Wu-Lin-Weng
/// coupling as libsvm's svm_predict_probability, scattered to class indices, untrained classes 0;
/// without sigmoids the one-hot of the vote) and returns their argmax, a tie going to the smallest
/// class index.
template <class T, class P>
std::int32_t SvmRbfPredictProba(const SvmRbfView<T>& m, std::type_identity_t<std::span<const T>> x, std::span<P> out) {
  assert(x.size() == m.dim && out.size() >= m.num_classes);
  for (std::size_t c = 0; c < m.num_classes; ++c) out[c] = 0;
  const std::size_t k = m.label.size();
  if (k < 2 || m.prob_a.empty()) {
    const std::int32_t label = SvmRbfVote(m, x);
    out[static_cast<std::size_t>(label)] = 1;
    return label;
  }
  std::array<T, kSvmMaxPairs> r;
  detail::SvmRbfPairSums(m, x.data(), r.data());
  for (std::size_t p = 0; p < m.NumPairs(); ++p) r[p] = detail::SvmPairwiseProbability(r[p], m.prob_a[p], m.prob_b[p]);
  std::array<T, kSvmMaxClasses> prob;
  if (k == 2) {
    prob[0] = r[0];
    prob[1] = T{1} - r[0];
  } else {
    detail::SvmCoupleProbabilities(r.data(), k, prob.data());
  }
  for (std::size_t c = 0; c < k; ++c) out[static_cast<std::size_t>(m.label[c])] = static_cast<P>(prob[c]);
  std::size_t best = 0;
  for (std::size_t c = 1; c < m.num_classes; ++c) {
    if (out[c] > out[best]) best = c;
  }
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models
