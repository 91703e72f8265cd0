#include "underfoot/pipelines/recipe_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "underfoot/eval/folds.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"

namespace underfoot::pipelines {
namespace fs = std::filesystem;
using Json = nlohmann::json;

// ---- Smoothing

RecipeSmoother::RecipeSmoother(const SmoothingSpec& spec, std::span<const double> priors) : type_(spec.type) {
  if (type_ == SmoothingSpec::Type::kEma) {
    auto e = models::EmaSmoother<kRecipeSmootherClasses>::Make(priors.size(), {.alpha = spec.alpha});
    if (!e) throw std::invalid_argument(fmt::format("smoothing: {}", e.error().message));
    ema_ = *e;
  } else if (type_ == SmoothingSpec::Type::kHmm) {
    std::vector<double> p(priors.begin(), priors.end());
    for (double& v : p) v = std::max(v, 1e-6);  // a class absent from training keeps a tiny prior
    auto f = models::HmmForwardFilter<kRecipeSmootherClasses>::Make(p, {.switch_probability = spec.switch_probability});
    if (!f) throw std::invalid_argument(fmt::format("smoothing: {}", f.error().message));
    hmm_ = *f;
  }
}

void RecipeSmoother::Reset() {
  ema_.Reset();
  hmm_.Reset();
}

void RecipeSmoother::Step(std::span<const double> p, std::span<double> out) {
  switch (type_) {
    case SmoothingSpec::Type::kNone:
      std::copy(p.begin(), p.end(), out.begin());
      break;
    case SmoothingSpec::Type::kEma:
      ema_.Step(p, out);
      break;
    case SmoothingSpec::Type::kHmm:
      hmm_.Step(p, out);
      break;
  }
}

// ---- The model

RecipeModel::RecipeModel(const std::string& recipe_text, const std::string& name)
    : recipe_text_(recipe_text),
      recipe_(std::make_unique<Recipe>(ParseRecipe(recipe_text, name))),
      plan_(std::make_unique<FeaturePlan>(*recipe_)),
      classes_(recipe_->classes) {}

const RecipeModelView* RecipeModel::ViewFor(std::uint32_t valid) const {
  for (const auto& v : views) {
    if ((valid & v.streams) == v.streams) return &v;
  }
  return nullptr;
}

std::optional<std::size_t> RecipeModel::FindView(const std::string& view_name) const {
  for (std::size_t v = 0; v < views.size(); ++v) {
    if (views[v].name == view_name) return v;
  }
  return std::nullopt;
}

namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 == 1 ? v[h] : (v[h - 1] + v[h]) / 2;
}

std::vector<std::string> StreamNames(const Recipe& r, std::uint32_t bits) {
  std::vector<std::string> out;
  for (std::size_t s = 0; s < r.streams.size(); ++s) {
    if ((bits & (1U << s)) != 0) out.push_back(r.streams[s].name);
  }
  return out;
}

}  // namespace

void CheckClassName(const std::string& name, const std::vector<std::string>& existing) {
  if (name.empty() || name.size() > 64)
    throw std::invalid_argument(fmt::format("class name \"{}\": must be 1 to 64 characters", io::ShownText(name)));
  for (const unsigned char ch : name) {
    if (!(std::isalnum(ch) != 0 || ch == '_' || ch == '-' || ch == '.'))
      throw std::invalid_argument(fmt::format(
          "class name \"{}\": only letters, digits, '_', '-' and '.' (a name goes into CSV, JSON and file names)",
          io::ShownText(name)));
  }
  if (std::find(existing.begin(), existing.end(), name) != existing.end())
    throw std::invalid_argument(fmt::format("class name \"{}\": the model has that class already", name));
  if (existing.size() + 1 > kMaxRecipeClasses)
    throw std::invalid_argument(
        fmt::format("class name \"{}\": the model has {} classes, the most a model takes", name, existing.size()));
}

