#include "underfoot/models/train/knn_train.hpp"

#include <cmath>
#include <stdexcept>

namespace underfoot::models::train {

LabelledSet::LabelledSet(std::size_t dim, std::size_t num_classes) : dim_(dim), num_classes_(num_classes) {
  if (dim == 0) throw std::invalid_argument("LabelledSet: dim must be > 0");
  if (num_classes == 0 || num_classes > kMaxClasses) {
    throw std::invalid_argument("LabelledSet: num_classes must be in 1.." + std::to_string(kMaxClasses));
  }
}

void LabelledSet::Add(std::span<const double> x, std::int32_t label) {
  if (x.size() != dim_) {
    throw std::invalid_argument("LabelledSet::Add: row has " + std::to_string(x.size()) + " values, expected " +
                                std::to_string(dim_));
  }
  if (label < 0 || static_cast<std::size_t>(label) >= num_classes_) {
    throw std::invalid_argument("LabelledSet::Add: label " + std::to_string(label) + " out of 0.." +
                                std::to_string(num_classes_ - 1));
  }
  for (std::size_t j = 0; j < x.size(); ++j) {
    if (!std::isfinite(x[j])) {
      throw std::invalid_argument("LabelledSet::Add: value " + std::to_string(j) + " of row " + std::to_string(rows()) +
                                  " is not finite");
    }
  }
  features_.insert(features_.end(), x.begin(), x.end());
  labels_.push_back(label);
}

LabelledSet ReferencePatterns(const LabelledSet& set, std::span<const std::string> class_names) {
  LabelledSet refs(set.dim(), set.num_classes());
  std::vector<double> sum(set.dim() * set.num_classes(), 0.0);
  std::vector<std::size_t> count(set.num_classes(), 0);
  for (std::size_t r = 0; r < set.rows(); ++r) {
    const auto c = static_cast<std::size_t>(set.Label(r));
    const auto row = set.Row(r);
    for (std::size_t j = 0; j < set.dim(); ++j) sum[c * set.dim() + j] += row[j];
    ++count[c];
  }
  for (std::size_t c = 0; c < set.num_classes(); ++c) {
    if (count[c] == 0) {
      const std::string name = c < class_names.size() ? class_names[c] : "#" + std::to_string(c);
      throw std::invalid_argument("ReferencePatterns: class '" + name + "' has no training rows");
    }
    std::vector<double> mean(set.dim());
    for (std::size_t j = 0; j < set.dim(); ++j) mean[j] = sum[c * set.dim() + j] / static_cast<double>(count[c]);
    refs.Add(mean, static_cast<std::int32_t>(c));
  }
  return refs;
}

}  // namespace underfoot::models::train
