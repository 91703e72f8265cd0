#pragma once
/// "Never seen this ground" for any classifier (docs/open_set.md): a split-conformal unknown score.
///
/// The nonconformity score of a window combines what the classifier says with where the window lies:
/// - the probability part, 1 - max_c p(c | x), the classifier's own doubt;
/// - the distance part, the mean Euclidean distance from the window's z-scaled features to its k
///   nearest reference windows of the predicted class (a class-balanced reservoir of training
///   windows, z-scaled by the training mean and standard deviation).
/// Each part is mapped through its calibration CDF (so that both are on [0, 1]) and the two are
/// averaged; the average over the last `smoothing_windows` windows of one recording is the score.
/// Split-conformal p-value (Vovk, Gammerman & Shafer, "Algorithmic Learning in a Random World",
/// 2005, eq. 2.20; Angelopoulos & Bates, "A Gentle Introduction to Conformal Prediction", 2021,
/// section 1): p(s) = (1 + #{i : s_i >= s}) / (n + 1) over the n calibration scores s_i, the scores
/// of windows of runs that the scoring model was not fitted on. For ground like the calibration
/// runs', P(p <= alpha) <= alpha: a window is flagged unknown when p < alpha.
/// The choice of the two parts, their combination and the smoothing were measured on BorealTC with
/// one terrain held out (docs/open_set.md, "Which score").
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

namespace underfoot::models::train {

/// The sorted calibration scores, thinned to at most kMaxStored order statistics (evenly spaced
/// ranks, the smallest and the largest kept): exact below that, within 1 / kMaxStored above.
class ScoreTable {
 public:
  static constexpr std::size_t kMaxStored = 2048;
  ScoreTable() = default;
  /// From the scores in any order. Throws std::invalid_argument on a non-finite score.
  explicit ScoreTable(std::vector<double> scores);
  /// Calibration scores it stands for.
  [[nodiscard]] std::size_t count() const { return n_; }
  [[nodiscard]] const std::vector<double>& stored() const { return q_; }
  /// Share of the calibration scores <= s (0 for an empty table).
  [[nodiscard]] double Cdf(double s) const;
  /// (1 + #{s_i >= s}) / (n + 1); thinned, #{s_i >= s} is bounded from above (a p-value never
  /// smaller than the exact one). 1 for an empty table.
  [[nodiscard]] double PValue(double s) const;
  [[nodiscard]] nlohmann::json ToJson() const;
  /// Throws std::invalid_argument naming `where` for anything but a table ToJson writes.
  static ScoreTable FromJson(const nlohmann::json& j, const std::string& where);

 private:
  /// The rank (0-based, in the n scores) of stored value i.
  [[nodiscard]] std::size_t Rank(std::size_t i) const;
  std::size_t n_ = 0;
  std::vector<double> q_;
};

struct UnknownParams {
  double alpha = 0.01;                  ///< known ground is flagged at about this rate
  std::size_t smoothing_windows = 10;   ///< the score is the mean over the last this many windows
  std::size_t reference_windows = 512;  ///< per class, in the reservoir
  std::size_t neighbours = 5;           ///< k of the distance part
};

/// The reference windows of one model (class-balanced reservoir) and the calibration of its score.
class UnknownDetector {
 public:
  UnknownDetector() = default;
  /// The reference windows: per class, up to params.reference_windows of its rows drawn uniformly
  /// (seeded); the z-scaling from all rows. X is rows x dim, y in 0..num_classes-1. Not calibrated.
  /// Throws std::invalid_argument on a shape mismatch, a label out of range or a non-finite value.
  static UnknownDetector Reference(const UnknownParams& params, std::span<const double> X, std::size_t rows,
                                   std::size_t dim, std::span<const std::int32_t> y, std::size_t num_classes,
                                   std::uint64_t seed);

  /// Mean distance from x (dim raw features) to its k nearest reference windows of class `cls`,
  /// in z-scaled units; over every class's windows when `cls` has none.
  [[nodiscard]] double Distance(std::span<const double> x, std::int32_t cls) const;
  /// The unsmoothed combined score of a window from its probability part (1 - max p) and its
  /// distance part: (Cdf_probability + Cdf_distance) / 2. Needs Calibrate.
  [[nodiscard]] double Combine(double doubt, double distance) const;
  /// The smoothed score's p-value.
  [[nodiscard]] double PValue(double score) const { return score_.PValue(score); }

  /// Calibrates from the parts of n calibration windows (doubt[i], distance[i]) and their recording
  /// (group[i]; windows of one group in time order): the two part CDFs, then the table of smoothed
  /// combined scores. Throws std::invalid_argument when the sizes differ or n == 0.
  void Calibrate(std::span<const double> doubt, std::span<const double> distance, std::span<const std::uint32_t> group);
  /// The smoothed combined scores of windows in order of `group` (as Calibrate makes them).
  [[nodiscard]] std::vector<double> SmoothedScores(std::span<const double> doubt, std::span<const double> distance,
                                                   std::span<const std::uint32_t> group) const;

  /// A class learned in the field: class num_classes() with up to params.reference_windows of its
  /// rows (drawn uniformly, seeded; none: a class with no reference windows) as reference
  /// windows. The z-scaling and the calibration tables
  /// stay those of the training runs (docs/open_set.md, "Learning a new terrain").
  void AddClass(std::span<const double> X, std::size_t rows, std::uint64_t seed);
  /// Drops class c's reference windows; the classes above move down by one.
  void RemoveClass(std::size_t c);

  [[nodiscard]] bool calibrated() const { return score_.count() > 0; }
  [[nodiscard]] const UnknownParams& params() const { return params_; }
  [[nodiscard]] std::size_t dim() const { return mean_.size(); }
  [[nodiscard]] std::size_t num_classes() const { return class_rows_.size(); }
  [[nodiscard]] std::size_t reference_rows() const { return labels_.size(); }
  [[nodiscard]] std::size_t calibration_windows() const { return score_.count(); }
  /// Reference rows, raw features (row-major, reference_rows() x dim()), and their labels.
  [[nodiscard]] const std::vector<double>& reference() const { return raw_; }
  [[nodiscard]] const std::vector<std::int32_t>& reference_labels() const { return labels_; }

  [[nodiscard]] nlohmann::json ToJson() const;
  /// Throws std::invalid_argument naming `where` for a detector of another shape or a damaged one.
  static UnknownDetector FromJson(const nlohmann::json& j, std::size_t dim, std::size_t num_classes,
                                  const std::string& where);

 private:
  void Index();  ///< z-scaled rows and per-class row lists from raw_, labels_, mean_, scale_
  UnknownParams params_;
  std::vector<double> mean_, scale_;
  std::vector<double> raw_, z_;
  std::vector<std::int32_t> labels_;
  std::vector<std::vector<std::size_t>> class_rows_;
  ScoreTable doubt_, distance_, score_;
};

/// The running mean of the last N combined scores of one recording (Reset at a new recording or a
/// clock reset), the smoothing that Calibrate applies to the calibration windows.
class UnknownSmoother {
 public:
  explicit UnknownSmoother(std::size_t windows = 1) : ring_(windows == 0 ? 1 : windows, 0.0) {}
  void Reset() {
    filled_ = 0;
    next_ = 0;
  }
  double Step(double score);

 private:
  std::vector<double> ring_;
  std::size_t filled_ = 0, next_ = 0;
};

}  // namespace underfoot::models::train
