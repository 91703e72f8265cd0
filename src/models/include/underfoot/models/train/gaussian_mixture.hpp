#pragma once
/// A Gaussian mixture fitted by expectation-maximisation (host side), scikit-learn GaussianMixture
/// semantics (sklearn/mixture/_gaussian_mixture.py, _base.py `fit_predict`), full or diagonal
/// covariances.
///
/// EM follows Bishop, "Pattern Recognition and Machine Learning" (2006), section 9.2.2:
///   E step, eq. 9.23:  gamma_nk = pi_k N(x_n | mu_k, Sigma_k) / sum_j pi_j N(x_n | mu_j, Sigma_j),
///     computed in log space with log-sum-exp;
///   M step, eqs. 9.24-9.27:  N_k = sum_n gamma_nk (eq. 9.27), mu_k = (1/N_k) sum_n gamma_nk x_n
///     (eq. 9.24), Sigma_k = (1/N_k) sum_n gamma_nk (x_n - mu_k)(x_n - mu_k)^T (eq. 9.25),
///     pi_k = N_k / N (eq. 9.26);
///   log-likelihood, eq. 9.28:  ln p(X) = sum_n ln sum_k pi_k N(x_n | mu_k, Sigma_k).
/// As scikit-learn: every covariance gets `reg_covar` added to its diagonal, N_k gets 10 * DBL_EPSILON
/// (so an empty component divides by a tiny number, not by 0), the diagonal type keeps only the
/// diagonal of eq. 9.25, and the log densities are computed through the Cholesky factor L of each
/// covariance (L L^T = Sigma): ln N(x | mu, Sigma) = -(d/2) ln(2 pi) - sum_i ln L_ii - |L^-1 (x - mu)|^2 / 2.
/// Unlike scikit-learn's diagonal code (which expands (x - mu)^2 = x^2 - 2 x mu + mu^2), the
/// deviations are formed first, so there is no cancellation; the numbers agree with sklearn's to
/// about 1e-14 relative on well-scaled data after 40 iterations (tests/models/gaussian_mixture_test.cpp).
///
/// One iteration is E step, M step, then the convergence test, exactly as sklearn: the lower bound
/// of an iteration is the mean log-likelihood per sample (eq. 9.28 / N) computed in its E step,
/// i.e. under the parameters *before* that iteration's M step; EM stops when it changes by less
/// than `tol` (never after the first iteration; tol = 0 runs exactly max_iter iterations). The
/// returned parameters are those after the last M step, so model.Score(X) is slightly above
/// model.lower_bound (EM never decreases the likelihood), as with sklearn's score() and lower_bound_.
///
/// Start without an explicit GaussianMixtureInit: k-means++ seeds (KMeansPlusPlusSeeds), then
/// every row is assigned to its nearest seed (squared Euclidean distance, ties to the lowest seed
/// index) and the M step (eqs. 9.24-9.27 with hard responsibilities) gives the initial weights,
/// means and covariances. sklearn's init_params="k-means++" instead starts from spikes at the seeds
/// (means = seeds, covariances = reg_covar * I, equal weights); its first E step then assigns every
/// row to its nearest seed (to rounding), so its first M step computes what our start is. We chose
/// the direct form because it also works with reg_covar = 0 (sklearn's spikes would be singular)
/// and costs one iteration less; from the same seeds both reach the same optimum (seeds drawn by
/// other generators may lead EM to another local optimum: that is what n_init is for). Start s
/// (0 <= s < n_init) seeds with KMeansPlusPlusSeeds(X, rows, dim, n_components, seed_s), seed_s the
/// s-th output of core::SplitMix64(params.seed); the start with the highest
/// final lower bound is kept (the first one on a tie), as sklearn. The fit is single-threaded and
/// deterministic in (data, params, init).
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <vector>

namespace underfoot::models::train {

enum class CovarianceType : std::uint8_t { kFull, kDiagonal };

struct GaussianMixtureParams {
  std::size_t n_components = 2;  ///< >= 1 and <= rows
  CovarianceType covariance = CovarianceType::kFull;
  double reg_covar = 1e-6;  ///< >= 0, added to the covariance diagonal, as sklearn
  double tol = 1e-3;        ///< >= 0, convergence on the change of the mean log-likelihood lower bound, as sklearn
  int max_iter = 100;       ///< >= 0; 0 returns the start (lower_bound = its mean log-likelihood)
  int n_init = 1;           ///< >= 1, best lower bound of n_init seeded k-means++ starts
  std::uint64_t seed = 1;
  bool operator==(const GaussianMixtureParams&) const = default;
};

/// A fitted mixture. The prediction methods throw std::invalid_argument if x has not `dim` values,
/// if a value is not finite, or if the model is empty or inconsistent (sizes, a covariance that is
/// not positive definite).
struct GaussianMixtureModel {
  std::size_t dim = 0, n_components = 0;
  CovarianceType covariance = CovarianceType::kFull;
  std::vector<double> weights;      // k
  std::vector<double> means;        // k x dim row-major
  std::vector<double> covariances;  // full: k x dim x dim; diagonal: k x dim
  bool converged = false;           ///< the kept start converged (sklearn's converged_ means: any start did)
  int n_iter = 0;                   ///< EM iterations of the kept start
  double lower_bound = 0.0;         // mean log-likelihood per sample at the end (sklearn's lower_bound_)
  /// Derived from `covariances`, not serialised: full: k x dim x dim lower Cholesky factors L
  /// (L L^T = covariance, upper triangle 0); diagonal: k x dim standard deviations. Filled by
  /// FitGaussianMixture and GaussianMixtureFromJson; call UpdateCholesky() after changing
  /// `covariances` by hand. If its size does not match, the methods factor on every call instead.
  std::vector<double> cholesky;

