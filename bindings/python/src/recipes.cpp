// Bindings: underfoot.recipes (docs/python.md). A recipe's evaluation in its two phases
// (pipelines/recipe_eval.hpp): per-run extraction (discover_runs, extract_run) and the evaluation
// over the extracted parts (evaluate_extracted), so that the runs can be extracted anywhere (threads,
// processes, a Dask cluster: underfoot.dask); plus the whole evaluation in one call (evaluate) and the
// windows as numpy arrays for notebooks (windows). The results are the dicts of the CLI's --json.
//
// Errors keep the C++ messages: RecipeError (a bad recipe), recipes.DataError (bad or missing data),
// ValueError (std::invalid_argument: parts that do not fit, bad arguments).
#include <fmt/format.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "common.hpp"
#include "underfoot/eval/parallel.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"
#include "underfoot/pipelines/recipe_features.hpp"

namespace underfoot::python {
namespace {

namespace fs = std::filesystem;
using pipelines::ExtractedRun;
using pipelines::Recipe;
using pipelines::RunInfo;

/// Bumped when the pickled state of Run or ExtractedRun changes shape.
constexpr int kStateVersion = 2;  // 2: segment lengths ([segments])

/// The same for ParallelFor's progress(done, total), under `stage`.
std::function<void(std::size_t, std::size_t)> StageProgress(const ProgressFn& progress, std::string stage) {
  if (!progress) return {};
  return [&progress, stage = std::move(stage)](std::size_t done, std::size_t total) { progress(stage, done, total); };
}

/// The recipe's [model] type name, as in a recipe file.
std::string ModelType(const models::train::ModelSpec& spec) {
  return std::visit(
      [](const auto& p) -> std::string {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, models::train::RandomForestParams>) return "random_forest";
        if constexpr (std::is_same_v<P, models::train::GaussianNbParams>) return "gaussian_nb";
        if constexpr (std::is_same_v<P, models::train::KnnParams>) return "knn";
        if constexpr (std::is_same_v<P, models::train::SvmParams>) return "svm";
        if constexpr (std::is_same_v<P, models::train::MlpParams>) return "mlp";
        if constexpr (std::is_same_v<P, models::train::LogisticRegressionParams>) return "logistic_regression";
        if constexpr (std::is_same_v<P, models::train::DecisionTreeParams>) return "decision_tree";
        if constexpr (std::is_same_v<P, models::train::XgboostParams>) return "xgboost";
        return "unknown";
      },
      spec);
}

}  // namespace