models::train::UnknownDetector FitUnknownDetector(const models::train::ModelSpec& spec,
                                                  const models::train::UnknownParams& params, std::span<const double> x,
                                                  std::size_t rows, std::size_t dim, std::span<const std::int32_t> y,
                                                  std::size_t num_classes, std::span<const std::uint32_t> group,
                                                  std::size_t folds, std::uint64_t seed,
                                                  const std::function<void(std::size_t, std::size_t)>& progress) {
  if (x.size() != rows * dim || y.size() != rows || group.size() != rows)
    throw std::invalid_argument("unknown detector: rows, labels and groups of different lengths");
  // The groups in order of first appearance, each with its class (that of most of its rows).
  std::vector<std::uint32_t> ids;
  std::vector<std::size_t> index(rows);
  {
    std::map<std::uint32_t, std::size_t> seen;
    for (std::size_t r = 0; r < rows; ++r) {
      const auto [it, fresh] = seen.try_emplace(group[r], ids.size());
      if (fresh) ids.push_back(group[r]);
      index[r] = it->second;
    }
  }
  const std::size_t G = ids.size();
  if (G < 2) {
    throw DataError(fmt::format("the unknown score needs windows of at least 2 runs to calibrate on, there {} {}",
                                G == 1 ? "is" : "are", G));
  }
  std::vector<std::size_t> votes(G * num_classes, 0), sizes(G, 0);
  for (std::size_t r = 0; r < rows; ++r) {
    ++votes[index[r] * num_classes + static_cast<std::size_t>(y[r])];
    ++sizes[index[r]];
  }
  std::vector<std::int32_t> labels(G);
  for (std::size_t g = 0; g < G; ++g) {
    const auto first = votes.begin() + static_cast<std::ptrdiff_t>(g * num_classes);
    labels[g] =
        static_cast<std::int32_t>(std::max_element(first, first + static_cast<std::ptrdiff_t>(num_classes)) - first);
  }
  const std::size_t K = std::min(std::max<std::size_t>(folds, 2), G);
  const auto group_fold = eval::BalancedGroupFolds(labels, sizes, K, seed);
  std::vector<double> doubt(rows, 0.0), distance(rows, 0.0);
  std::vector<char> scored(rows, 0);
  std::vector<double> p(num_classes), q(dim), xt;
  std::vector<std::int32_t> yt;
  for (std::size_t k = 0; k < K; ++k) {
    xt.clear();
    yt.clear();
    std::size_t tested = 0;
    for (std::size_t r = 0; r < rows; ++r) {
      if (group_fold[index[r]] == k) {
        ++tested;
        continue;
      }
      xt.insert(xt.end(), x.begin() + static_cast<std::ptrdiff_t>(r * dim),
                x.begin() + static_cast<std::ptrdiff_t>((r + 1) * dim));
      yt.push_back(y[r]);
    }
    if (tested > 0 && !yt.empty()) {
      auto model = models::train::MakeClassifier(spec);
      model->Fit(xt, yt.size(), dim, yt, num_classes);
      const auto ref =
          models::train::UnknownDetector::Reference(params, xt, yt.size(), dim, yt, num_classes, seed + 7919 * (k + 1));
      for (std::size_t r = 0; r < rows; ++r) {
        if (group_fold[index[r]] != k) continue;
        const std::span<const double> row(x.data() + r * dim, dim);
        const std::int32_t label = model->PredictProba(row, p);
        doubt[r] = 1.0 - *std::max_element(p.begin(), p.end());
        distance[r] = ref.Distance(row, label);
        scored[r] = 1;
      }
    }
    if (progress) progress(k + 1, K);
  }
  std::vector<double> cd, cx;
  std::vector<std::uint32_t> cg;
  for (std::size_t r = 0; r < rows; ++r) {
    if (scored[r] == 0) continue;
    cd.push_back(doubt[r]);
    cx.push_back(distance[r]);
    cg.push_back(group[r]);
  }
  auto detector = models::train::UnknownDetector::Reference(params, x, rows, dim, y, num_classes, seed);
  detector.Calibrate(cd, cx, cg);
  return detector;
}

