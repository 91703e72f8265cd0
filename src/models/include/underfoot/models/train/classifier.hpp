#pragma once
/// One interface over the host-side classifiers (random forest, Gaussian naive Bayes, kNN, RBF
/// SVM, MLP, multinomial logistic regression, decision tree, xgboost), for the pipeline/CLI edge where a recipe chooses
/// the model (docs/models.md). Inference on the microcontroller uses the plain-data views directly
/// (models/random_forest.hpp, models/gaussian_nb.hpp, models/knn.hpp; the SVM is host-only, through libsvm); this layer
/// owns the arrays, fits them, and saves and loads them as the model file kind "classifier" (io/model_file.hpp) with a
/// JSON payload whose "type" field names the model.
///
/// Every model maps a row x of Dim() doubles to a label in 0..NumClasses()-1 and to class
/// probabilities; Predict(x) == PredictProba(x, out) (the returned label). A class without training
/// rows is allowed: none of the models ever predicts it (probability 0).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "underfoot/models/train/config_visitor.hpp"
#include "underfoot/models/train/decision_tree_train.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"
#include "underfoot/models/train/gaussian_nb_train.hpp"
#include "underfoot/models/train/knn_filter_build.hpp"
#include "underfoot/models/train/knn_train.hpp"
#include "underfoot/models/train/logistic_regression_train.hpp"
#include "underfoot/models/train/mlp_train.hpp"
#include "underfoot/models/train/random_forest_train.hpp"
#include "underfoot/models/train/svm_train.hpp"
#include "underfoot/models/train/xgboost_train.hpp"

namespace underfoot::models::train {

/// Every kind of classifier, by the name a recipe's [model] type, `--model`, a model file's
/// payload "type" and the bindings use: the one list (Classifier::Kind returns one of these).
inline constexpr std::array<std::string_view, 9> kClassifierKinds = {
    "random_forest", "gaussian_nb", "knn", "svm", "mlp", "logistic_regression", "decision_tree", "xgboost", "knn_vote"};

/// Bounds of a classifier model file (docs/formats.md, "classifier"), checked by the loader
/// (ClassifierFromJson) before anything is allocated, and by SaveClassifier before a file is
/// written: features per row, classes (kNN: models::kMaxClasses = 32), units of an MLP layer
/// (MlpParams::hidden, ValidateMlpParams). Every other count (trees, nodes, support vectors,
/// training rows, layers, booster bytes) is the length of an array the payload holds, and is
/// checked against the sizes above before its values are copied, so a model file never asks for
/// more memory than about 3 times its own size beyond dim x classes doubles.
inline constexpr std::size_t kMaxClassifierDim = std::size_t{1} << 20;
inline constexpr std::size_t kMaxClassifierClasses = 1024;

/// How a kNN keeps its training rows and measures distances (KnnParams::precision):
/// "double": as given, distances in double (scikit-learn's neighbours, bit for bit);
/// "float": every row rounded once to float32 and the standardised query too, distances summed in
/// float32 (models/knn.hpp: one summation order on every machine, no contraction). The exported
/// model stores those float rows (half the flash) and answers exactly as the host does.
inline constexpr std::array<std::string_view, 2> kKnnPrecisions = {"double", "float"};

/// Which rows a kNN keeps as its references (KnnParams::references): "rows", every training row
/// (standardised, if so configured); "class_means", one pattern per class, the mean of that
/// class's rows (ReferencePatterns, knn_train.hpp): the foot-force method's online recognizer
/// ("kNN against reference patterns", k = 1), classes x features values instead of rows x features.
inline constexpr std::array<std::string_view, 2> kKnnReferences = {"rows", "class_means"};

struct KnnParams {
  /// Neighbours voting, 1..kMaxK and at most the number of training rows.
  std::size_t k = 3;
  /// z-score every feature with the training mean and population standard deviation (a constant
  /// feature is divided by 1, as sklearn's StandardScaler); stored in the model and applied to
  /// every query.
  bool standardize = true;
  /// One of kKnnPrecisions.
  std::string precision = "double";
  /// One of kKnnReferences; with "class_means", k is at most the number of classes.
  std::string references = "rows";