/// The summary load_recipe returns (common.hpp: RecipeModel.recipe too).
py::dict RecipeSummary(const Recipe& r) {
  const pipelines::FeaturePlan plan(r);
  py::dict d;
  d["name"] = r.name;
  d["path"] = r.source.string();
  d["label"] = r.label == pipelines::LabelSource::kFolder     ? "folder"
               : r.label == pipelines::LabelSource::kFileName ? "file_name"
                                                              : "column";
  d["label_column"] = r.label_column;
  d["classes"] = r.classes;
  py::list streams;
  for (const auto& s : r.streams) {
    py::dict sd;
    sd["name"] = s.name;
    sd["file"] = s.file_pattern;
    sd["time_column"] = s.time_column;
    sd["channels"] = s.channels;
    sd["rate_hz"] = s.rate_hz ? py::object(py::float_(*s.rate_hz)) : py::object(py::none());
    sd["required"] = s.required;
    streams.append(sd);
  }
  d["streams"] = streams;
  d["channels"] = r.channel_names;
  py::dict derived;  // in file order (dicts keep insertion order)
  for (const auto& dv : r.derived) derived[py::str(dv.name)] = dv.text;
  d["derived"] = derived;
  d["clock_rate_hz"] = r.clock_rate_hz;
  d["clock_method"] = r.clock_method == pipelines::ClockMethod::kLinear ? "linear" : "hold";
  d["window_s"] = r.window_s;
  d["hop_s"] = r.hop_s;
  d["window_samples"] = r.window_samples;
  d["segments"] = pipelines::SegmentsName(r);
  d["hop_samples"] = r.hop_samples;
  d["partition_samples"] = r.partition_samples;
  d["feature_names"] = plan.names();
  py::dict views;
  const auto view_features = [&](std::uint32_t need) {
    std::vector<std::string> names;
    for (const auto c : plan.Columns(need)) names.push_back(plan.names()[c]);
    return names;
  };
  views["full"] = view_features(r.AllStreams());
  if (r.evaluation.missing == pipelines::MissingStreams::kFallback && r.RequiredStreams() != r.AllStreams()) {
    views["required"] = view_features(r.RequiredStreams());
  }
  d["view_features"] = views;
  py::dict model;
  model["type"] = ModelType(r.model);
  model["params"] = FromJson(models::train::ModelSpecParams(r.model));
  d["model"] = model;
  py::dict smoothing;
  switch (r.smoothing.type) {
    case pipelines::SmoothingSpec::Type::kNone:
      smoothing["type"] = "none";
      break;
    case pipelines::SmoothingSpec::Type::kEma:
      smoothing["type"] = "ema";
      smoothing["alpha"] = r.smoothing.alpha;
      break;
    case pipelines::SmoothingSpec::Type::kHmm:
      smoothing["type"] = "hmm";
      smoothing["switch_probability"] = r.smoothing.switch_probability;
      break;
  }
  d["smoothing"] = smoothing;
  const auto& ev = r.evaluation;
  py::dict e;
  e["folds"] = ev.folds;
  e["partition_s"] = ev.partition_s;
  e["repetitions"] = ev.repetitions;
  e["seed"] = ev.seed;
  e["missing_streams"] = ev.missing == pipelines::MissingStreams::kFallback ? "fallback" : "skip";
  py::list protocols;
  if (ev.protocol_a) protocols.append("a");
  if (ev.protocol_b) protocols.append("b");
  e["protocols"] = protocols;
  e["reference"] = ev.reference;
  if (ev.mixed.enabled) {
    py::dict mixed;
    mixed["folder"] = ev.mixed.folder;
    mixed["run"] = ev.mixed.run;
    mixed["label_column"] = ev.mixed.label_column;
    e["mixed"] = mixed;
  } else {
    e["mixed"] = py::none();
  }
  d["evaluation"] = e;
  d["fingerprint"] = fmt::format("{:08x}", pipelines::ExtractionFingerprint(r));
  return d;
}

namespace {

/// A run descriptor (pipelines::RunInfo) whose files are relative to the data folder, so that it
/// means the same run wherever that folder is mounted: extract_run joins them to its data_dir.
struct Run {
  RunInfo info;