RecipeModel TrainRecipeModel(const std::string& recipe_text, const std::string& recipe_file, const fs::path& data_dir,
                             const RecipeTrainOptions& o) {
  RecipeModel model(recipe_text, recipe_file);
  const Recipe& recipe = model.recipe();
  const FeaturePlan& plan = model.plan();
  const bool has_optional = recipe.RequiredStreams() != recipe.AllStreams();
  std::string view = o.view;
  if (view.empty()) view = has_optional && recipe.evaluation.missing == MissingStreams::kFallback ? "both" : "full";
  if (view != "full" && view != "required" && view != "both") {
    throw std::invalid_argument(fmt::format("--view {}: not one of full, required, both", view));
  }
  if (!has_optional && view != "full") {
    // One view only: every stream is required, so "required" is "full".
    view = "full";
  }
  const auto runs = DiscoverRuns(recipe, data_dir);
  const std::vector<ExtractedRun> parts = ExtractRuns(recipe, plan, runs, o.threads, o.progress);
  const WindowSet ws = MergeExtracted(recipe, parts);
  // Per stream: the stated rate, or the median of the rates measured over the runs that have it.
  for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
    if (recipe.streams[s].rate_hz) {
      model.stream_rate_hz.push_back(*recipe.streams[s].rate_hz);
      continue;
    }
    std::vector<double> measured;
    for (const auto& p : parts) {
      if ((p.summary.streams_present & (1U << s)) != 0) measured.push_back(p.summary.measured_rate_hz[s]);
    }
    if (measured.empty()) {
      throw DataError(
          fmt::format("{}: no run has a file of stream {}: its rate cannot be measured (give streams.{}.rate_hz)",
                      data_dir.string(), recipe.streams[s].name, recipe.streams[s].name));
    }
    model.stream_rate_hz.push_back(Median(std::move(measured)));
  }
  RecipeEvalOptions eo;
  eo.quick = o.quick;
  eo.threads = o.threads;
  eo.model_type = o.model_type;
  const auto spec = RecipeModelSpec(recipe, eo, 0);
  model.model_description = DescribeModelSpec(spec);
  model.recipe_file = recipe_file;
  model.data_dir = data_dir.string();
  model.runs = runs.size();
  std::vector<std::pair<std::string, std::uint32_t>> wanted;
  if (view == "full" || view == "both") wanted.emplace_back("full", recipe.AllStreams());
  if (view == "required" || view == "both") wanted.emplace_back("required", recipe.RequiredStreams());
  const std::size_t C = recipe.classes.size();
  for (const auto& [name, streams] : wanted) {
    RecipeModelView v;
    v.name = name;
    v.streams = streams;
    v.columns = plan.Columns(streams);
    std::vector<char> in_view(parts.size(), 0);
    for (std::size_t r = 0; r < parts.size(); ++r) {
      if ((parts[r].summary.streams_present & streams) == streams) {
        in_view[r] = 1;
        ++v.training_runs;
      }
    }
    std::vector<double> x;
    std::vector<std::int32_t> y;
    const std::size_t D = v.columns.size();
    v.feature_min.assign(D, std::numeric_limits<double>::infinity());
    v.feature_max.assign(D, -std::numeric_limits<double>::infinity());
    for (std::size_t row = 0; row < ws.rows(); ++row) {
      if (in_view[ws.run[row]] == 0) continue;
      const auto r = ws.Row(row);
      for (std::size_t j = 0; j < D; ++j) {
        const double value = r[v.columns[j]];
        x.push_back(value);
        v.feature_min[j] = std::min(v.feature_min[j], value);
        v.feature_max[j] = std::max(v.feature_max[j], value);
      }
      y.push_back(ws.label[row]);
    }
    v.training_windows = y.size();
    if (v.training_windows == 0) {
      double longest = 0.0;
      for (std::size_t r = 0; r < parts.size(); ++r) {
        if (in_view[r] != 0 && parts[r].length > 0)
          longest = std::max(longest, static_cast<double>(parts[r].length - 1) / parts[r].rate_hz);
      }
      throw DataError(fmt::format(
          "{}: the {} view ({} streams) has no training window: the longest of its {} runs lasts {:.4g} s on the "
          "clock, a window {} s (windows.length_s in {}); if the recordings are longer, check each stream's "
          "time_unit (read as {})",
          data_dir.string(), name, fmt::join(StreamNames(recipe, streams), " + "), v.training_runs, longest,
          recipe.window_s, recipe_file, [&] {
            std::string units;
            for (const auto& st : recipe.streams) units += (units.empty() ? "" : ", ") + st.name + ": " + st.time_unit;
            return units;
          }()));
    }
    v.priors.assign(C, 0.0);
    for (const auto l : y) v.priors[static_cast<std::size_t>(l)] += 1.0;
    for (double& p : v.priors) p /= static_cast<double>(y.size());
    models::train::ModelSpec view_spec = spec;
    plan.ResolveModelSpec(view_spec, v.columns);  // a knn_vote's groups of this view's features
    v.classifier = models::train::MakeClassifier(view_spec);
    v.classifier->SetFitProgress(
        [&o, label = fmt::format("fit the {} view", name)](std::size_t done, std::size_t total) {
          if (o.progress) o.progress(label, done, total);
        });
    v.classifier->Fit(x, y.size(), D, y, C);
    v.classifier->SetFitProgress({});
    if (!recipe.unknown.enabled) {
      v.unknown_note = "turned off by the recipe (unknown.enabled = false)";
    } else {
      std::vector<std::uint32_t> groups;
      for (std::size_t row = 0; row < ws.rows(); ++row) {
        if (in_view[ws.run[row]] != 0) groups.push_back(ws.run[row]);
      }
      try {
        v.unknown = FitUnknownDetector(view_spec, recipe.unknown.params, x, y.size(), D, y, C, groups,
                                       recipe.evaluation.folds, recipe.evaluation.seed,
                                       [&o, label = fmt::format("calibrate the {} view's unknown score", name)](
                                           std::size_t done, std::size_t total) {
                                         if (o.progress) o.progress(label, done, total);
                                       });
      } catch (const DataError& e) {
        v.unknown_note = e.what();
      }
    }
    model.views.push_back(std::move(v));
  }
  return model;
}

// ---- The file