  bool operator==(const KnnParams&) const = default;
};

/// Groups a descriptor vote may have (kMaxVoteGroups kNN per model).
inline constexpr std::size_t kMaxVoteGroups = 64;

struct KnnVoteParams {
  /// Neighbours voting in each group's kNN, 1..kMaxK and at most the number of training rows.
  std::size_t k = 3;
  /// z-score every feature as KnnParams::standardize does (before the columns are split).
  bool standardize = true;
  /// How a recipe fills `groups` from its feature names (pipelines, recipe_model.cpp):
  /// "descriptor": one group per descriptor or statistic (`left.rms_curve_3` and `right.rms_curve_0`
  /// are both "rms", `left.std` is "std"); "channel": one group per channel (the name before the
  /// first '.'); "given": `groups` as written.
  std::string vote_by = "descriptor";
  /// The group, 0..G-1, of each feature column (every group holds a column); empty: one group of
  /// every column. Fit refuses a list whose length is not the number of columns.
  std::vector<std::size_t> groups;
  /// Seeds the choice among classes the rule leaves tied. The draw is seeded by this and the
  /// query's values, so a row always gets the same label.
  std::uint64_t seed = 1;
  /// One of kKnnPrecisions, for every group's kNN.
  std::string precision = "double";
  /// One of kKnnReferences, for every group's kNN (class means of the group's columns).
  std::string references = "rows";

  bool operator==(const KnnVoteParams&) const = default;
};

/// The model a recipe asks for, with its parameters.
using ModelSpec = std::variant<RandomForestParams, GaussianNbParams, KnnParams, SvmParams, MlpParams,
                               LogisticRegressionParams, DecisionTreeParams, XgboostParams, KnnVoteParams>;
// The alternatives are in the order of kClassifierKinds: spec.index() names its kind.
static_assert(std::variant_size_v<ModelSpec> == kClassifierKinds.size());

/// The default parameters of the model kind `kind` (one of kClassifierKinds), or nullopt.
std::optional<ModelSpec> DefaultModelSpec(std::string_view kind);

class Classifier {
 public:
  Classifier() = default;
  Classifier(const Classifier&) = delete;
  Classifier& operator=(const Classifier&) = delete;
  virtual ~Classifier() = default;

  /// Fits on row-major X (rows x dim) with labels y in 0..num_classes-1. Throws
  /// std::invalid_argument naming the row/column of a non-finite value or a label out of range,
  /// and any parameter that does not fit the data (e.g. kNN's k > rows).
  virtual void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                   std::span<const std::int32_t> y, std::size_t num_classes) = 0;
  /// The predicted label of x (Dim() values).
  [[nodiscard]] virtual std::int32_t Predict(std::span<const double> x) const;
  /// Writes NumClasses() probabilities into out[0..NumClasses()) and returns the predicted label.
  /// Throws std::logic_error if the model is not fitted, std::invalid_argument on wrong sizes.
  virtual std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const = 0;
  [[nodiscard]] virtual std::size_t NumClasses() const = 0;
  /// Features per row; 0 until fitted.
  [[nodiscard]] virtual std::size_t Dim() const = 0;
  /// "random_forest", "gaussian_nb", "knn", "svm", "mlp", "logistic_regression", "decision_tree" or
  /// "xgboost" (the payload's "type").
  [[nodiscard]] virtual std::string_view Kind() const = 0;
  /// The whole fitted model (and its parameters) as the model-file payload.
  [[nodiscard]] virtual nlohmann::json ToJson() const = 0;
  /// One importance per feature summing to 1 where the model defines them (random forest:
  /// mean decrease in impurity), empty otherwise.
  [[nodiscard]] virtual std::vector<double> FeatureImportances() const { return {}; }
  /// The spec this model was made from.
  [[nodiscard]] virtual ModelSpec Spec() const = 0;

  /// Adds class NumClasses() from its rows (rows x Dim(), row-major) without refitting the other
  /// classes (docs/open_set.md, "Learning a new terrain"); returns false, changing nothing, for a
  /// kind that cannot (its caller refits it). `fitted_rows` is how many rows the model was fitted
  /// on (naive Bayes' priors are counts). Throws std::invalid_argument on a non-finite value.
  virtual bool AddClass(std::span<const double> X_row_major, std::size_t rows, std::size_t fitted_rows) {
    (void)X_row_major;
    (void)rows;
    (void)fitted_rows;
    return false;
  }
  /// Removes class c, the classes above it moving down by one; false, changing nothing, for a kind
  /// that cannot.
  virtual bool RemoveClass(std::size_t c, std::size_t fitted_rows) {
    (void)c;
    (void)fitted_rows;
    return false;
  }

  /// Progress of the next Fit calls (random forest: trees done / total; others: (1, 1) at the end).
  void SetFitProgress(FitProgress progress) { progress_ = std::move(progress); }