  /// The run as DiscoverRuns gave it under `data_dir`, its files made relative to that folder.
  static Run FromDiscovered(RunInfo info, const fs::path& data_dir) {
    for (auto& f : info.files) {
      if (!f) continue;
      const fs::path rel = f->lexically_relative(data_dir);
      if (!rel.empty() && rel.is_relative() && *rel.begin() != "..") f = rel;
    }
    return Run{std::move(info)};
  }
  /// The RunInfo with its files under `data_dir` (the same paths DiscoverRuns gives there).
  [[nodiscard]] RunInfo Under(const fs::path& data_dir) const {
    RunInfo r = info;
    for (auto& f : r.files) {
      if (f && f->is_relative()) f = data_dir / *f;
    }
    return r;
  }
  [[nodiscard]] py::list Files() const {
    py::list l;
    for (const auto& f : info.files) l.append(f ? py::object(py::str(f->string())) : py::object(py::none()));
    return l;
  }
  [[nodiscard]] py::tuple State() const {
    return py::make_tuple(kStateVersion, info.name, info.folder, info.id, info.label, Files());
  }
  static Run FromState(const py::tuple& t) {
    if (t.size() != 6 || t[0].cast<int>() != kStateVersion) {
      throw std::invalid_argument(
          "underfoot.recipes.Run: the pickled state is not one this version of underfoot writes");
    }
    Run r;
    r.info.name = t[1].cast<std::string>();
    r.info.folder = t[2].cast<std::string>();
    r.info.id = t[3].cast<std::string>();
    r.info.label = t[4].cast<std::int32_t>();
    for (const auto& f : t[5].cast<py::list>()) {
      if (f.is_none()) {
        r.info.files.emplace_back(std::nullopt);
      } else {
        r.info.files.emplace_back(fs::path(f.cast<std::string>()));
      }
    }
    return r;
  }
};

/// One run's extracted part (pipelines::ExtractedRun) with its descriptor; pickled as metadata and
/// numpy arrays.
struct Extracted {
  ExtractedRun part;
  Run run;  ///< files relative to the data folder
};

/// A read-only numpy view of `v`, kept alive by `owner` (no copy).
template <class T>
py::array_t<T> ViewOf(const std::vector<T>& v, const py::handle& owner, std::vector<py::ssize_t> shape) {
  std::vector<py::ssize_t> strides(shape.size());
  py::ssize_t step = sizeof(T);
  for (std::size_t i = shape.size(); i-- > 0;) {
    strides[i] = step;
    step *= shape[i];
  }
  py::array_t<T> a(shape, strides, v.data(), owner);
  a.attr("setflags")(py::arg("write") = false);
  return a;
}
template <class T>
py::array_t<T> ViewOf(const std::vector<T>& v, const py::handle& owner) {
  return ViewOf(v, owner, {static_cast<py::ssize_t>(v.size())});
}

/// The values of a pickled array, which must hold `n` of them.
template <class T>
std::vector<T> VectorFrom(const py::handle& obj, std::size_t n, const char* what) {
  const auto a = py::cast<Array<T>>(obj);
  if (static_cast<std::size_t>(a.size()) != n) {
    throw std::invalid_argument(
        fmt::format("underfoot.recipes.ExtractedRun: the pickled {} has {} values, expected {}", what, a.size(), n));
  }
  return std::vector<T>(a.data(), a.data() + n);
}

py::tuple ExtractedState(const py::object& self) {
  const auto& x = self.cast<const Extracted&>();
  const ExtractedRun& p = x.part;
  py::dict meta;
  meta["duration_s"] = p.summary.duration_s;
  meta["streams_present"] = p.summary.streams_present;
  meta["measured_rate_hz"] = p.summary.measured_rate_hz;
  meta["gaps"] = p.gaps;
  meta["t0"] = p.t0;
  meta["rate_hz"] = p.rate_hz;
  meta["length"] = p.length;
  meta["fingerprint"] = p.fingerprint;
  meta["read_s"] = p.read_s;
  meta["features_s"] = p.features_s;
  meta["num_features"] = p.windows.num_features;
  meta["dropped_invalid"] = p.windows.dropped_invalid;
  meta["dropped_unlabelled"] = p.windows.dropped_unlabelled;
  meta["dropped_across"] = p.windows.dropped_across;
  const auto& sc = p.windows.segmenter;
  meta["segmenter"] = py::make_tuple(sc.segments, sc.warmup, sc.too_short, sc.too_long, sc.truncated);
  const auto rows = static_cast<py::ssize_t>(p.windows.rows());
  const auto cols = static_cast<py::ssize_t>(p.windows.num_features);
  return py::make_tuple(kStateVersion, x.run.State(), meta, ViewOf(p.windows.features, self, {rows, cols}),
                        ViewOf(p.windows.label, self), ViewOf(p.windows.partition, self), ViewOf(p.windows.start, self),
                        ViewOf(p.windows.partition_label, self), ViewOf(p.windows.length, self));
}

Extracted ExtractedFromState(const py::tuple& t) {
  if (t.size() != 9 || t[0].cast<int>() != kStateVersion) {
    throw std::invalid_argument(
        "underfoot.recipes.ExtractedRun: the pickled state is not one this version of underfoot writes");
  }
  Extracted x;
  x.run = Run::FromState(t[1].cast<py::tuple>());
  const auto meta = t[2].cast<py::dict>();
  ExtractedRun& p = x.part;
  p.info = x.run.info;
  p.summary.name = p.info.name;
  p.summary.label = p.info.label;
  p.summary.duration_s = meta["duration_s"].cast<double>();
  p.summary.streams_present = meta["streams_present"].cast<std::uint32_t>();
  p.summary.measured_rate_hz = meta["measured_rate_hz"].cast<std::vector<double>>();
  p.gaps = meta["gaps"].cast<std::size_t>();
  p.t0 = meta["t0"].cast<double>();
  p.rate_hz = meta["rate_hz"].cast<double>();
  p.length = meta["length"].cast<std::size_t>();
  p.fingerprint = meta["fingerprint"].cast<std::uint32_t>();
  p.read_s = meta["read_s"].cast<double>();
  p.features_s = meta["features_s"].cast<double>();
  auto& w = p.windows;
  w.num_features = meta["num_features"].cast<std::size_t>();
  w.dropped_invalid = meta["dropped_invalid"].cast<std::size_t>();
  w.dropped_unlabelled = meta["dropped_unlabelled"].cast<std::size_t>();
  w.dropped_across = meta["dropped_across"].cast<std::size_t>();
  const auto sc = meta["segmenter"].cast<std::array<std::uint32_t, 5>>();
  w.segmenter = {sc[0], sc[1], sc[2], sc[3], sc[4]};
  const auto rows = static_cast<std::size_t>(py::cast<Array<std::int32_t>>(t[4]).size());
  w.features = VectorFrom<double>(t[3], rows * w.num_features, "features");
  w.label = VectorFrom<std::int32_t>(t[4], rows, "labels");
  w.run.assign(rows, 0);
  w.partition = VectorFrom<std::uint32_t>(t[5], rows, "partitions");
  w.start = VectorFrom<std::size_t>(t[6], rows, "starts");
  w.length = VectorFrom<std::size_t>(t[8], rows, "lengths");
  w.partition_label = VectorFrom<std::int32_t>(
      t[7], static_cast<std::size_t>(py::cast<Array<std::int32_t>>(t[7]).size()), "partition labels");
  p.summary.windows = rows;
  return x;
}

/// The C++ parts of a list of ExtractedRun (copied: the Python objects stay as they are).
std::vector<const Extracted*> PartsOf(const py::sequence& parts) {
  std::vector<const Extracted*> out;
  for (const auto& p : parts) {
    if (!py::isinstance<Extracted>(p)) {
      throw py::type_error(
          fmt::format("parts: expected underfoot.recipes.ExtractedRun items (extract_run's results), got {}",
                      py::str(py::type::handle_of(p).attr("__name__")).cast<std::string>()));
    }
    out.push_back(&p.cast<const Extracted&>());
  }
  return out;
}
std::vector<ExtractedRun> Copies(const std::vector<const Extracted*>& parts) {
  std::vector<ExtractedRun> out;
  out.reserve(parts.size());
  for (const auto* p : parts) out.push_back(p->part);
  return out;
}

/// DiscoverRuns and ExtractRun of every run on `threads` threads (call without the GIL).
std::vector<ExtractedRun> ExtractAll(const Recipe& recipe, const fs::path& data_dir, std::size_t threads,
                                     const ProgressFn& progress) {
  const auto infos = pipelines::DiscoverRuns(recipe, data_dir);
  const pipelines::FeaturePlan plan(recipe);
  std::vector<ExtractedRun> runs(infos.size());
  eval::ParallelFor(
      infos.size(), threads, [&](std::size_t i) { runs[i] = pipelines::ExtractRun(recipe, plan, infos[i]); },
      StageProgress(progress, "read runs and features"));
  return runs;
}

pipelines::RecipeEvalOptions OptionsOf(bool quick, std::size_t threads, const std::optional<std::string>& model,
                                       const std::optional<fs::path>& export_windows, ProgressRelay& progress) {
  if (threads < 1 || threads > 256) throw py::value_error(fmt::format("threads: {} is out of range [1, 256]", threads));
  pipelines::RecipeEvalOptions o;
  o.quick = quick;
  o.threads = threads;
  o.model_type = model;
  o.export_windows = export_windows;
  o.progress = progress.Fn();
  return o;
}

py::object EvaluationDict(const pipelines::RecipeEvaluation& e) { return FromJson(pipelines::ToJson(e)); }

py::dict Windows(const fs::path& recipe_path, const fs::path& data_dir, const py::object& parts,
                 const std::string& view, std::size_t threads, const py::object& progress) {
  if (view != "full" && view != "required" && view != "all") {
    throw py::value_error(fmt::format("view: \"{}\" is not one of \"full\", \"required\", \"all\"", view));
  }
  ProgressRelay relay(progress);
  const ProgressFn progress_fn = relay.Fn();
  std::vector<const Extracted*> given;
  const bool extract = parts.is_none();
  if (!extract) given = PartsOf(parts.cast<py::sequence>());
  std::optional<Recipe> recipe;
  std::vector<ExtractedRun> runs;
  pipelines::WindowSet ws;
  std::vector<double> x, start_s, end_s;
  std::vector<std::int32_t> y;
  std::vector<std::int64_t> groups, partitions;
  std::vector<std::size_t> columns;
  {
    const py::gil_scoped_release release;
    recipe.emplace(pipelines::LoadRecipe(recipe_path));
    runs = extract ? ExtractAll(*recipe, data_dir, threads, progress_fn) : Copies(given);
    ws = pipelines::MergeExtracted(*recipe, runs);
    const pipelines::FeaturePlan plan(*recipe);
    const std::uint32_t need = view == "full"       ? recipe->AllStreams()
                               : view == "required" ? recipe->RequiredStreams()
                                                    : 0U;
    if (view == "all") {
      for (std::size_t c = 0; c < plan.size(); ++c) columns.push_back(c);
    } else {
      columns = plan.Columns(need);
    }
    for (std::size_t r = 0; r < ws.rows(); ++r) {
      const ExtractedRun& run = runs[ws.run[r]];
      if ((run.summary.streams_present & need) != need) continue;
      const auto row = ws.Row(r);
      for (const auto c : columns) x.push_back(row[c]);
      y.push_back(ws.label[r]);
      groups.push_back(ws.run[r]);
      partitions.push_back(ws.partition[r]);
      start_s.push_back(run.Time(ws.start[r]));
      end_s.push_back(run.Time(ws.start[r] + ws.length[r] - 1));
    }
  }
  relay.Raise();
  const pipelines::FeaturePlan plan(*recipe);
  std::vector<std::string> feature_names, run_names;
  for (const auto c : columns) feature_names.push_back(plan.names()[c]);
  for (const auto& r : runs) run_names.push_back(r.info.name);
  const auto n = static_cast<py::ssize_t>(y.size());
  py::dict d;
  d["X"] = ToNumpy(std::move(x), {n, static_cast<py::ssize_t>(columns.size())});
  d["y"] = ToNumpy(std::move(y));
  d["groups"] = ToNumpy(std::move(groups));
  d["partitions"] = ToNumpy(std::move(partitions));
  d["start_s"] = ToNumpy(std::move(start_s));
  d["end_s"] = ToNumpy(std::move(end_s));
  d["feature_names"] = feature_names;
  d["runs"] = run_names;
  d["classes"] = recipe->classes;
  d["view"] = view;
  return d;
}

}  // namespace

