#include "underfoot/eval/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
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

namespace {

/// Scores with their side, sorted by score descending (ties: any order).
std::vector<std::pair<double, bool>> Ranked(std::span<const double> negative, std::span<const double> positive) {
  std::vector<std::pair<double, bool>> v;
  v.reserve(negative.size() + positive.size());
  for (const double s : negative) v.emplace_back(s, false);
  for (const double s : positive) v.emplace_back(s, true);
  std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  return v;
}

}  // namespace

double Auroc(std::span<const double> negative, std::span<const double> positive) {
  if (negative.empty() || positive.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto v = Ranked(negative, positive);
  // Walk down the thresholds; a block of tied scores adds its positives x the negatives above it
  // plus half its positives x its negatives.
  double pairs = 0.0, negatives_above = 0.0;
  for (std::size_t i = 0; i < v.size();) {
    std::size_t j = i;
    double pos = 0.0, neg = 0.0;
    while (j < v.size() && v[j].first == v[i].first) {
      (v[j].second ? pos : neg) += 1.0;
      ++j;
    }
    // The block's positives beat the negatives below it and tie with its own.
    pairs += pos * (static_cast<double>(negative.size()) - negatives_above - neg) + 0.5 * pos * neg;
    negatives_above += neg;
    i = j;
  }
  return pairs / (static_cast<double>(negative.size()) * static_cast<double>(positive.size()));
}

std::vector<std::pair<double, double>> RocCurve(std::span<const double> negative, std::span<const double> positive,
                                                std::size_t max_points) {
  std::vector<std::pair<double, double>> curve;
  if (negative.empty() || positive.empty()) return curve;
  const auto v = Ranked(negative, positive);
  curve.emplace_back(0.0, 0.0);
  double tp = 0.0, fp = 0.0;
  for (std::size_t i = 0; i < v.size();) {
    std::size_t j = i;
    while (j < v.size() && v[j].first == v[i].first) {
      (v[j].second ? tp : fp) += 1.0;
      ++j;
    }
    curve.emplace_back(fp / static_cast<double>(negative.size()), tp / static_cast<double>(positive.size()));
    i = j;
  }
  if (max_points >= 2 && curve.size() > max_points) {
    std::vector<std::pair<double, double>> thin;
    for (std::size_t k = 0; k < max_points; ++k) thin.push_back(curve[k * (curve.size() - 1) / (max_points - 1)]);
    curve = std::move(thin);
  }
  return curve;
}

}  // namespace underfoot::eval