namespace {

Json SmoothingJson(const SmoothingSpec& s) {
  switch (s.type) {
    case SmoothingSpec::Type::kNone:
      return Json{{"type", "none"}};
    case SmoothingSpec::Type::kEma:
      return Json{{"type", "ema"}, {"alpha", s.alpha}};
    case SmoothingSpec::Type::kHmm:
      return Json{{"type", "hmm"}, {"switch_probability", s.switch_probability}};
  }
  return Json{};
}

/// The recipe as parsed, for a reader of the model file (and checked against the text on loading).
Json DescribeRecipe(const Recipe& r, const FeaturePlan& plan) {
  Json streams = Json::array();
  for (const auto& s : r.streams) {
    streams.push_back(Json{{"name", s.name},
                           {"file", s.file_pattern},
                           {"time_column", s.time_column},
                           {"time_unit", s.time_unit},
                           {"channels", s.channels},
                           {"rate_hz", s.rate_hz ? Json(*s.rate_hz) : Json("measure")},
                           {"required", s.required},
                           {"trailing_delimiter", s.trailing_delimiter}});
    // Only when not the default, so that the description of recipes written before these keys stays.
    if (s.delimiter != ',')
      streams.back()["delimiter"] = s.delimiter == ' ' ? std::string("whitespace") : std::string(1, s.delimiter);
    if (!s.columns.empty()) streams.back()["columns"] = s.columns;
    if (s.skip_missing_rows) streams.back()["missing"] = "skip_row";
  }
  Json derived = Json::array();
  for (const auto& d : r.derived) derived.push_back(Json{{"name", d.name}, {"expression", d.text}});
  Json d{
      {"name", r.name},
      {"classes", r.classes},
      {"streams", streams},
      {"clock", {{"rate_hz", r.clock_rate_hz}, {"method", r.clock_method == ClockMethod::kHold ? "hold" : "linear"}}},
      {"derived", derived},
      {"windows",
       {{"length_s", r.window_s},
        {"hop_s", r.hop_s},
        {"length_samples", r.window_samples},
        {"hop_samples", r.hop_samples}}},
      {"features", plan.names()},
      {"smoothing", SmoothingJson(r.smoothing)}};
  // Only when the recipe has the table, so that the description of recipes written before it stays.
  if (r.unknown.given) {
    d["unknown"] = Json{{"enabled", r.unknown.enabled},
                        {"alpha", r.unknown.params.alpha},
                        {"smoothing_windows", r.unknown.params.smoothing_windows},
                        {"reference_windows", r.unknown.params.reference_windows},
                        {"neighbours", r.unknown.params.neighbours}};
  }
  return d;
}

[[noreturn]] void Refuse(const std::string& name, const std::string& what) {
  throw io::ModelFileError(fmt::format("{}: recipe_model payload: {}", name, what));
}

const Json& Field(const Json& j, const char* key, const std::string& name, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) Refuse(name, fmt::format("{}: missing field \"{}\"", where, key));
  return j.at(key);
}

std::vector<double> Doubles(const Json& j, const char* key, const std::string& name, const std::string& where,
                            std::size_t n, bool finite = true) {
  const Json& a = Field(j, key, name, where);
  if (!a.is_array() || a.size() != n) Refuse(name, fmt::format("{}.{}: must be an array of {} numbers", where, key, n));
  std::vector<double> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!a[i].is_number()) Refuse(name, fmt::format("{}.{}[{}]: not a number", where, key, i));
    const double v = a[i].get<double>();
    if (finite && !std::isfinite(v)) Refuse(name, fmt::format("{}.{}[{}]: not finite", where, key, i));
    out.push_back(v);
  }
  return out;
}

std::size_t Count(const Json& j, const char* key, const std::string& name, const std::string& where) {
  const Json& v = Field(j, key, name, where);
  if (!v.is_number_unsigned()) Refuse(name, fmt::format("{}.{}: must be a non-negative integer", where, key));
  return v.get<std::size_t>();
}

std::string Text(const Json& j, const char* key, const std::string& name, const std::string& where) {
  const Json& v = Field(j, key, name, where);
  if (!v.is_string()) Refuse(name, fmt::format("{}.{}: must be a string", where, key));
  return v.get<std::string>();
}

}  // namespace

