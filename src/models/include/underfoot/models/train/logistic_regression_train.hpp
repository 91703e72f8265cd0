#pragma once
/// Host-side multinomial (softmax) logistic regression with an L2 penalty, fitted to convergence
/// by our own L-BFGS (no library), with scikit-learn's definition of the objective
/// (LogisticRegression(multi_class="multinomial", penalty="l2")):
///
///   min_{W, b}  C sum_i -log p(y_i | x_i) + 1/2 ||W||_F^2,   p(c | x) = exp(w_c.x + b_c) / sum_k exp(w_k.x + b_k),
///
/// over the K classes that have training rows (W is K x dim, one row per class, b the intercepts,
/// not penalised). The problem is strictly convex in W; the intercepts are defined up to a common
/// shift, fixed as in scikit-learn's lbfgs fit by starting from 0 and keeping sum_c b_c = 0 (every
/// gradient of the intercepts sums to 0 over the classes, so the iterates stay in that subspace,
/// and the result is re-centred exactly). Inputs are z-scored with ColumnStandardisation
/// (fit_input.hpp) when params.standardize, and W applies to the z-scored inputs.
///
/// L-BFGS: J. Nocedal, S. J. Wright, "Numerical Optimization", 2nd ed., 2006, Algorithm 7.4 (the
/// two-loop recursion) and 7.5, memory 10, H_0 = (s^T y / y^T y) I, with a backtracking Armijo line
/// search (Algorithm 3.1, c1 = 1e-4, halving); pairs with s^T y <= 1e-12 ||s|| ||y|| are skipped so
/// the inverse-Hessian estimate stays positive definite. The objective is minimised divided by
/// C n (the same minimiser, better scaled): G = 1/n sum_i -log p(y_i | x_i) + ||W||^2 / (2 C n),
/// dG/dw_c = 1/n sum_i (p_ic - t_ic) x_i + w_c / (C n), dG/db_c = 1/n sum_i (p_ic - t_ic)
/// (t the one-hot of y; C. M. Bishop, "Pattern Recognition and Machine Learning", eq. 4.109).
/// Near the minimum G stops resolving decreases (a gradient of 1e-8 moves G by ~1e-17), so a step
/// that keeps G within 1e-15 |G| and shrinks max |dG| is also accepted. It stops when
/// max |dG| <= tolerance, when no step of the line search makes progress (the minimum reached to
/// rounding), or after max_iter iterations.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace underfoot::models::train {

struct LogisticRegressionParams {
  /// Inverse regularisation strength (sklearn's C), a finite number > 0.
  double C = 1.0;
  /// Stop when the largest gradient component of G (see above) is at most this, > 0.
  double tolerance = 1e-10;
  /// Largest number of L-BFGS iterations, >= 1.
  std::size_t max_iter = 10000;
  /// z-score the inputs (stored in the model, applied to queries).
  bool standardize = true;

  bool operator==(const LogisticRegressionParams&) const = default;
};

/// Throws std::invalid_argument naming the first parameter out of range ("params.C = 0 must be a
/// finite number > 0"); `where` starts the message.
void ValidateLogisticRegressionParams(const char* where, const LogisticRegressionParams& params);

struct LogisticRegressionModel {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  std::vector<double> mean, scale;  // empty without standardisation
  /// The classes with training rows, ascending; row u of coef is class classes[u]. One trained
  /// class: no coefficients (it is predicted with probability 1).
  std::vector<std::int32_t> classes;
  std::vector<double> coef;       // classes.size() x dim, row-major (sklearn's coef_)
  std::vector<double> intercept;  // classes.size(), summing to 0 (sklearn's intercept_)
  /// Iterations used and the final max |dG| (for information).
  std::size_t iterations = 0;
  double gradient_max = 0.0;
};

/// Fits on row-major X (rows x dim); input checks as ValidateFitInput. progress: (1, 1) at the end.
LogisticRegressionModel TrainLogisticRegression(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                                std::span<const std::int32_t> y, std::size_t num_classes,
                                                const LogisticRegressionParams& params = {});

/// Writes num_classes probabilities (0 for classes without rows) and returns their argmax (ties
/// to the smallest class). Allocation-free for up to 256 trained classes.
std::int32_t LogisticRegressionPredictProba(const LogisticRegressionModel& model, std::span<const double> x,
                                            std::span<double> out);

}  // namespace underfoot::models::train
