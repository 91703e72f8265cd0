#pragma once
/// Choosing the RBF SVM's C and gamma by repeated stratified k-fold cross-validation over a grid
/// (the skin-vibration method, issue 6: 10-fold CV repeated 10 times over about 50 settings, then a
/// refit on the whole training part). This is the grid search of C.-W. Hsu, C.-C. Chang and C.-J.
/// Lin, "A practical guide to support vector classification" (2003, section 3.2: exponentially
/// growing sequences of C and gamma, cross-validation accuracy per pair), with the folds repeated.
///
/// Each fold fits models::train::TrainSvm without probabilities (the CV score is the vote's
/// accuracy, as scikit-learn's GridSearchCV over SVC scores predict()), standardising with the
/// fold's training rows only. Fits run in parallel (libsvm is deterministic without
/// probabilities), and the result does not depend on the number of threads.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "underfoot/models/train/svm_train.hpp"

namespace underfoot::eval {

struct SvmGrid {
  std::vector<double> C;
  std::vector<double> gamma;
  /// The default grid: C = 2^-1, 2^1, ..., 2^11 and gamma = 2^-11, 2^-9, ..., 2^1 (7 x 7 = 49
  /// settings), Hsu, Chang & Lin's coarse grid narrowed to the range that z-scored descriptors of
  /// 6 to 18 dimensions use.
  static SvmGrid Default();
};

struct SvmGridCell {
  double C = 0.0;
  double gamma = 0.0;
  /// Mean and population standard deviation over all folds of all repeats of the fold accuracy.
  double mean_accuracy = 0.0;
  double std_accuracy = 0.0;
};

struct SvmGridSearchResult {
  /// One per setting, C-major (C[0] with every gamma, then C[1], ...).
  std::vector<SvmGridCell> cells;
  /// Index of the chosen cell: the highest mean accuracy; ties go to the earlier cell (smaller C,
  /// then smaller gamma: the smoother model), as scikit-learn's GridSearchCV ranks ties by order.
  std::size_t best = 0;
  [[nodiscard]] const SvmGridCell& Best() const { return cells[best]; }
};

/// `repeats` stratified k-fold assignments of the rows (fold of each row, 0..folds-1): in repeat r
/// the rows of each class, in the order of a Fisher-Yates shuffle seeded with the r-th output of a
/// SplitMix64 generator seeded with `seed`, are dealt
/// round-robin to the folds, each class continuing where the previous one stopped
/// (StratifiedGroupFolds with one group per row). Throws std::invalid_argument if folds < 2,
/// repeats < 1, or the smallest class has fewer rows than folds.
std::vector<std::vector<std::size_t>> RepeatedStratifiedFolds(std::span<const std::int32_t> y, std::size_t folds,
                                                              std::size_t repeats, std::uint64_t seed);

/// Cross-validated accuracy of every (C, gamma) of `grid` over the given fold assignments (each a
/// fold per row; one assignment per repeat). `base` supplies everything but C and gamma
/// (standardize, tolerance, cache); its probability flag is ignored (off). progress(done, total)
/// after each fit, serialised. Throws std::invalid_argument on an empty grid, a non-positive C or
/// gamma, or an assignment of the wrong length or with an empty fold.
SvmGridSearchResult SvmGridSearch(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                  std::span<const std::int32_t> y, std::size_t num_classes, const SvmGrid& grid,
                                  const std::vector<std::vector<std::size_t>>& assignments,
                                  const models::train::SvmParams& base = {}, std::size_t threads = 1,
                                  const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace underfoot::eval
