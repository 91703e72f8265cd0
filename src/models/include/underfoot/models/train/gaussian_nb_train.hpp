#pragma once
/// Host-side Gaussian naive Bayes training, scikit-learn GaussianNB semantics (sklearn/naive_bayes.py,
/// `fit` with `_update_mean_variance` from empty, no sample weights, priors from the data):
///   prior_c = n_c / n,  theta_cj = mean of feature j over class c,
///   sigma2_cj = (1/n_c) sum (x_j - theta_cj)^2 + epsilon,  epsilon = var_smoothing * max_j Var(X_j)
/// with Var the population variance over all rows (ddof 0). Sums are compensated (Neumaier), so
/// the numbers agree with numpy's pairwise sums to about 1e-15 relative.
/// A class with no rows (sklearn would not know it) gets prior 0, mean 0 and variance 1: its
/// joint log likelihood is -inf and it is never predicted.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "underfoot/models/gaussian_nb.hpp"

namespace underfoot::models::train {

struct GaussianNbParams {
  /// Portion of the largest feature variance added to every variance, for stability (sklearn).
  double var_smoothing = 1e-9;

  bool operator==(const GaussianNbParams&) const = default;
};

/// A trained Gaussian naive Bayes model: owning arrays behind the plain-data GaussianNbView.
struct GaussianNbModel {
  std::size_t dim = 0;
  std::vector<double> prior;  // num_classes
  std::vector<double> mean;   // num_classes x dim, row-major
  std::vector<double> var;    // num_classes x dim, smoothed

  [[nodiscard]] std::size_t num_classes() const { return prior.size(); }
  [[nodiscard]] GaussianNbView View() const { return {prior, mean, var, dim}; }
};

/// Fits the model. Throws std::invalid_argument on bad input (train::ValidateFitInput), a negative
/// or non-finite var_smoothing, or a variance that is still 0 after smoothing (every feature
/// constant with var_smoothing > 0 cannot fix it, sklearn would divide by zero), naming the class
/// and feature.
GaussianNbModel TrainGaussianNb(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                std::span<const std::int32_t> y, std::size_t num_classes,
                                const GaussianNbParams& params = {});

}  // namespace underfoot::models::train
