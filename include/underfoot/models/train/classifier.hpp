#pragma once
/// One interface over the host-side classifiers (random forest, Gaussian naive Bayes, kNN), for
/// the pipeline/CLI edge where a recipe chooses the model (docs/models.md). Inference on the
/// microcontroller uses the plain-data views directly (models/random_forest.hpp,
/// models/gaussian_nb.hpp, models/knn.hpp); this layer owns the arrays, fits them, and saves and
/// loads them as the model file kind "classifier" (io/model_file.hpp) with a JSON payload whose
/// "type" field names the model.
///
/// Every model maps a row x of Dim() doubles to a label in 0..NumClasses()-1 and to class
/// probabilities; Predict(x) == PredictProba(x, out) (the returned label). A class without training
/// rows is allowed: none of the models ever predicts it (probability 0).
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <span>
#include <string_view>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "underfoot/models/train/gaussian_nb_train.hpp"
#include "underfoot/models/train/knn_train.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace underfoot::models::train {

struct KnnParams {
  /// Neighbours voting, 1..kMaxK and at most the number of training rows.
  std::size_t k = 3;
  /// z-score every feature with the training mean and population standard deviation (a constant
  /// feature is divided by 1, as sklearn's StandardScaler); stored in the model and applied to
  /// every query.
  bool standardize = true;

  bool operator==(const KnnParams&) const = default;
};

/// The model a recipe asks for, with its parameters.
using ModelSpec = std::variant<RandomForestParams, GaussianNbParams, KnnParams>;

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
  /// "random_forest", "gaussian_nb" or "knn" (the payload's "type").
  [[nodiscard]] virtual std::string_view Kind() const = 0;
  /// The whole fitted model (and its parameters) as the model-file payload.
  [[nodiscard]] virtual nlohmann::json ToJson() const = 0;
  /// One importance per feature summing to 1 where the model defines them (random forest:
  /// mean decrease in impurity), empty otherwise.
  [[nodiscard]] virtual std::vector<double> FeatureImportances() const { return {}; }
  /// The spec this model was made from.
  [[nodiscard]] virtual ModelSpec Spec() const = 0;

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
  /// Rebuilds a fitted forest from ToJson(); throws std::invalid_argument naming the field.
  static std::unique_ptr<RandomForestClassifier> FromJson(const nlohmann::json& payload);

 private:
  RandomForestParams params_;
  RandomForestModel model_;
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
  static std::unique_ptr<KnnClassifier> FromJson(const nlohmann::json& payload);

 private:
  KnnParams params_;
  LabelledSet set_;
  std::vector<double> mean_;
  std::vector<double> scale_;
};

/// An unfitted classifier for the spec.
std::unique_ptr<Classifier> MakeClassifier(const ModelSpec& spec);

/// A fitted classifier from its ToJson() payload (dispatching on "type"). Validates every size and
/// index (forest: child indices after their parent and inside its tree, feature < dim,
/// class < num_classes) and throws std::invalid_argument naming the field.
std::unique_ptr<Classifier> ClassifierFromJson(const nlohmann::json& payload);

/// Writes a fitted classifier as a model file of kind "classifier". Throws std::logic_error if it
/// is not fitted, io::ModelFileError on I/O failure.
void SaveClassifier(const std::filesystem::path& path, const Classifier& classifier);

/// Reads a model file written by SaveClassifier. Throws io::ModelFileError naming the file and
/// the problem (envelope damage, or the payload field that is missing or out of range).
std::unique_ptr<Classifier> LoadClassifier(const std::filesystem::path& path);

}  // namespace underfoot::models::train
