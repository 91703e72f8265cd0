#include "underfoot/eval/metrics.hpp"

#include <stdexcept>
#include <string>

#include "underfoot/eval/metrics_json.hpp"

namespace underfoot::eval {

void BinaryCounts::Add(bool truth_positive, bool predicted_positive) {
  if (truth_positive) {
    (predicted_positive ? tp : fn)++;
  } else {
    (predicted_positive ? fp : tn)++;
  }
}

double BinaryCounts::Accuracy() const {
  const std::size_t total = tp + tn + fp + fn;
  return total == 0 ? 0.0 : static_cast<double>(tp + tn) / static_cast<double>(total);
}

double BinaryCounts::Precision() const {
  return tp + fp == 0 ? 0.0 : static_cast<double>(tp) / static_cast<double>(tp + fp);
}

double BinaryCounts::Recall() const {
  return tp + fn == 0 ? 0.0 : static_cast<double>(tp) / static_cast<double>(tp + fn);
}

ConfusionMatrix::ConfusionMatrix(std::size_t num_classes) : n_(num_classes), counts_(num_classes * num_classes, 0) {}

void ConfusionMatrix::Add(std::int32_t truth, std::int32_t predicted) {
  if (truth < 0 || predicted < 0 || static_cast<std::size_t>(truth) >= n_ ||
      static_cast<std::size_t>(predicted) >= n_) {
    throw std::out_of_range("ConfusionMatrix::Add: class " + std::to_string(truth) + " -> " +
                            std::to_string(predicted) + " outside 0.." + std::to_string(n_ == 0 ? 0 : n_ - 1));
  }
  ++counts_[static_cast<std::size_t>(truth) * n_ + static_cast<std::size_t>(predicted)];
}

std::size_t ConfusionMatrix::Total() const {
  std::size_t t = 0;
  for (const auto c : counts_) t += c;
  return t;
}

double ConfusionMatrix::RowNormalised(std::size_t truth, std::size_t predicted) const {
  std::size_t row = 0;
  for (std::size_t j = 0; j < n_; ++j) row += Count(truth, j);
  return row == 0 ? 0.0 : static_cast<double>(Count(truth, predicted)) / static_cast<double>(row);
}

double ConfusionMatrix::MeanDiagonalAccuracy() const {
  if (n_ == 0) return 0.0;
  double s = 0.0;
  for (std::size_t c = 0; c < n_; ++c) s += RowNormalised(c, c);
  return s / static_cast<double>(n_);
}

double ConfusionMatrix::Accuracy() const {
  const std::size_t total = Total();
  std::size_t correct = 0;
  for (std::size_t c = 0; c < n_; ++c) correct += Count(c, c);
  return total == 0 ? 0.0 : static_cast<double>(correct) / static_cast<double>(total);
}

double ConfusionMatrix::Precision(std::size_t c) const {
  std::size_t column = 0;
  for (std::size_t i = 0; i < n_; ++i) column += Count(i, c);
  return column == 0 ? 0.0 : static_cast<double>(Count(c, c)) / static_cast<double>(column);
}

double ConfusionMatrix::F1(std::size_t c) const {
  const double p = Precision(c), r = Recall(c);
  return p + r == 0.0 ? 0.0 : 2.0 * p * r / (p + r);
}

std::size_t ConfusionMatrix::Support(std::size_t c) const {
  std::size_t row = 0;
  for (std::size_t j = 0; j < n_; ++j) row += Count(c, j);
  return row;
}

double ConfusionMatrix::AveragePrecision() const {
  if (n_ == 0) return 0.0;
  double s = 0.0;
  for (std::size_t c = 0; c < n_; ++c) s += Precision(c);
  return s / static_cast<double>(n_);
}

}  // namespace underfoot::eval

namespace underfoot::eval {

nlohmann::json ConfusionJson(const ConfusionMatrix& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t t = 0; t < m.num_classes(); ++t) {
    nlohmann::json row = nlohmann::json::array();
    for (std::size_t p = 0; p < m.num_classes(); ++p) row.push_back(m.Count(t, p));
    rows.push_back(row);
  }
  return rows;
}

}  // namespace underfoot::eval
