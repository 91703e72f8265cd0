#pragma once
/// Gaussian naive Bayes inference over a plain-data model, heap-free; the same numbers as
/// scikit-learn's GaussianNB (sklearn/naive_bayes.py, `_joint_log_likelihood` and
/// `predict_proba`).
///
/// For class c with prior pi_c, per-feature means theta_cj and variances sigma2_cj (already
/// including the smoothing epsilon = var_smoothing * max_j Var(X_j) that training adds), the joint
/// log likelihood of x is
///   jll_c = log pi_c - 1/2 sum_j log(2 pi sigma2_cj) - 1/2 sum_j (x_j - theta_cj)^2 / sigma2_cj,
/// the label is argmax_c jll_c (a tie goes to the smallest class index, as numpy's argmax), and
/// the probabilities are exp(jll_c - logsumexp(jll)) with logsumexp(a) = log(sum exp(a - max a)) +
/// max a (scipy.special.logsumexp). A class with prior 0 (no training rows) has jll = -inf and
/// probability 0.
///
/// The scalar type T of parameters and queries is double (host) or float (Cortex-M4F); the
/// likelihood is accumulated in T, the probabilities are written as double.
#include <cassert>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

/// A Gaussian naive Bayes model as plain numbers: prior[c], mean[c * dim + j], var[c * dim + j].
template <class T>
struct BasicGaussianNbView {
  static_assert(std::is_same_v<T, double> || std::is_same_v<T, float>, "naive Bayes parameters are double or float");
  std::span<const T> prior;
  std::span<const T> mean;
  std::span<const T> var;
  std::size_t dim = 0;

  [[nodiscard]] std::size_t num_classes() const { return prior.size(); }
};
using GaussianNbView = BasicGaussianNbView<double>;
using GaussianNbViewF32 = BasicGaussianNbView<float>;

/// Checks a model once so that prediction can run unchecked: sizes, priors in [0, 1] with at
/// least one positive, finite means, finite positive variances.
template <class T>
core::Expected<BasicGaussianNbView<T>> ValidateGaussianNb(const BasicGaussianNbView<T>& m) {
  if (m.dim == 0) return core::Error{"gaussian_nb: dim must be > 0"};
  if (m.prior.empty()) return core::Error{"gaussian_nb: no classes"};
  if (m.mean.size() != m.prior.size() * m.dim) return core::Error{"gaussian_nb: mean size != num_classes * dim"};
  if (m.var.size() != m.prior.size() * m.dim) return core::Error{"gaussian_nb: var size != num_classes * dim"};
  bool any_positive = false;
  for (const T p : m.prior) {
    if (!(p >= 0 && p <= 1)) return core::Error{"gaussian_nb: prior out of [0, 1]"};
    any_positive = any_positive || p > 0;
  }
  if (!any_positive) return core::Error{"gaussian_nb: every prior is 0"};
  for (const T v : m.mean) {
    if (!std::isfinite(v)) return core::Error{"gaussian_nb: mean not finite"};
  }
  for (const T v : m.var) {
    if (!(v > 0) || !std::isfinite(v)) return core::Error{"gaussian_nb: variance not finite and > 0"};
  }
  return m;
}

/// The joint log likelihood of class c for x (see the file comment).
template <class T>
inline T GaussianNbJointLogLikelihood(const BasicGaussianNbView<T>& m, std::size_t c, const T* x) {
  const T* mu = m.mean.data() + c * m.dim;
  const T* var = m.var.data() + c * m.dim;
  const T two_pi = static_cast<T>(2.0 * std::numbers::pi);
  T log_norm = 0;
  T quad = 0;
  for (std::size_t j = 0; j < m.dim; ++j) {
    log_norm += std::log(two_pi * var[j]);
    const T d = x[j] - mu[j];
    quad += (d * d) / var[j];
  }
  const T half = static_cast<T>(0.5);
  const T n_ij = -half * log_norm - half * quad;
  return std::log(m.prior[c]) + n_ij;
}

/// Predicts the class of x (dim values) and writes predict_proba (num_classes values) into proba.
/// No allocation: the joint log likelihoods are kept in proba until they are normalised.
template <class T>
std::int32_t GaussianNbPredictProba(const BasicGaussianNbView<T>& m, std::type_identity_t<std::span<const T>> x,
                                    std::span<double> proba) {
  assert(x.size() == m.dim && proba.size() >= m.num_classes());
  const std::size_t k = m.num_classes();
  std::size_t best = 0;
  for (std::size_t c = 0; c < k; ++c) {
    proba[c] = static_cast<double>(GaussianNbJointLogLikelihood(m, c, x.data()));
    if (proba[c] > proba[best]) best = c;
  }
  double max_jll = proba[best];
  if (!std::isfinite(max_jll)) max_jll = 0.0;  // as scipy's logsumexp
  double sum = 0.0;
  for (std::size_t c = 0; c < k; ++c) sum += std::exp(proba[c] - max_jll);
  const double log_prob_x = std::log(sum) + max_jll;
  for (std::size_t c = 0; c < k; ++c) proba[c] = std::exp(proba[c] - log_prob_x);
  return static_cast<std::int32_t>(best);
}

}  // namespace underfoot::models