Json RecipeModelToJson(const RecipeModel& m) {
  Json views = Json::array();
  for (const auto& v : m.views) {
    Json feature_names = Json::array();
    for (const auto c : v.columns) feature_names.push_back(m.plan().names()[c]);
    views.push_back(Json{{"name", v.name},
                         {"streams", StreamNames(m.recipe(), v.streams)},
                         {"columns", v.columns},
                         {"feature_names", feature_names},
                         {"training_windows", v.training_windows},
                         {"training_runs", v.training_runs},
                         {"priors", v.priors},
                         {"feature_min", v.feature_min},
                         {"feature_max", v.feature_max},
                         {"classifier", v.classifier->ToJson()}});
    if (v.unknown)
      views.back()["unknown"] = v.unknown->ToJson();
    else
      views.back()["unknown_note"] = v.unknown_note;
  }
  return Json{
      {"recipe_model_version", kRecipeModelVersion},
      {"recipe_text", m.recipe_text()},
      {"recipe", DescribeRecipe(m.recipe(), m.plan())},
      {"learned_classes",
       std::vector<std::string>(m.classes().begin() + static_cast<std::ptrdiff_t>(m.recipe().classes.size()),
                                m.classes().end())},
      {"stream_rate_hz", m.stream_rate_hz},
      {"trained_on",
       {{"recipe_file", m.recipe_file}, {"data", m.data_dir}, {"runs", m.runs}, {"model", m.model_description}}},
      {"views", views}};
}

RecipeModel RecipeModelFromJson(const Json& j, const std::string& name) {
  try {
    if (!j.is_object()) Refuse(name, "not a JSON object");
    const Json& version = Field(j, "recipe_model_version", name, "payload");
    if (!version.is_number_integer() || version.get<std::int64_t>() != kRecipeModelVersion) {
      Refuse(name, fmt::format("recipe_model_version {} is not {} (this build reads version {})", version.dump(),
                               kRecipeModelVersion, kRecipeModelVersion));
    }
    const std::string text = Text(j, "recipe_text", name, "payload");
    std::optional<RecipeModel> built;
    try {
      built.emplace(text, name + ": recipe_text");
    } catch (const RecipeError& e) {
      Refuse(name, fmt::format("the recipe it holds does not load: {}", e.what()));
    }
    RecipeModel m = std::move(*built);
    const Recipe& r = m.recipe();
    if (Field(j, "recipe", name, "payload") != DescribeRecipe(r, m.plan())) {
      Refuse(name, "recipe: the description does not match the recipe text it was written from");
    }
    // Classes learned in the field (absent in files written before learning existed).
    if (j.contains("learned_classes")) {
      const Json& learned = j.at("learned_classes");
      if (!learned.is_array()) Refuse(name, "learned_classes: must be an array of class names");
      for (std::size_t i = 0; i < learned.size(); ++i) {
        if (!learned[i].is_string()) Refuse(name, fmt::format("learned_classes[{}]: not a string", i));
        const std::string c = learned[i].get<std::string>();
        try {
          CheckClassName(c, m.classes());
        } catch (const std::invalid_argument& e) {
          Refuse(name, fmt::format("learned_classes[{}]: {}", i, e.what()));
        }
        m.AddClassName(c);
      }
    }
    const std::size_t S = r.streams.size(), C = m.classes().size();
    m.stream_rate_hz = Doubles(j, "stream_rate_hz", name, "payload", S);
    for (std::size_t s = 0; s < S; ++s) {
      if (!(m.stream_rate_hz[s] > 0.0 && m.stream_rate_hz[s] <= 1e7)) {
        Refuse(name, fmt::format("stream_rate_hz[{}]: {} is out of range (0, 1e7] Hz", s, m.stream_rate_hz[s]));
      }
      if (m.stream_rate_hz[s] * r.window_s < 2.0) {
        Refuse(name, fmt::format("stream_rate_hz[{}]: {} Hz gives fewer than 2 samples in a {} s window", s,
                                 m.stream_rate_hz[s], r.window_s));
      }
    }
    const Json& trained = Field(j, "trained_on", name, "payload");
    m.recipe_file = Text(trained, "recipe_file", name, "trained_on");
    m.data_dir = Text(trained, "data", name, "trained_on");
    m.model_description = Text(trained, "model", name, "trained_on");
    m.runs = Count(trained, "runs", name, "trained_on");
    const Json& views = Field(j, "views", name, "payload");
    if (!views.is_array() || views.empty() || views.size() > 2) Refuse(name, "views: must be an array of 1 or 2 views");
    for (std::size_t vi = 0; vi < views.size(); ++vi) {
      const Json& vj = views[vi];
      const std::string where = fmt::format("views[{}]", vi);
      RecipeModelView v;
      v.name = Text(vj, "name", name, where);
      if (v.name != "full" && v.name != "required")
        Refuse(name, fmt::format("{}.name: \"{}\" is not full or required", where, io::ShownText(v.name)));
      v.streams = v.name == "full" ? r.AllStreams() : r.RequiredStreams();
      if (vi > 0 && (v.name == m.views[0].name || v.name == "full"))
        Refuse(name, fmt::format("{}.name: the views must be full, then required", where));
      if (Field(vj, "streams", name, where) != Json(StreamNames(r, v.streams))) {
        Refuse(name, fmt::format("{}.streams: not the recipe's {} streams", where, v.name));
      }
      const auto expected_columns = m.plan().Columns(v.streams);
      const Json& cols = Field(vj, "columns", name, where);
      if (cols != Json(expected_columns))
        Refuse(name, fmt::format("{}.columns: not the features of its streams", where));
      v.columns = expected_columns;
      const std::size_t D = v.columns.size();
      Json feature_names = Json::array();
      for (const auto c : v.columns) feature_names.push_back(m.plan().names()[c]);
      if (Field(vj, "feature_names", name, where) != feature_names)
        Refuse(name, fmt::format("{}.feature_names: not the recipe's", where));
      v.training_windows = Count(vj, "training_windows", name, where);
      v.training_runs = Count(vj, "training_runs", name, where);
      v.priors = Doubles(vj, "priors", name, where, C);
      double sum = 0.0;
      for (const double p : v.priors) {
        if (p < 0.0 || p > 1.0) Refuse(name, fmt::format("{}.priors: {} is not in [0, 1]", where, p));
        sum += p;
      }
      if (std::fabs(sum - 1.0) > 1e-9) Refuse(name, fmt::format("{}.priors: they sum to {}, not 1", where, sum));
      v.feature_min = Doubles(vj, "feature_min", name, where, D);
      v.feature_max = Doubles(vj, "feature_max", name, where, D);
      for (std::size_t d = 0; d < D; ++d) {
        if (v.feature_min[d] > v.feature_max[d])
          Refuse(name, fmt::format("{}.feature_min[{}]: above feature_max", where, d));
      }
      v.classifier =
          io::ClassifierFromPayload(Field(vj, "classifier", name, where), name + ": " + where + ".classifier");
      if (v.classifier->Dim() != D || v.classifier->NumClasses() != C) {
        Refuse(name, fmt::format("{}.classifier: {} features and {} classes where the view has {} and the recipe {}",
                                 where, v.classifier->Dim(), v.classifier->NumClasses(), D, C));
      }
      if (vj.contains("unknown")) {
        try {
          v.unknown = models::train::UnknownDetector::FromJson(vj.at("unknown"), D, C, where + ".unknown");
        } catch (const std::invalid_argument& e) {
          Refuse(name, e.what());
        }
        if (!v.unknown->calibrated()) Refuse(name, fmt::format("{}.unknown: not calibrated", where));
        const auto& got = v.unknown->params();
        const auto& want = r.unknown.params;
        if (!r.unknown.enabled || got.alpha != want.alpha || got.smoothing_windows != want.smoothing_windows ||
            got.reference_windows != want.reference_windows || got.neighbours != want.neighbours)
          Refuse(name, fmt::format("{}.unknown: its parameters are not the recipe's [unknown]", where));
      } else {
        v.unknown_note = vj.contains("unknown_note") && vj["unknown_note"].is_string()
                             ? vj["unknown_note"].get<std::string>()
                             : std::string("the model file was written before the unknown score existed");
      }
      m.views.push_back(std::move(v));
    }
    return m;
  } catch (const io::ModelFileError&) {
    throw;
  } catch (const std::exception& e) {
    Refuse(name, e.what());
  }
}