  /// Recomputes `cholesky` from `covariances`; throws std::invalid_argument naming the component
  /// whose covariance is not positive definite.
  void UpdateCholesky();

  // log p(x) per sample (sklearn score_samples), the mean of it (score), responsibilities, hard labels:
  [[nodiscard]] double ScoreSample(std::span<const double> x) const;
  [[nodiscard]] double Score(std::span<const double> X_row_major, std::size_t rows) const;
  void PredictProba(std::span<const double> x, std::span<double> out) const;  // k posteriors
  [[nodiscard]] std::int32_t Predict(std::span<const double> x) const;        // argmax, ties to smallest
  /// ln(pi_k) + ln N(x | mu_k, Sigma_k) for every component (sklearn _estimate_weighted_log_prob);
  /// `out` has n_components values.
  void WeightedLogProb(std::span<const double> x, std::span<double> out) const;
};

/// Optional explicit start, layout as the model. Each vector is either empty (that part comes from
/// the seeded k-means++ start, as sklearn's weights_init / means_init / precisions_init = None) or
/// exactly k, k x dim, and k x dim x dim (full) or k x dim (diagonal) values. Weights must be
/// finite, >= 0 and sum to 1 within 1e-9; covariances (not precisions, unlike sklearn) must be
/// symmetric positive definite and are used as given (no reg_covar). With all three given there is
/// one start whatever n_init is (sklearn would repeat the identical start n_init times).
struct GaussianMixtureInit {
  std::vector<double> weights, means, covariances;
};

/// Fits the mixture to a row-major rows x dim matrix. Throws std::invalid_argument whose message
/// starts with "FitGaussianMixture" and names the problem: rows or dim 0, X size != rows * dim, a
/// non-finite value (row and column), n_components 0 or > rows, a negative or non-finite reg_covar
/// or tol, max_iter < 0, n_init < 1, an init vector of the wrong size or with a bad value (its
/// index), and a covariance that is not positive definite even with reg_covar (component and
/// iteration; e.g. a component collapsed onto fewer than dim + 1 distinct rows with reg_covar = 0).
GaussianMixtureModel FitGaussianMixture(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                        const GaussianMixtureParams& params = {},
                                        const GaussianMixtureInit* init = nullptr);

/// Seeded k-means++ seeding (Arthur & Vassilvitskii 2007, "k-means++: the advantages of careful
/// seeding", section 2.2, steps 1a-1c), in the greedy variant scikit-learn uses (kmeans_plusplus):
/// the first seed is a uniformly drawn row; each next one is the best of 2 + floor(ln k) candidates,
/// each drawn with probability D(x)^2 / sum D^2 (D = distance to the nearest seed chosen so far),
/// "best" being the candidate that minimises the resulting sum of D^2 (the first on a tie). If every
/// row already coincides with a seed (sum D^2 = 0), the lowest-index row not chosen yet is taken.
/// Random numbers come from core::SplitMix64(seed). Returns the k row indices in order of choice.
/// Throws std::invalid_argument for bad sizes, non-finite values, k = 0 or k > rows.
std::vector<std::size_t> KMeansPlusPlusSeeds(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                             std::size_t k, std::uint64_t seed);

/// {"type": "gaussian_mixture", "dim", "n_components", "covariance": "full" | "diagonal",
///  "weights", "means", "covariances", "converged", "n_iter", "lower_bound"}; doubles are written
/// with round-trip precision, so GaussianMixtureFromJson(GaussianMixtureToJson(m)) is bit-identical.
nlohmann::json GaussianMixtureToJson(const GaussianMixtureModel& model);
/// Rebuilds a model from GaussianMixtureToJson; throws std::invalid_argument naming the bad field
/// (type, missing field, wrong size, non-finite value, a weight outside [0, 1], weights not
/// summing to 1 within 1e-9, a covariance that is not symmetric positive definite).
GaussianMixtureModel GaussianMixtureFromJson(const nlohmann::json& j);

}  // namespace underfoot::models::train
