#pragma once
/// The models that fit only the classes with training rows (multinomial logistic regression, the
/// MLP, xgboost) have one output per trained class: this maps the labels of a training set to those
/// outputs, and a prediction's outputs back to the full class list, where a class without training
/// rows keeps probability 0 and is never predicted. The softmax of the outputs is the max-shifted
/// one, p_u = exp(z_u - max z) / sum_v exp(z_v - max z) (C. M. Bishop, "Pattern Recognition and
/// Machine Learning", 2006, eq. 4.104), the sum taken in output order.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

namespace underfoot::models::train {

/// The classes with training rows and the model output of each.
struct ClassMap {
  /// The classes with training rows, ascending: model output u is class classes[u].
  std::vector<std::int32_t> classes;
  /// The output of each class 0..num_classes-1; -1 for a class without training rows.
  std::vector<std::int32_t> output_of;

  /// The output of `label`, a class with training rows.
  [[nodiscard]] std::int32_t Output(std::int32_t label) const { return output_of[static_cast<std::size_t>(label)]; }
};

/// The classes of the labels y (each in 0..num_classes-1, as ValidateFitInput checks).
ClassMap MapTrainedClasses(std::span<const std::int32_t> y, std::size_t num_classes);

/// The start of training a model over the trained classes (LogisticRegressionModel, MlpModel,
/// XgboostModel): sets its dim, num_classes and classes, and returns the map of the labels y.
template <class Model>
ClassMap StartTraining(Model& model, std::size_t dim, std::span<const std::int32_t> y, std::size_t num_classes) {
  ClassMap map = MapTrainedClasses(y, num_classes);
  model.dim = dim;
  model.num_classes = num_classes;
  model.classes = map.classes;
  return map;
}

/// The start of a prediction over the trained classes: zeroes out[0..num_classes) and, when a
/// single class was trained, gives it probability 1 and returns it (nothing is left to compute);
/// nullopt otherwise.
std::optional<std::int32_t> StartPrediction(std::span<const std::int32_t> classes, std::size_t num_classes,
                                            std::span<double> out);

/// The softmax of z in place (non-empty; the running maximum starts at z[0]).
void SoftmaxInPlace(std::span<double> z);

/// Where the softmax copies of the three models differed; each keeps its own (kLogisticRegressionSoftmax,
/// kMlpSoftmax, kXgboostSoftmax), so that its outputs stay bit-identical to what it always computed.
struct SoftmaxVariant {
  /// Where the running maximum of the scores starts. std::max keeps its first argument when the
  /// second is NaN, so the two differ only for a NaN first score (every probability is NaN then).
  enum class MaxFrom { kFirstScore, kMinusInfinity } max_from;
  /// What the predicted output is the largest of (ties to the first output): the scores, their
  /// exponentials exp(z_u - max z), or the probabilities. Rounding can make two values equal in one
  /// of these and not in another, and only then do they pick different outputs.
  enum class ArgmaxOf { kScores, kExponentials, kProbabilities } argmax_of;
};

/// The softmax of the scores z (one per trained class, overwritten) written to out[classes[u]];
/// returns the predicted class. The other classes of out are left as they are (StartPrediction
/// zeroes them).
std::int32_t SoftmaxToClasses(std::span<const std::int32_t> classes, std::span<double> z, SoftmaxVariant variant,
                              std::span<double> out);

}  // namespace underfoot::models::train
