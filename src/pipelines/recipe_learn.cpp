#include "underfoot/pipelines/recipe_learn.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "underfoot/io/shown_text.hpp"

namespace underfoot::pipelines {

namespace {

[[noreturn]] void NoReservoir(const RecipeModelView& v) {
  throw std::invalid_argument(fmt::format(
      "the {} view has no reservoir of training windows to learn from ({}); train with the unknown score on "
      "(unknown.enabled = true, the default)",
      v.name, v.unknown_note.empty() ? std::string("no unknown score") : v.unknown_note));
}

/// Refits the view's classifier on its reservoir (every class's reference windows). Balancing the
/// classes by repeating a learned class's fewer windows was measured and made the learned class's
/// recall no better (docs/open_set.md).
void RefitOnReservoir(RecipeModelView& v, std::size_t num_classes, std::string& how) {
  const auto& det = *v.unknown;
  auto fresh = models::train::MakeClassifier(v.classifier->Spec());
  fresh->Fit(det.reference(), det.reference_rows(), det.dim(), det.reference_labels(), num_classes);
  v.classifier = std::move(fresh);
  how = fmt::format("refitted on the reservoir of {} windows", det.reference_rows());
}

}  // namespace

void AddClassToView(RecipeModelView& v, std::span<const double> rows, std::size_t n, std::uint64_t seed,
                    std::string& how) {
  if (!v.unknown) NoReservoir(v);
  const std::size_t C = v.classifier->NumClasses(), D = v.columns.size();
  if (rows.size() != n * D) throw std::invalid_argument("learn: the rows do not match the view's features");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!std::isfinite(rows[i]))
      throw std::invalid_argument(fmt::format("learn: window {} feature {} is not finite", i / D, i % D));
  }
  v.unknown->AddClass(rows, n, seed);
  if (v.classifier->AddClass(rows, n, v.training_windows)) {
    how = fmt::format("added incrementally ({})", v.classifier->Kind());
  } else {
    RefitOnReservoir(v, C + 1, how);
  }
  // Priors: the training class shares as counts, the new class's windows added.
  const double total = static_cast<double>(v.training_windows + n);
  for (double& p : v.priors) p = total > 0 ? p * static_cast<double>(v.training_windows) / total : 0.0;
  v.priors.push_back(total > 0 ? static_cast<double>(n) / total : 0.0);
  v.training_windows += n;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < D; ++j) {
      v.feature_min[j] = std::min(v.feature_min[j], rows[i * D + j]);
      v.feature_max[j] = std::max(v.feature_max[j], rows[i * D + j]);
    }
  }
}