void ValidateRecipeModel(const RecipeModel& model, const std::string& name) {
  (void)RecipeModelFromJson(RecipeModelToJson(model), name);
}

void SaveRecipeModel(const fs::path& path, const RecipeModel& model) {
  const Json payload = RecipeModelToJson(model);
  (void)RecipeModelFromJson(payload, path.string());  // nothing the loader refuses is written
  io::WriteModelFile(path, kRecipeModelKind, payload);
}

RecipeModel LoadRecipeModel(const fs::path& path) {
  return RecipeModelFromJson(io::ReadModelFile(path, kRecipeModelKind), path.string());
}

// ---- One window

RecipeWindowClassifier::RecipeWindowClassifier(const RecipeModel& model)
    : model_(model),
      scratch_(model.plan().MakeScratch()),
      features_(model.plan().size()),
      query_(model.plan().size()),
      p_(model.classes().size()),
      s_(model.classes().size()),
      smoother_(model.recipe().smoothing, model.views.front().priors) {
  for (const auto& v : model.views)
    unknown_.emplace_back(v.unknown ? v.unknown->params().smoothing_windows : std::size_t{1});
}

void RecipeWindowClassifier::ModelChanged() {
  p_.assign(model_.classes().size(), 0.0);
  s_.assign(model_.classes().size(), 0.0);
  smoother_ = RecipeSmoother(model_.recipe().smoothing, model_.views.front().priors);
  unknown_.clear();
  for (const auto& v : model_.views)
    unknown_.emplace_back(v.unknown ? v.unknown->params().smoothing_windows : std::size_t{1});
}