 protected:
  /// Throws unless fitted and x / out have the right sizes; `where` names the caller.
  void CheckQuery(std::string_view where, std::span<const double> x, std::span<double> out) const;
  FitProgress progress_;
};

class RandomForestClassifier final : public Classifier {
 public:
  explicit RandomForestClassifier(const RandomForestParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "random_forest"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] std::vector<double> FeatureImportances() const override { return model_.feature_importances; }
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const RandomForestModel& model() const { return model_; }
  /// Whether predictions run on the fast layout (models/fast_forest.hpp: the same labels and
  /// probabilities, bit for bit): every fitted forest, and a loaded one whose thresholds are float32
  /// values (the trainer's always are); otherwise they run on ForestPredictProba.
  [[nodiscard]] bool UsesFastForest() const { return fast_.has_value(); }
  /// Rebuilds a fitted forest from ToJson(); throws std::invalid_argument naming the field.
  static std::unique_ptr<RandomForestClassifier> FromJson(const nlohmann::json& payload);

 private:
  void BuildFast();
  RandomForestParams params_;
  RandomForestModel model_;
  std::optional<FastForestStorage> fast_;
};

class GaussianNbClassifier final : public Classifier {
 public:
  explicit GaussianNbClassifier(const GaussianNbParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes(); }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "gaussian_nb"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const GaussianNbModel& model() const { return model_; }
  /// The class's prior, mean and variance as sklearn's GaussianNB.partial_fit would give a class
  /// first seen in this batch (sklearn/naive_bayes.py `_update_mean_variance` from empty), its
  /// variance smoothed by var_smoothing x the largest variance of its own rows; the priors
  /// become counts over fitted_rows + rows.
  bool AddClass(std::span<const double> X_row_major, std::size_t rows, std::size_t fitted_rows) override;
  bool RemoveClass(std::size_t c, std::size_t fitted_rows) override;
  static std::unique_ptr<GaussianNbClassifier> FromJson(const nlohmann::json& payload);

 private:
  GaussianNbParams params_;
  GaussianNbModel model_;
};