LearnReport LearnClassFromWindows(RecipeModel& model, const std::string& name,
                                  std::span<const WindowPrediction> windows, const std::string& source,
                                  std::uint64_t seed) {
  const auto start = std::chrono::steady_clock::now();
  CheckClassName(name, model.classes());
  for (const auto& v : model.views) {
    if (!v.unknown) NoReservoir(v);
  }
  LearnReport rep;
  rep.name = name;
  std::vector<std::vector<double>> rows(model.views.size());
  std::vector<std::size_t> n(model.views.size(), 0);
  for (const auto& w : windows) {
    if (w.features.size() != model.plan().size())
      throw std::invalid_argument("learn: a window without its features (keep_features was off)");
    for (std::size_t v = 0; v < model.views.size(); ++v) {
      const auto& view = model.views[v];
      // A window has the features of every view whose streams the view that classified it has
      // (a full-view window gives the required view's features too).
      if ((model.views[w.view].streams & view.streams) != view.streams) continue;
      bool finite = true;
      for (const std::size_t c : view.columns) finite = finite && std::isfinite(w.features[c]);
      if (!finite) continue;
      for (const std::size_t c : view.columns) rows[v].push_back(w.features[c]);
      ++n[v];
    }
  }
  if (std::all_of(n.begin(), n.end(), [](std::size_t k) { return k == 0; }))
    throw std::invalid_argument(fmt::format("learn: no window to learn {} from in {}", name, source));
  rep.how.resize(model.views.size());
  for (std::size_t v = 0; v < model.views.size(); ++v) {
    AddClassToView(model.views[v], rows[v], n[v], seed + 104729 * (model.classes().size() + 1) + v, rep.how[v]);
    rep.view_windows.push_back(n[v]);
  }
  model.AddClassName(name);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

LearnReport LearnClass(RecipeModel& model, const std::string& name, const RunInfo& recording,
                       std::optional<double> first_seconds, std::uint64_t seed) {
  const auto start = std::chrono::steady_clock::now();
  CheckClassName(name, model.classes());
  for (const auto& v : model.views) {
    if (!v.unknown) NoReservoir(v);
  }
  if (first_seconds && !(*first_seconds > 0.0))
    throw std::invalid_argument(fmt::format("learn: --seconds {} must be positive", *first_seconds));
  const auto p = PredictRecording(model, recording, /*keep_features=*/true);
  const double limit = first_seconds ? p.t0 + *first_seconds : std::numeric_limits<double>::infinity();
  std::size_t used = 0;
  while (used < p.windows.size() && !(p.windows[used].end_s > limit)) ++used;
  const std::string source = first_seconds ? fmt::format("the first {:g} s of {}", *first_seconds, recording.name)
                                           : fmt::format("{} (too short, or gaps)", recording.name);
  LearnReport rep = LearnClassFromWindows(model, name, std::span(p.windows).first(used), source, seed);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

LearnReport ForgetClass(RecipeModel& model, const std::string& name) {
  const auto start = std::chrono::steady_clock::now();
  const auto& classes = model.classes();
  const auto it = std::find(classes.begin(), classes.end(), name);
  if (it == classes.end())
    throw std::invalid_argument(fmt::format("forget: the model has no class \"{}\" (classes: {})", io::ShownText(name),
                                            fmt::join(classes, ", ")));
  const auto c = static_cast<std::size_t>(it - classes.begin());
  if (c < model.recipe().classes.size())
    throw std::invalid_argument(fmt::format(
        "forget: {} is one of the recipe's own classes, not one learned in the field: retrain without it (remove it "
        "from dataset.classes)",
        name));
  LearnReport rep;
  rep.name = name;
  rep.forgot = true;
  for (auto& v : model.views) {
    if (!v.unknown) NoReservoir(v);
    const std::size_t C = v.classifier->NumClasses();
    const auto removed = static_cast<std::size_t>(std::llround(v.priors[c] * static_cast<double>(v.training_windows)));
    v.unknown->RemoveClass(c);
    std::string how;
    if (v.classifier->RemoveClass(c, v.training_windows)) {
      how = fmt::format("removed incrementally ({})", v.classifier->Kind());
    } else {
      RefitOnReservoir(v, C - 1, how);
    }
    v.priors.erase(v.priors.begin() + static_cast<std::ptrdiff_t>(c));
    double sum = 0.0;
    for (const double p : v.priors) sum += p;
    for (double& p : v.priors) p = sum > 0 ? p / sum : 1.0 / static_cast<double>(v.priors.size());
    v.training_windows -= std::min(removed, v.training_windows);
    rep.view_windows.push_back(removed);
    rep.how.push_back(how);
  }
  model.RemoveClassName(c);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return rep;
}

std::string FormatLearn(const RecipeModel& model, const LearnReport& r) {
  std::string s;
  auto it = std::back_inserter(s);
  fmt::format_to(it, "{} class {} ({:.2f} s); the model now has {} classes: {}\n", r.forgot ? "forgot" : "learned",
                 r.name, r.seconds, model.classes().size(), fmt::join(model.classes(), ", "));
  for (std::size_t v = 0; v < model.views.size() && v < r.how.size(); ++v) {
    if (r.forgot) {
      fmt::format_to(it, "  {} view: {}\n", model.views[v].name, r.how[v]);
    } else if (r.view_windows[v] == 0) {
      fmt::format_to(it,
                     "  {} view: no window of the recording has its streams: it knows the name, never predicts it\n",
                     model.views[v].name);
    } else {
      fmt::format_to(it, "  {} view: {} windows, {}\n", model.views[v].name, r.view_windows[v], r.how[v]);
    }
  }
  return s;
}

}  // namespace underfoot::pipelines