void RecipeWindowClassifier::Classify(std::span<const std::span<const double>> window, std::size_t view,
                                      WindowPrediction& out, bool keep_features) {
  const auto& v = model_.views[view];
  model_.plan().Compute(window, features_, scratch_);
  const std::size_t D = v.columns.size();
  for (std::size_t j = 0; j < D; ++j) query_[j] = features_[v.columns[j]];
  out.view = view;
  const std::span<const double> query(query_.data(), D);
  out.label = v.classifier->PredictProba(query, p_);
  if (v.unknown) {
    const double doubt = 1.0 - *std::max_element(p_.begin(), p_.end());
    out.unknown_score = unknown_[view].Step(v.unknown->Combine(doubt, v.unknown->Distance(query, out.label)));
    out.p_value = v.unknown->PValue(out.unknown_score);
    out.unknown = out.p_value < v.unknown->params().alpha;
  }
  smoother_.Step(p_, s_);
  out.smoothed_label = static_cast<std::int32_t>(std::max_element(s_.begin(), s_.end()) - s_.begin());
  out.probabilities.assign(p_.begin(), p_.end());
  out.smoothed.assign(s_.begin(), s_.end());
  if (keep_features) out.features.assign(features_.begin(), features_.end());
}

// ---- Batch prediction

RunInfo FindRecording(const RecipeModel& model, const std::vector<std::string>& inputs) {
  const Recipe& r = model.recipe();
  if (inputs.empty()) throw DataError("predict: no input (-i a run folder, or -i stream=file for each stream)");
  const bool pairs =
      std::all_of(inputs.begin(), inputs.end(), [](const std::string& s) { return s.find('=') != std::string::npos; });
  if (!pairs) {
    if (inputs.size() != 1) throw DataError("predict: give one run folder, or stream=file for each stream (not a mix)");
    const auto runs = FindRunsIn(r, inputs[0]);
    if (runs.empty()) {
      std::vector<std::string> patterns;
      for (const auto& s : r.streams) patterns.push_back(s.file_pattern);
      throw DataError(
          fmt::format("{}: no run of the recipe's streams here (files {})", inputs[0], fmt::join(patterns, ", ")));
    }
    if (runs.size() > 1) {
      std::vector<std::string> ids;
      for (const auto& run : runs) ids.push_back(run.id);
      throw DataError(
          fmt::format("{}: {} runs here ({}): give one with --run ID", inputs[0], runs.size(), fmt::join(ids, ", ")));
    }
    return runs[0];
  }
  RunInfo run;
  run.files.assign(r.streams.size(), std::nullopt);
  for (const auto& in : inputs) {
    const auto eq = in.find('=');
    const std::string stream = in.substr(0, eq), file = in.substr(eq + 1);
    std::size_t s = 0;
    while (s < r.streams.size() && r.streams[s].name != stream) ++s;
    if (s == r.streams.size()) {
      std::vector<std::string> names;
      for (const auto& st : r.streams) names.push_back(st.name);
      throw DataError(fmt::format("-i {}: no stream \"{}\" in the model's recipe (streams: {})", io::ShownText(in),
                                  io::ShownText(stream), fmt::join(names, ", ")));
    }
    if (run.files[s]) throw DataError(fmt::format("-i {}: stream {} given twice", io::ShownText(in), stream));
    if (!fs::is_regular_file(file))
      throw DataError(fmt::format("{}: not a file (-i {}=...)", io::ShownText(file), stream));
    run.files[s] = fs::path(file);
  }
  for (std::size_t s = 0; s < r.streams.size(); ++s) {
    if (r.streams[s].required && !run.files[s]) {
      throw DataError(fmt::format("predict: no file for the required stream {} (-i {}=FILE)", r.streams[s].name,
                                  r.streams[s].name));
    }
  }
  const std::size_t lead = static_cast<std::size_t>(
      std::find_if(r.streams.begin(), r.streams.end(), [](const StreamSpec& s) { return s.required; }) -
      r.streams.begin());
  const fs::path lead_file = fs::absolute(*run.files[lead]).lexically_normal();
  // The run id is the {run} part when the file name fits the stream's pattern, else the file's stem.
  run.id = lead_file.stem().string();
  {
    const std::string pattern = r.streams[lead].file_pattern.substr(r.streams[lead].file_pattern.find('/') + 1);
    const auto at = pattern.find("{run}");
    const std::string name = lead_file.filename().string();
    if (at != std::string::npos && pattern.find("{class}") == std::string::npos) {
      const std::string prefix = pattern.substr(0, at), suffix = pattern.substr(at + 5);
      if (name.size() > prefix.size() + suffix.size() && name.compare(0, prefix.size(), prefix) == 0 &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        run.id = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
      }
    }
  }
  run.folder = lead_file.parent_path().filename().string();
  if (r.label == LabelSource::kFolder) {
    // A learned class's folder names its truth too (the recipe's classes come first, same indices).
    const auto& classes = model.classes();
    const auto it = std::find(classes.begin(), classes.end(), run.folder);
    if (it != classes.end()) run.label = static_cast<std::int32_t>(it - classes.begin());
  }
  run.name = run.folder + "/" + run.id;
  return run;
}

