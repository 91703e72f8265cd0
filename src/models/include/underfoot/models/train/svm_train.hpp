#pragma once
/// Host-side RBF support-vector machine, trained and evaluated by LIBSVM (Debian's libsvm 3.24):
/// C.-C. Chang and C.-J. Lin, "LIBSVM: A library for support vector machines", ACM Transactions on
/// Intelligent Systems and Technology 2(3):27, 2011 (below "Chang & Lin").
///
/// For every pair of classes i < j, a C-SVC (Chang & Lin, section "C-Support Vector
/// Classification") is trained on the rows of the two classes (y = +1 for i, -1 for j); its dual
///   min_a 1/2 a^T Q a - e^T a  subject to  y^T a = 0,  0 <= a_t <= C,  Q_st = y_s y_t K(x_s, x_t),
/// with the RBF kernel K(u, v) = exp(-gamma ||u - v||^2), gives the decision value
///   f_ij(x) = sum_t y_t a_t K(x_t, x) - rho_ij,
/// and the one-vs-one vote counts f_ij > 0 as a vote for i (Chang & Lin, "Multi-class
/// classification"). With probabilities, each pair gets a sigmoid r_ij(x) = 1 / (1 + exp(A_ij f_ij(x)
/// + B_ij)) fitted to 5-fold cross-validated decision values (Platt 2000, in the form of Lin, Lin &
/// Weng 2007, "A note on Platt's probabilistic outputs for support vector machines", Machine
/// Learning 68), and the class probabilities p solve the pairwise coupling problem
///   min_p 1/2 sum_i sum_{j != i} (r_ji p_i - r_ij p_j)^2  subject to  sum_i p_i = 1,  p_i >= 0
/// (Wu, Lin & Weng 2004, "Probability estimates for multi-class classification by pairwise
/// coupling", JMLR 5, their second method; Chang & Lin, "Probability Estimates").
///
/// SvmModel is the plain-data form of libsvm's svm_model (dense support vectors); SvmPredictor
/// rebuilds an svm_model over copies of those arrays and predicts with libsvm's own functions, so a
/// model read from a file predicts exactly as the one just trained.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace underfoot::models::train {

struct SvmParams {
  /// Penalty of the C-SVC (the upper bound of every dual coefficient), > 0.
  double C = 1.0;
  /// RBF width in K(u, v) = exp(-gamma ||u - v||^2), >= 0. 0 = scikit-learn's gamma="scale":
  /// 1 / (dim * Var(Z)), Var the population variance of all entries of the (standardised, if so
  /// configured) training matrix Z, and 1 if that variance is 0. On z-scored features this is
  /// 1 / (number of non-constant features).
  double gamma = 0.0;
  /// z-score every feature with the training mean and population standard deviation (a constant
  /// feature is divided by 1, as sklearn's StandardScaler); stored in the model, applied to queries.
  bool standardize = true;
  /// Fit Platt sigmoids (libsvm -b 1) and predict probabilities by pairwise coupling; false:
  /// probabilities are the one-hot of the vote.
  bool probability = true;
  /// libsvm's kernel cache in MB (-m), > 0.
  double cache_mb = 100.0;
  /// Stopping tolerance of libsvm's SMO solver (-e), > 0.
  double tolerance = 1e-3;
  /// Seeds the C library's rand(), which libsvm's probability cross-validation uses (see TrainSvm).
  std::uint64_t seed = 1;

  bool operator==(const SvmParams&) const = default;
};

