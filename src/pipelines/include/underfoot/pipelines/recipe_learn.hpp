#pragma once
/// Learning a new terrain in the field (docs/open_set.md, "Learning a new terrain"): a recipe
/// model takes a class it was never trained on from a few seconds of a recording, or drops a class
/// it learned so, without going back to the training data.
///
/// Per view: the class's windows join the view's reservoir (the class-balanced sample of training
/// windows the unknown score keeps as reference windows, at most unknown.reference_windows per
/// class), then the classifier takes the class: kNN and Gaussian naive Bayes incrementally
/// (Classifier::AddClass: the other classes unchanged), every other kind refitted on the reservoir
/// (every class's reservoir windows, the new one's included). The calibration of the unknown score
/// stays that of the training runs.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {

struct LearnReport {
  std::string name;
  bool forgot = false;
  /// Per model view: windows of the class it took (0: the recording had no window of that view,
  /// the view knows the class's name and never predicts it), and how ("incrementally", "refitted
  /// on the reservoir of N windows").
  std::vector<std::size_t> view_windows;
  std::vector<std::string> how;
  double seconds = 0.0;
};

/// Adds class `name` (CheckClassName) to every view of `model` from the windows of `recording`
/// (PredictRecording with features kept), the first `first_seconds` of its clock when given.
/// Throws std::invalid_argument for a bad name, a model without the reservoir (unknown.enabled =
/// false) or a recording with no window; DataError from reading it.
LearnReport LearnClass(RecipeModel& model, const std::string& name, const RunInfo& recording,
                       std::optional<double> first_seconds, std::uint64_t seed = 1);

/// The same from windows already classified with their features kept (`underfoot stream`'s
/// `!learn`, which gathers them live): every window of `windows` is used. LearnClass is
/// PredictRecording, the windows of the first `first_seconds`, then this. `source` names where
/// the windows came from, for the error of an empty set ("learn: no window to learn NAME from in
/// SOURCE").
LearnReport LearnClassFromWindows(RecipeModel& model, const std::string& name,
                                  std::span<const WindowPrediction> windows, const std::string& source,
                                  std::uint64_t seed = 1);

/// The same from feature rows already computed: per view, `rows[v]` holds n[v] windows of that
/// view's columns (row-major). The block LearnClass and the open-set study's learning curve share.
void AddClassToView(RecipeModelView& view, std::span<const double> rows, std::size_t n, std::uint64_t seed,
                    std::string& how);

/// Drops learned class `name` from every view (its index freed, the classes above moving down).
/// Throws std::invalid_argument for a class the model does not have or one of the recipe's own
/// (retrain without it instead).
LearnReport ForgetClass(RecipeModel& model, const std::string& name);

/// The printed summary of a learn or forget.
std::string FormatLearn(const RecipeModel& model, const LearnReport& r);

}  // namespace underfoot::pipelines