RunInfo FindRecording(const RecipeModel& model, const std::vector<std::string>& inputs, const std::string& run_id) {
  if (run_id.empty()) return FindRecording(model, inputs);
  if (inputs.size() != 1 || inputs[0].find('=') != std::string::npos)
    throw std::invalid_argument("--run goes with one run folder (-i FOLDER)");
  for (const auto& r : FindRunsIn(model.recipe(), inputs[0])) {
    if (r.id == run_id) return r;
  }
  throw DataError(fmt::format("{}: no run {} of the recipe's streams here", inputs[0], io::ShownText(run_id)));
}

namespace {

/// The label column a prediction reads for its truth, if the recipe names one.
const std::string* TruthColumn(const Recipe& r) {
  if (r.label == LabelSource::kColumn) return &r.label_column;
  if (r.evaluation.mixed.enabled && !r.evaluation.mixed.label_column.empty()) return &r.evaluation.mixed.label_column;
  return nullptr;
}

}  // namespace

RecordingPrediction PredictRecording(const RecipeModel& model, const RunInfo& run, bool keep_features) {
  const Recipe& r = model.recipe();
  LoadOptions lo;
  lo.label_column = TruthColumn(r);
  lo.label_optional = true;
  lo.required_clock = true;
  lo.rate_hz = model.stream_rate_hz;
  const RunSignals sig = LoadRun(r, run, lo);
  RecordingPrediction p;
  p.run = run.name;
  p.streams_present = sig.streams_present;
  p.t0 = sig.t0;
  p.rate_hz = sig.rate_hz;
  p.clock_samples = sig.length;
  p.view_windows.assign(model.views.size(), 0);
  for (const auto& st : sig.streams) {
    p.measured_rate_hz.push_back(st.measured_rate_hz);
    p.skipped_rows += st.skipped_rows;
  }
  const std::size_t n = sig.length;
  // Prefix counts of invalid samples per view's validity.
  std::vector<std::size_t> bad_full(n + 1, 0), bad_required(n + 1, 0);
  for (std::size_t k = 0; k < n; ++k) {
    bad_full[k + 1] = bad_full[k] + (sig.valid[k] == 0 ? 1 : 0);
    bad_required[k + 1] = bad_required[k] + (sig.valid_required[k] == 0 ? 1 : 0);
  }
  RecipeWindowClassifier classifier(model);
  std::vector<std::span<const double>> window(r.channel_names.size());
  const bool all_present = sig.streams_present == r.AllStreams();
  std::uint64_t index = 0;
  for (const auto& [s, L] : CutSegments(r, sig, 0, n)) {
    const std::uint64_t window_index = index++;
    std::uint32_t valid = 0;
    if (all_present && bad_full[s + L] == bad_full[s])
      valid = r.AllStreams();
    else if (bad_required[s + L] == bad_required[s])
      valid = r.RequiredStreams();
    const RecipeModelView* view = model.ViewFor(valid);
    if (view == nullptr) {
      ++p.skipped_invalid;
      continue;
    }
    for (std::size_t c = 0; c < window.size(); ++c) {
      const bool usable = (r.channel_streams[c] & view->streams) == r.channel_streams[c] && !sig.channels[c].empty();
      window[c] = usable ? std::span<const double>(sig.channels[c].data() + s, L) : std::span<const double>{};
    }
    WindowPrediction w;
    w.window = window_index;
    w.end_sample = s + L - 1;
    w.start_s = sig.Time(s);
    w.end_s = sig.Time(s + L - 1);
    try {
      classifier.Classify(window, static_cast<std::size_t>(view - model.views.data()), w, keep_features);
    } catch (const std::runtime_error& e) {
      // A descriptor refused the window (finite samples so large that a sum overflows): name where.
      std::string files;
      for (const auto& f : run.files) {
        if (f) files += (files.empty() ? "" : ", ") + f->string();
      }
      throw DataError(fmt::format("run {} ({}): the window from {:.6g} s to {:.6g} s: {}", run.name, files, w.start_s,
                                  w.end_s, e.what()));
    }
    w.truth = run.label >= 0 ? run.label : sig.labels.empty() ? -1 : sig.labels[s + L - 1];
    ++p.view_windows[w.view];
    if (w.truth >= 0) {
      ++p.labelled;
      p.correct += w.label == w.truth ? 1 : 0;
      p.correct_smoothed += w.smoothed_label == w.truth ? 1 : 0;
    }
    p.windows.push_back(std::move(w));
  }
  return p;
}

}  // namespace underfoot::pipelines
