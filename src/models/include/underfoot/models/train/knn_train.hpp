#pragma once
/// Host-side training data for kNN models: an owning labelled set whose View() is the plain-data
/// model that inference (models/knn.hpp) reads. "Training" a kNN is storing the set; the online
/// recognizer of the foot-force method keeps only one reference pattern per class (ReferencePatterns).
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "underfoot/models/knn.hpp"

namespace underfoot::models::train {

class LabelledSet {
 public:
  LabelledSet() = default;
  LabelledSet(std::size_t dim, std::size_t num_classes);

  /// Appends one row. Throws std::invalid_argument on a wrong dimension, a label out of range or a
  /// non-finite value.
  void Add(std::span<const double> x, std::int32_t label);

  [[nodiscard]] std::size_t dim() const { return dim_; }
  [[nodiscard]] std::size_t num_classes() const { return num_classes_; }
  [[nodiscard]] std::size_t rows() const { return labels_.size(); }
  [[nodiscard]] std::span<const double> Row(std::size_t r) const { return {features_.data() + r * dim_, dim_}; }
  [[nodiscard]] std::int32_t Label(std::size_t r) const { return labels_[r]; }
  [[nodiscard]] const std::vector<double>& features() const { return features_; }
  [[nodiscard]] const std::vector<std::int32_t>& labels() const { return labels_; }
  /// The plain-data kNN model over this set (valid while the set lives and is not changed).
  [[nodiscard]] KnnModelView View() const { return {features_, labels_, dim_, num_classes_}; }

 private:
  std::size_t dim_ = 0;
  std::size_t num_classes_ = 0;
  std::vector<double> features_;
  std::vector<std::int32_t> labels_;
};

/// One reference pattern per class: the mean of that class's rows. Throws std::invalid_argument
/// naming the class (by `class_names`, if given) that has no rows.
LabelledSet ReferencePatterns(const LabelledSet& set, std::span<const std::string> class_names = {});

}  // namespace underfoot::models::train