/// A fitted RBF C-SVC as plain arrays, laid out as libsvm's svm_model. Only the classes that had
/// training rows take part ("trained classes", `label`, ascending class indices); the others are
/// never predicted. With one trained class there are no support vectors and no pairs.
struct SvmModel {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  /// The gamma the kernel uses (params.gamma, or the "scale" rule's value).
  double kernel_gamma = 0.0;
  /// Standardisation (empty when not standardised): z_j = (x_j - mean_j) / scale_j.
  std::vector<double> mean, scale;
  /// The k trained classes, ascending (libsvm's label).
  std::vector<std::int32_t> label;
  /// Support vectors per trained class (libsvm's nSV), summing to l.
  std::vector<std::int32_t> n_sv;
  /// l x dim, row-major, in the standardised space, grouped by class in `label` order (libsvm's SV).
  std::vector<double> support_vectors;
  /// (k - 1) x l, row-major (libsvm's sv_coef: y_t a_t of every pair the vector takes part in).
  std::vector<double> sv_coef;
  /// k (k - 1) / 2 offsets of the pairs (0,1), (0,2), ..., (0,k-1), (1,2), ... (libsvm's rho).
  std::vector<double> rho;
  /// Platt sigmoid A and B per pair; empty without probabilities (libsvm's probA, probB).
  std::vector<double> prob_a, prob_b;

  [[nodiscard]] std::size_t NumTrainedClasses() const { return label.size(); }
  [[nodiscard]] std::size_t NumPairs() const { return label.size() < 2 ? 0 : label.size() * (label.size() - 1) / 2; }
  [[nodiscard]] std::size_t NumSupportVectors() const { return dim == 0 ? 0 : support_vectors.size() / dim; }
};

/// Trains an RBF C-SVC with libsvm (svm_train, C_SVC, one-vs-one) on row-major X (rows x dim).
/// Input checks as ValidateFitInput; C, gamma, cache_mb and tolerance are checked and named.
/// The rows are handed to libsvm grouped by class (stable), so libsvm's label order is ascending,
/// as scikit-learn's. One trained class: no libsvm model (it cannot train one class).
///
/// Determinism: libsvm's probability cross-validation shuffles with the C library's rand(). With
/// params.probability, TrainSvm holds one process-wide mutex around svm_train and calls srand(seed)
/// inside it, so the same data and params give the same model whatever other fits run in parallel
/// (such fits run one at a time; other code of the process calling rand() at the same moment would
/// still disturb it). Without probabilities libsvm draws no random numbers and fits run
/// concurrently. libsvm's console output is silenced once (svm_set_print_string_function).
SvmModel TrainSvm(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                  std::span<const std::int32_t> y, std::size_t num_classes, const SvmParams& params = {});

/// Throws std::invalid_argument naming the first parameter out of range ("params.C = 0 must be a
/// finite number > 0"); `where` starts the message.
void ValidateSvmParams(const char* where, const SvmParams& params);

/// libsvm's svm_model rebuilt over copies of an SvmModel's arrays (free_sv = 0: the node and
/// coefficient arrays belong to this object), for prediction with libsvm's functions. Thread-safe
/// for concurrent predictions. The model must be consistent (sizes as documented on SvmModel);
/// the loader checks that before building one.
class SvmPredictor {
 public:
  SvmPredictor();
  explicit SvmPredictor(const SvmModel& model);
  SvmPredictor(SvmPredictor&&) noexcept;
  SvmPredictor& operator=(SvmPredictor&&) noexcept;
  SvmPredictor(const SvmPredictor&) = delete;
  SvmPredictor& operator=(const SvmPredictor&) = delete;
  ~SvmPredictor();

  [[nodiscard]] bool Empty() const { return impl_ == nullptr; }
  /// f_ij(x) of every pair of trained classes (NumPairs() values, order as rho), on raw x (the
  /// standardisation is applied here): libsvm's svm_predict_values.
  void DecisionValues(std::span<const double> x, std::span<double> out) const;
  /// The one-vs-one vote (libsvm's svm_predict; ties to the smallest class).
  [[nodiscard]] std::int32_t Vote(std::span<const double> x) const;
  /// Writes num_classes probabilities and returns their argmax (ties to the smallest class): with
  /// Platt sigmoids libsvm's svm_predict_probability, scattered to class indices (classes without
  /// training rows get 0); without, the one-hot of the vote.
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace underfoot::models::train