void RegisterRecipes(py::module_& parent) {
  auto m = parent.def_submodule(
      "recipes",
      "Recipes (docs/recipes.md) from Python: a recipe's evaluation in two phases, per-run extraction (discover_runs, "
      "extract_run: one independent task per run) and the evaluation over the extracted parts (evaluate_extracted), "
      "which gives the same dict as `underfoot evaluate --recipe R --data D --json` (underfoot.dask runs the first "
      "phase "
      "on a Dask cluster); evaluate does both in one process; windows gives the feature matrix for notebooks.");
  py::register_exception<pipelines::DataError>(m, "DataError", PyExc_ValueError);
  // Importable by its name, so that pickle finds Run, ExtractedRun and DataError (Dask workers).
  py::module_::import("sys").attr("modules")[m.attr("__name__")] = m;

  m.def(
      "load_recipe",
      [](const fs::path& path) {
        std::optional<Recipe> r;
        {
          const py::gil_scoped_release release;
          r.emplace(pipelines::LoadRecipe(path));
        }
        return RecipeSummary(*r);
      },
      py::arg("path"),
      "Read and check a recipe file; returns its summary as a dict: name, path, label, classes, streams (name, file, "
      "time_column, channels, rate_hz (None = measured), required), channels, derived, clock, window and hop, "
      "feature_names, view_features (the features of the 'full' and 'required' views), model (type, params), "
      "smoothing, "
      "evaluation and the extraction fingerprint. Raises underfoot.RecipeError with the recipe's message (file:line: "
      "key).");

  py::class_<Run>(
      m, "Run",
      "One run of a dataset as discover_runs finds it (pipelines::RunInfo): name ('CLASS/id'), folder, id, label "
      "(class index; -1 with per-sample labels) and one file per recipe stream (None when the run lacks it), "
      "relative to the data folder. Picklable; extract_run reads it under any data_dir.")
      .def_property_readonly("name", [](const Run& r) { return r.info.name; })
      .def_property_readonly("folder", [](const Run& r) { return r.info.folder; })
      .def_property_readonly("id", [](const Run& r) { return r.info.id; })
      .def_property_readonly("label", [](const Run& r) { return r.info.label; })
      .def_property_readonly("files", &Run::Files, "Per recipe stream, its file relative to the data folder, or None.")
      .def("__repr__",
           [](const Run& r) { return fmt::format("underfoot.recipes.Run('{}', label={})", r.info.name, r.info.label); })
      .def("__eq__",
           [](const Run& a, const py::object& b) -> py::object {
             if (!py::isinstance<Run>(b)) return py::reinterpret_borrow<py::object>(Py_NotImplemented);
             return py::bool_(a.State().equal(b.cast<const Run&>().State()));
           })
      .def("__hash__", [](const Run& r) { return py::hash(r.State()); })
      .def(
          "__dask_tokenize__", [](const Run& r) { return r.State(); },
          "Deterministic Dask keys: the run's identity and files.")
      .def(py::pickle([](const Run& r) { return r.State(); }, [](const py::tuple& t) { return Run::FromState(t); }));

  m.def(
      "discover_runs",
      [](const fs::path& recipe_path, const fs::path& data_dir) {
        std::vector<Run> runs;
        const py::gil_scoped_release release;
        const Recipe recipe = pipelines::LoadRecipe(recipe_path);
        for (auto& info : pipelines::DiscoverRuns(recipe, data_dir))
          runs.push_back(Run::FromDiscovered(std::move(info), data_dir));
        return runs;
      },
      py::arg("recipe_path"), py::arg("data_dir"),
      "The runs of the recipe's dataset under data_dir, in the order the evaluation numbers them (class, then id): a "
      "list of picklable Run. Raises underfoot.RecipeError for a bad recipe, underfoot.recipes.DataError for a missing "
      "folder or class.");

  py::class_<Extracted>(
      m, "ExtractedRun",
      "One run's extracted part (pipelines::ExtractedRun): its windows with their features, labels and "
      "partitions (numbered within the run), and its summary. Made by extract_run, consumed by "
      "evaluate_extracted and windows. Picklable (metadata and numpy arrays), so it can be made on a "
      "Dask worker. The array properties are read-only views into the part (no copy).")
      .def_property_readonly(
          "run", [](const Extracted& x) { return x.run; }, "The Run it was extracted from.")
      .def_property_readonly("name", [](const Extracted& x) { return x.part.info.name; })
      .def_property_readonly("label", [](const Extracted& x) { return x.part.info.label; })
      .def_property_readonly(
          "windows", [](const Extracted& x) { return x.part.windows.rows(); }, "Number of windows.")
      .def_property_readonly("num_features", [](const Extracted& x) { return x.part.windows.num_features; })
      .def_property_readonly(
          "features",
          [](const py::object& self) {
            const auto& w = self.cast<const Extracted&>().part.windows;
            return ViewOf(w.features, self,
                          {static_cast<py::ssize_t>(w.rows()), static_cast<py::ssize_t>(w.num_features)});
          },
          "windows x recipe features (float64; NaN for features of a stream the run lacks).")
      .def_property_readonly(
          "labels",
          [](const py::object& self) { return ViewOf(self.cast<const Extracted&>().part.windows.label, self); },
          "Class index of each window (int32).")
      .def_property_readonly(
          "partitions",
          [](const py::object& self) { return ViewOf(self.cast<const Extracted&>().part.windows.partition, self); },
          "Partition of each window within the run (uint32, from 0).")
      .def_property_readonly(
          "starts",
          [](const py::object& self) { return ViewOf(self.cast<const Extracted&>().part.windows.start, self); },
          "First clock sample of each window (uint64).")
      .def_property_readonly(
          "lengths",
          [](const py::object& self) { return ViewOf(self.cast<const Extracted&>().part.windows.length, self); },
          "Clock samples of each window (uint64): the window length, or each stride's or contact's own "
          "([segments]).")
      .def_property_readonly(
          "start_s",
          [](const Extracted& x) {
            std::vector<double> t;
            for (const auto s : x.part.windows.start) t.push_back(x.part.Time(s));
            return ToNumpy(std::move(t));
          },
          "Start time of each window, run time in seconds.")
      .def_property_readonly("duration_s", [](const Extracted& x) { return x.part.summary.duration_s; })
      .def_property_readonly(
          "measured_rate_hz", [](const Extracted& x) { return x.part.summary.measured_rate_hz; },
          "Per recipe stream, its measured rate (0 when missing).")
      .def_property_readonly("gaps", [](const Extracted& x) { return x.part.gaps; })
      .def_property_readonly("dropped_invalid", [](const Extracted& x) { return x.part.windows.dropped_invalid; })
      .def_property_readonly("dropped_unlabelled", [](const Extracted& x) { return x.part.windows.dropped_unlabelled; })
      .def_property_readonly("read_s", [](const Extracted& x) { return x.part.read_s; })
      .def_property_readonly("features_s", [](const Extracted& x) { return x.part.features_s; })
      .def_property_readonly(
          "fingerprint", [](const Extracted& x) { return fmt::format("{:08x}", x.part.fingerprint); },
          "The extraction fingerprint of the recipe it was made with (load_recipe's).")
      .def("__repr__",
           [](const Extracted& x) {
             return fmt::format("underfoot.recipes.ExtractedRun('{}', windows={}, features={})", x.part.info.name,
                                x.part.windows.rows(), x.part.windows.num_features);
           })
      .def(py::pickle([](const py::object& self) { return ExtractedState(self); },
                      [](const py::tuple& t) { return ExtractedFromState(t); }));

  m.def(
      "extract_run",
      [](const fs::path& recipe_path, const fs::path& data_dir, const Run& run) {
        Extracted x;
        x.run = run;
        const py::gil_scoped_release release;
        const Recipe recipe = pipelines::LoadRecipe(recipe_path);
        x.part = pipelines::ExtractRun(recipe, run.Under(data_dir));
        return x;
      },
      py::arg("recipe_path"), py::arg("data_dir"), py::arg("run"),
      "Phase 1 for one run (pipelines::ExtractRun): read the run's files under data_dir, cut its windows and compute "
      "their features. A pure function of its arguments (one Dask task per run). Returns an ExtractedRun. Raises "
      "underfoot.recipes.DataError naming the file (and line) for bad data, underfoot.RecipeError for a bad recipe.");

  m.def(
      "evaluate_extracted",
      [](const fs::path& recipe_path, const fs::path& data_dir, const py::sequence& parts, bool quick,
         std::size_t threads, const std::optional<std::string>& model, const std::optional<fs::path>& export_windows,
         const py::object& progress) {
        const auto given = PartsOf(parts);
        ProgressRelay relay(progress);
        const auto options = OptionsOf(quick, threads, model, export_windows, relay);
        std::optional<pipelines::RecipeEvaluation> e;
        {
          const py::gil_scoped_release release;
          const Recipe recipe = pipelines::LoadRecipe(recipe_path);
          e.emplace(pipelines::EvaluateExtracted(recipe, data_dir, Copies(given), options));
        }
        relay.Raise();
        return EvaluationDict(*e);
      },
      py::arg("recipe_path"), py::arg("data_dir"), py::arg("parts"), py::arg("quick") = false, py::arg("threads") = 2,
      py::arg("model") = py::none(), py::arg("export_windows") = py::none(), py::arg("progress") = py::none(),
      "Phase 2 (pipelines::EvaluateExtracted): views, cross-validation (a) and (b) and the mixed run (c) over the "
      "parts "
      "of extract_run, given in discover_runs order (a subset is allowed). Returns the dict of the CLI's --json "
      "output; "
      "with every run's part it has the CLI's numbers exactly. quick, threads, model (a model type replacing the "
      "recipe's) and export_windows (CSV path) are the CLI's --quick, --threads, --model and --export-windows; "
      "progress(stage, done, total) is called with the GIL held (an exception it raises is raised again when the call "
      "returns; the work is not interrupted). timing.read_s and features_s are the parts' own "
      "seconds summed over runs. Raises ValueError naming the run for parts out of order, repeated or extracted with "
      "another recipe.");

  m.def(
      "evaluate",
      [](const fs::path& recipe_path, const fs::path& data_dir, bool quick, std::size_t threads,
         const std::optional<std::string>& model, const std::optional<fs::path>& export_windows,
         const py::object& progress) {
        ProgressRelay relay(progress);
        const auto options = OptionsOf(quick, threads, model, export_windows, relay);
        std::optional<pipelines::RecipeEvaluation> e;
        {
          const py::gil_scoped_release release;
          const Recipe recipe = pipelines::LoadRecipe(recipe_path);
          e.emplace(pipelines::EvaluateRecipe(recipe, data_dir, options));
        }
        relay.Raise();
        return EvaluationDict(*e);
      },
      py::arg("recipe_path"), py::arg("data_dir"), py::arg("quick") = false, py::arg("threads") = 2,
      py::arg("model") = py::none(), py::arg("export_windows") = py::none(), py::arg("progress") = py::none(),
      "The whole evaluation in this process (pipelines::EvaluateRecipe), as `underfoot evaluate --recipe recipe_path "
      "--data data_dir --json`: returns the same dict. Arguments as for evaluate_extracted.");

  m.def(
      "windows", &Windows, py::arg("recipe_path"), py::arg("data_dir"), py::arg("parts") = py::none(),
      py::arg("view") = "full", py::arg("threads") = 2, py::arg("progress") = py::none(),
      "The windows of protocols (a)/(b) as numpy arrays, for notebooks: a dict with X (windows x features of the view, "
      "float64), y (class index, int32), groups (run index into 'runs', int64: for grouped cross-validation), "
      "partitions (global partition ids, int64), start_s and end_s (window times in the run's time), feature_names, "
      "runs (run names), classes and view. view 'full' takes the runs with every stream on all features, 'required' "
      "every run on the features of the required streams, 'all' every window and feature (NaN where a stream is "
      "missing). parts: extract_run's results in discover_runs order; None extracts every run here on `threads` "
      "threads.");
}

}  // namespace underfoot::python