/// kNN over the existing BasicKnnModelView / LabelledSet (models/knn.hpp: Euclidean, ties to the
/// earlier row and the smallest class), on z-scored features when params.standardize.
class KnnClassifier final : public Classifier {
 public:
  explicit KnnClassifier(const KnnParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return set_.num_classes(); }
  [[nodiscard]] std::size_t Dim() const override { return set_.dim(); }
  [[nodiscard]] std::string_view Kind() const override { return "knn"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  /// The stored (standardised, if so configured) training rows.
  [[nodiscard]] const LabelledSet& set() const { return set_; }
  /// Per-feature mean and scale of the standardisation (empty when standardize is false).
  [[nodiscard]] const std::vector<double>& mean() const { return mean_; }
  [[nodiscard]] const std::vector<double>& scale() const { return scale_; }
  /// precision "float": the rows as float32 (what the distances use); empty for "double".
  [[nodiscard]] const std::vector<float>& rows_f32() const { return rows_f32_; }
  /// Whether queries skip the rows proven too far (models/knn_filter.hpp: the same neighbours, bit for
  /// bit): precision "double" whenever the filter can be built (finite rows within kKnnFilterMaxValue).
  [[nodiscard]] bool UsesFilter() const { return filter_.has_value(); }
  /// Stores the class's rows, standardised with the existing mean and scale (references =
  /// "class_means": their mean, one row).
  bool AddClass(std::span<const double> X_row_major, std::size_t rows, std::size_t fitted_rows) override;
  bool RemoveClass(std::size_t c, std::size_t fitted_rows) override;
  static std::unique_ptr<KnnClassifier> FromJson(const nlohmann::json& payload);

 private:
  void BuildFilter();
  [[nodiscard]] std::int32_t PredictStandardised(std::span<const double> z, std::span<double> out) const;
  KnnParams params_;
  LabelledSet set_;
  std::vector<float> rows_f32_;
  std::vector<double> mean_;
  std::vector<double> scale_;
  std::optional<KnnFilterStorage> filter_;
};

/// The foot-force method's fused decision as a classifier: one kNN per group of feature columns (the
/// method: one per descriptor, k = 3), each giving its vote shares, fused per query by
/// models::FuseDescriptorVotes (descriptor_fusion.hpp: "the class that any classifier confirms as
/// positive, else the majority class, else a random choice among the tied classes"). The
/// probabilities are the mean vote shares over the groups; the label is the rule's, which can
/// differ from their argmax (a class confirmed by one group beats a class predicted by more).
class KnnVoteClassifier final : public Classifier {
 public:
  explicit KnnVoteClassifier(const KnnVoteParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return num_classes_; }
  [[nodiscard]] std::size_t Dim() const override { return dim_; }
  [[nodiscard]] std::string_view Kind() const override { return "knn_vote"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  /// Each group's columns, in order (after Fit or FromJson).
  [[nodiscard]] const std::vector<std::vector<std::size_t>>& group_columns() const { return group_columns_; }
  /// Each group's (standardised) training rows.
  [[nodiscard]] const std::vector<LabelledSet>& sets() const { return sets_; }
  /// precision "float": each group's rows as float32 (what its distances use); empty for "double".
  [[nodiscard]] const std::vector<std::vector<float>>& sets_f32() const { return sets_f32_; }
  /// The standardisation (empty when standardize is false).
  [[nodiscard]] const std::vector<double>& mean() const { return mean_; }
  [[nodiscard]] const std::vector<double>& scale() const { return scale_; }
  static std::unique_ptr<KnnVoteClassifier> FromJson(const nlohmann::json& payload);

 private:
  /// Splits the standardised rows (rows x dim_) into the groups' sets; group_columns_ from params_.
  void Build(std::span<const double> z_rows, std::span<const std::int32_t> labels);
  KnnVoteParams params_;
  std::size_t dim_ = 0, num_classes_ = 0;
  std::vector<std::vector<std::size_t>> group_columns_;
  std::vector<LabelledSet> sets_;
  std::vector<std::vector<float>> sets_f32_;
  std::vector<double> mean_, scale_;
  /// The standardised training rows as given (what the payload stores).
  std::vector<double> rows_;
  std::vector<std::int32_t> labels_;
};

/// The groups of `groups` (one id per column) as column lists; empty `groups`: one group of every
/// column. Throws std::invalid_argument saying what is wrong (no prefix: callers add theirs) when
/// its length is not `dim`, an id is kMaxVoteGroups or more, or an id below the largest holds no
/// column.
std::vector<std::vector<std::size_t>> VoteGroupColumns(std::span<const std::size_t> groups, std::size_t dim);

/// RBF C-SVC trained by libsvm (svm_train, one-vs-one; svm_train.hpp has the maths and the
/// references), on z-scored features when params.standardize.
///
/// PredictProba: with params.probability, libsvm's svm_predict_probability (Platt sigmoids per pair,
/// Wu-Lin-Weng pairwise coupling); the returned label is always the argmax of the written
/// probabilities (ties to the smallest class), so label and probabilities agree. That label can
/// differ from the one-vs-one vote (VotePredict, libsvm's svm_predict, scikit-learn's SVC.predict)
/// for points near a boundary (a test counts it). Without probabilities, the label is the vote and
/// the probabilities are its one-hot. A class without training rows is never predicted (probability
/// 0); with one trained class, that class is predicted with probability 1.
/// Fit holds a process-wide lock and seeds rand() (libsvm's probability cross-validation uses it):
/// deterministic, and SVM fits of different threads run one after the other (TrainSvm).
class SvmClassifier final : public Classifier {
 public:
  explicit SvmClassifier(const SvmParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "svm"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const SvmModel& model() const { return model_; }
  /// The classes that had training rows, ascending (the classes of DecisionValues' pairs).
  [[nodiscard]] const std::vector<std::int32_t>& TrainedClasses() const { return model_.label; }
  /// Number of one-vs-one decision values, k (k - 1) / 2 for k = TrainedClasses().size().
  [[nodiscard]] std::size_t NumPairs() const { return model_.NumPairs(); }
  /// Writes the one-vs-one decision values f_ij(x) = sum_t y_t a_t K(x_t, z(x)) - rho_ij of the
  /// pairs i < j of TrainedClasses(), in the order (0,1), (0,2), ..., (0,k-1), (1,2), ...
  /// (f_ij > 0 votes for i) into out[0..NumPairs()): libsvm's svm_predict_values, and, when every
  /// class has rows, scikit-learn's SVC.decision_function with decision_function_shape="ovo" for
  /// three or more classes (for two, sklearn returns -f_01). Same errors as PredictProba.
  void DecisionValues(std::span<const double> x, std::span<double> out) const;
  /// The one-vs-one vote (libsvm's svm_predict, ties to the smallest class).
  [[nodiscard]] std::int32_t VotePredict(std::span<const double> x) const;
  /// Rebuilds a fitted SVM from ToJson() without re-training; throws std::invalid_argument naming
  /// the field.
  static std::unique_ptr<SvmClassifier> FromJson(const nlohmann::json& payload);

 private:
  SvmParams params_;
  SvmModel model_;
  SvmPredictor predictor_;
};

/// Fully connected ReLU network with softmax output trained by Adam with inverted dropout
/// (mlp_train.hpp has the formulas and references), on z-scored inputs when params.standardize.
/// Output units exist for the classes with training rows only (the others get probability 0).
class MlpClassifier final : public Classifier {
 public:
  explicit MlpClassifier(MlpParams params = {}) : params_(std::move(params)) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "mlp"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const MlpModel& model() const { return model_; }
  static std::unique_ptr<MlpClassifier> FromJson(const nlohmann::json& payload);

