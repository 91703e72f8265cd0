#pragma once
/// Classification metrics in the shapes of the foot-force method.
#include <cstddef>
#include <cstdint>
#include <span>
#include <utility>
#include <vector>

namespace underfoot::eval {

/// Binary outcome counts; positive = the class under test.
struct BinaryCounts {
  std::size_t tp = 0, tn = 0, fp = 0, fn = 0;

  void Add(bool truth_positive, bool predicted_positive);
  /// (TP + TN) / (P + N).
  [[nodiscard]] double Accuracy() const;
  /// TP / (TP + FP); 0 when nothing was predicted positive.
  [[nodiscard]] double Precision() const;
  /// TP / (TP + FN); 0 when there are no positives.
  [[nodiscard]] double Recall() const;
};

/// Confusion matrix: rows are the true class, columns the predicted class.
class ConfusionMatrix {
 public:
  explicit ConfusionMatrix(std::size_t num_classes = 0);

  void Add(std::int32_t truth, std::int32_t predicted);
  [[nodiscard]] std::size_t num_classes() const { return n_; }
  [[nodiscard]] std::size_t Count(std::size_t truth, std::size_t predicted) const {
    return counts_[truth * n_ + predicted];
  }
  [[nodiscard]] std::size_t Total() const;
  /// Row-normalised entry: the share of true class `truth` predicted as `predicted` (0 for an empty row).
  [[nodiscard]] double RowNormalised(std::size_t truth, std::size_t predicted) const;
  /// Multi-class accuracy of the method: the mean of the diagonal of the row-normalised matrix
  /// (equal to the plain accuracy when every class has the same number of test samples).
  [[nodiscard]] double MeanDiagonalAccuracy() const;
  /// Plain accuracy: correct / total.
  [[nodiscard]] double Accuracy() const;
  /// Per-class precision TP_c / (column sum c); 0 for a class never predicted.
  [[nodiscard]] double Precision(std::size_t c) const;
  /// Per-class recall TP_c / (row sum c); 0 for a class without samples.
  [[nodiscard]] double Recall(std::size_t c) const { return RowNormalised(c, c); }
  /// Per-class F1 = 2 P R / (P + R); 0 when both are 0.
  [[nodiscard]] double F1(std::size_t c) const;
  /// Samples of true class c (row sum).
  [[nodiscard]] std::size_t Support(std::size_t c) const;
  /// Mean of the per-class precisions.
  [[nodiscard]] double AveragePrecision() const;

 private:
  std::size_t n_;
  std::vector<std::size_t> counts_;
};

/// Area under the ROC curve of a score where higher means "positive": the Mann-Whitney U statistic
/// over n_neg x n_pos pairs, P(pos > neg) + P(pos == neg) / 2 (Hanley & McNeil, Radiology 1982,
/// eq. 1; scikit-learn's roc_auc_score). NaN when either set is empty.
double Auroc(std::span<const double> negative, std::span<const double> positive);

/// The ROC curve of the same: (false positive rate, true positive rate) from (0, 0) to (1, 1),
/// a point at every distinct threshold (ties move together), thinned to at most `max_points`
/// evenly spaced in index (the ends kept). Empty when either set is empty.
std::vector<std::pair<double, double>> RocCurve(std::span<const double> negative, std::span<const double> positive,
                                                std::size_t max_points = 200);

}  // namespace underfoot::eval