 private:
  MlpParams params_;
  MlpModel model_;
};

/// Multinomial L2 logistic regression fitted by L-BFGS (logistic_regression_train.hpp), sklearn's
/// objective; classes without rows get probability 0.
class LogisticRegressionClassifier final : public Classifier {
 public:
  explicit LogisticRegressionClassifier(const LogisticRegressionParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "logistic_regression"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const LogisticRegressionModel& model() const { return model_; }
  static std::unique_ptr<LogisticRegressionClassifier> FromJson(const nlohmann::json& payload);

 private:
  LogisticRegressionParams params_;
  LogisticRegressionModel model_;
};

/// One CART tree grown by the random-forest trainer (decision_tree_train.hpp); probabilities are
/// the leaf's training class fractions (sklearn's DecisionTreeClassifier.predict_proba).
class DecisionTreeClassifier final : public Classifier {
 public:
  explicit DecisionTreeClassifier(const DecisionTreeParams& params = {}) : params_(params) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.tree.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.tree.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "decision_tree"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] std::vector<double> FeatureImportances() const override { return model_.tree.feature_importances; }
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const DecisionTreeModel& model() const { return model_; }
  static std::unique_ptr<DecisionTreeClassifier> FromJson(const nlohmann::json& payload);

 private:
  DecisionTreeParams params_;
  DecisionTreeModel model_;
};

/// Gradient-boosted trees by libxgboost 1.7 (xgboost_train.hpp), multi:softprob over the classes
/// with training rows. The payload embeds the booster's UBJSON bytes in base64; the fitted model
/// predicts through a booster loaded from those bytes, so save -> load is bit-identical.
class XgboostClassifier final : public Classifier {
 public:
  explicit XgboostClassifier(XgboostParams params = {}) : params_(std::move(params)) {}
  void Fit(std::span<const double> X_row_major, std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
           std::size_t num_classes) override;
  std::int32_t PredictProba(std::span<const double> x, std::span<double> out) const override;
  [[nodiscard]] std::size_t NumClasses() const override { return model_.num_classes; }
  [[nodiscard]] std::size_t Dim() const override { return model_.dim; }
  [[nodiscard]] std::string_view Kind() const override { return "xgboost"; }
  [[nodiscard]] nlohmann::json ToJson() const override;
  [[nodiscard]] ModelSpec Spec() const override { return params_; }
  [[nodiscard]] const XgboostModel& model() const { return model_; }
  /// Rebuilds the booster from the payload; a damaged "booster" field is refused naming it.
  static std::unique_ptr<XgboostClassifier> FromJson(const nlohmann::json& payload);

 private:
  XgboostParams params_;
  XgboostModel model_;
};

/// The spec's parameters as a fitted model's payload stores them under "params".
nlohmann::json ModelSpecParams(const ModelSpec& spec);
/// Declares the parameters of spec's kind to `v` (config_visitor.hpp), into v's current table:
/// each key, the range a recipe may set and one line of doc. A recipe's [model] table, a model
/// file's "params" and ModelSpecParams all read this one declaration.
void DescribeModel(ModelSpec& spec, ConfigVisitor& v);

/// An unfitted classifier for the spec.
std::unique_ptr<Classifier> MakeClassifier(const ModelSpec& spec);

/// A fitted classifier from its ToJson() payload (dispatching on "type"). Validates every size and
/// index (forest: child indices after their parent and inside its tree, feature < dim,
/// class < num_classes) and throws std::invalid_argument naming the field. A model file's payload
/// goes through io::ClassifierFromPayload (io/classifier_file.hpp), which also checks the names
/// the file keeps and names the file in every refusal.
std::unique_ptr<Classifier> ClassifierFromJson(const nlohmann::json& payload);

}  // namespace underfoot::models::train
