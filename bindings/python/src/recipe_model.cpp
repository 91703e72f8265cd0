// Bindings: underfoot.RecipeModel and underfoot.RecipeStream (docs/python.md, "Recipe models"). The
// recipe runtime of pipelines/recipe_model.hpp and recipe_live.hpp: train a model on every window of
// a recipe's dataset, save and load it as the CLI's "recipe_model" file, predict a recording as
// `underfoot predict --json` does (the same dict) and run the live recognizer sample by sample,
// each record the dict of the JSON line `underfoot stream` prints (FormatRecipeRecord, parsed).
//
// Errors keep the C++ messages: RecipeError (a bad recipe), recipes.DataError (bad or missing data),
// ModelFileError (a damaged or foreign model file), ValueError (bad arguments).
#include "underfoot/pipelines/recipe_model.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "common.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_live.hpp"

namespace underfoot::python {
namespace {

namespace fs = std::filesystem;
using pipelines::LiveRecord;
using pipelines::RecipeLiveRecognizer;
using pipelines::RecipeModel;

/// The names of a stream bit set, in recipe order.
std::vector<std::string> StreamNames(const pipelines::Recipe& r, std::uint32_t streams) {
  std::vector<std::string> names;
  for (std::size_t s = 0; s < r.streams.size(); ++s) {
    if ((streams & (1U << s)) != 0) names.push_back(r.streams[s].name);
  }
  return names;
}

std::string JoinedStreamNames(const pipelines::Recipe& r) {
  std::string s;
  for (const auto& st : r.streams) s += (s.empty() ? "" : ", ") + st.name;
  return s;
}

/// A trained or loaded recipe model, shared with the streams made from it (a stream keeps its model
/// alive).
class PyRecipeModel {
 public:
  explicit PyRecipeModel(RecipeModel&& m, std::vector<io::NamedPath> inputs = {})
      : model_(std::make_shared<const RecipeModel>(std::move(m))), inputs_(std::move(inputs)) {}
  explicit PyRecipeModel(std::shared_ptr<const RecipeModel> m) : model_(std::move(m)) {}

  static PyRecipeModel Train(const fs::path& recipe_path, const fs::path& data_dir,
                             const std::optional<std::string>& model_type, const std::optional<std::string>& view,
                             bool quick, std::size_t threads, const py::object& progress) {
    if (threads < 1 || threads > 256)
      throw py::value_error(fmt::format("threads: {} is out of range [1, 256]", threads));
    ProgressRelay relay(progress);
    pipelines::RecipeTrainOptions o;
    o.view = view.value_or("");
    o.model_type = model_type;
    o.quick = quick;
    o.threads = threads;
    o.progress = relay.Fn();
    std::optional<RecipeModel> model;
    std::vector<io::NamedPath> inputs{{"recipe", recipe_path}};
    {
      const py::gil_scoped_release release;
      const std::string text = io::ReadInputFileAs<pipelines::RecipeError>(recipe_path, io::kRecipeLimits);
      model.emplace(pipelines::TrainRecipeModel(text, recipe_path.string(), data_dir, o));
      // The run files are inputs too: save() must not replace one of them (as train -o).
      for (const auto& run : pipelines::DiscoverRuns(model->recipe(), data_dir)) {
        for (const auto& file : run.files) {
          if (file) inputs.push_back({"data (run " + run.name + ")", *file});
        }
      }
    }
    relay.Raise();
    return PyRecipeModel(std::move(*model), std::move(inputs));
  }

  static PyRecipeModel Load(const fs::path& path) {
    std::optional<RecipeModel> model;
    {
      const py::gil_scoped_release release;
      model.emplace(pipelines::LoadRecipeModel(path));
    }
    return PyRecipeModel(std::move(*model));
  }

  void Save(const fs::path& path) const {
    const py::gil_scoped_release release;
    const std::vector<io::NamedPath> outputs{{"path", path}};
    io::RefuseOutputsThatAreInputs(inputs_, outputs);
    pipelines::SaveRecipeModel(path, *model_);
  }

  /// The recording of `what`: a run folder (with `run`, the run of that id in it) or a mapping
  /// stream name -> file.
  [[nodiscard]] pipelines::RunInfo Recording(const py::object& what, const std::optional<std::string>& run) const {
    const auto& recipe = model_->recipe();
    if (py::isinstance<py::dict>(what)) {
      if (run) throw py::value_error("run= goes with a run folder, not with a mapping of stream files");
      std::vector<std::string> pairs;
      for (const auto& [k, v] : what.cast<py::dict>()) {
        if (!py::isinstance<py::str>(k)) {
          throw py::type_error(fmt::format("predict_run: the mapping's keys are stream names ({}), got {}",
                                           JoinedStreamNames(recipe), py::repr(k).cast<std::string>()));
        }
        if (v.is_none()) continue;  // an optional stream that is not there
        const auto name = k.cast<std::string>();
        if (name.find('=') != std::string::npos) {
          throw pipelines::DataError(fmt::format("predict_run: no stream \"{}\" in the model's recipe (streams: {})",
                                                 io::ShownText(name), JoinedStreamNames(recipe)));
        }
        const auto file = py::module_::import("os").attr("fspath")(v).cast<std::string>();
        pairs.push_back(name + "=" + file);
      }
      return pipelines::FindRecording(*model_, pairs);
    }
    const fs::path folder = py::module_::import("os").attr("fspath")(what).cast<std::string>();
    const auto runs = pipelines::FindRunsIn(recipe, folder);
    if (run) {
      for (const auto& r : runs) {
        if (r.id == *run) return r;
      }
      throw pipelines::DataError(
          fmt::format("{}: no run {} of the recipe's streams here", folder.string(), io::ShownText(*run)));
    }
    if (runs.empty()) {
      std::string patterns;
      for (const auto& s : recipe.streams) patterns += (patterns.empty() ? "" : ", ") + s.file_pattern;
      throw pipelines::DataError(
          fmt::format("{}: no run of the recipe's streams here (files {})", folder.string(), patterns));
    }
    if (runs.size() > 1) {
      std::string ids;
      for (const auto& r : runs) ids += (ids.empty() ? "" : ", ") + r.id;
      throw pipelines::DataError(
          fmt::format("{}: {} runs here ({}): give one with run=ID", folder.string(), runs.size(), ids));
    }
    return runs[0];
  }

  [[nodiscard]] py::object PredictRun(const py::object& what, const std::optional<std::string>& run) const {
    const pipelines::RunInfo info = Recording(what, run);
    std::optional<pipelines::RecordingPrediction> p;
    {
      const py::gil_scoped_release release;
      p.emplace(pipelines::PredictRecording(*model_, info));
    }
    return FromJson(pipelines::ToJson(*model_, *p));
  }

  [[nodiscard]] std::string PredictionCsv(const py::object& what, const std::optional<std::string>& run) const {
    const pipelines::RunInfo info = Recording(what, run);
    const py::gil_scoped_release release;
    return pipelines::PredictionCsv(*model_, pipelines::PredictRecording(*model_, info));
  }

  [[nodiscard]] py::dict Views() const {
    const auto& m = *model_;
    py::dict d;
    for (const auto& v : m.views) {
      py::dict vd;
      vd["streams"] = StreamNames(m.recipe(), v.streams);
      std::vector<std::string> features;
      for (const auto c : v.columns) features.push_back(m.plan().names()[c]);
      vd["feature_names"] = features;
      vd["classifier"] = std::string(v.classifier->Kind());
      vd["priors"] = v.priors;
      vd["feature_min"] = v.feature_min;
      vd["feature_max"] = v.feature_max;
      vd["training_windows"] = v.training_windows;
      vd["training_runs"] = v.training_runs;
      // The calibrated unknown score (docs/open_set.md), or why the view has none.
      if (v.unknown) {
        py::dict ud;
        ud["alpha"] = v.unknown->params().alpha;
        ud["smoothing_windows"] = v.unknown->params().smoothing_windows;
        ud["reference_windows"] = v.unknown->reference_rows();
        ud["calibration_windows"] = v.unknown->calibration_windows();
        vd["unknown"] = ud;
      } else {
        vd["unknown"] = py::none();
        vd["unknown_note"] = v.unknown_note;
      }
      d[py::str(v.name)] = vd;
    }
    return d;
  }

  [[nodiscard]] py::list Streams() const {
    const auto& r = model_->recipe();
    py::list l;
    for (std::size_t s = 0; s < r.streams.size(); ++s) {
      py::dict sd;
      sd["name"] = r.streams[s].name;
      sd["channels"] = r.streams[s].channels;
      sd["required"] = r.streams[s].required;
      sd["rate_hz"] = model_->stream_rate_hz[s];
      l.append(sd);
    }
    return l;
  }

  [[nodiscard]] std::string Repr() const {
    const auto& m = *model_;
    std::string views;
    for (const auto& v : m.views) views += (views.empty() ? "" : ", ") + v.name;
    return fmt::format("underfoot.RecipeModel(recipe='{}', classes={}, views=[{}], model='{}')", m.recipe().name,
                       m.classes().size(), views, m.model_description);
  }

  [[nodiscard]] std::string Pickled() const { return pipelines::RecipeModelToJson(*model_).dump(); }
  static PyRecipeModel Unpickled(const std::string& text) {
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception& e) {
      throw py::value_error(
          fmt::format("underfoot.RecipeModel: the pickled state is not a recipe model: {}", e.what()));
    }
    return PyRecipeModel(pipelines::RecipeModelFromJson(j, "pickled RecipeModel"));
  }

  [[nodiscard]] const RecipeModel& get() const { return *model_; }
  [[nodiscard]] const std::shared_ptr<const RecipeModel>& shared() const { return model_; }

 private:
  std::shared_ptr<const RecipeModel> model_;
  std::vector<io::NamedPath> inputs_;  // what it was trained from: save() refuses to replace them
};

const char* VerdictName(RecipeLiveRecognizer::Verdict v) {
  switch (v) {
    case RecipeLiveRecognizer::Verdict::kAccepted:
      return "accepted";
    case RecipeLiveRecognizer::Verdict::kNonFinite:
      return "non_finite";
    case RecipeLiveRecognizer::Verdict::kNotIncreasing:
      return "not_increasing";
    case RecipeLiveRecognizer::Verdict::kDuplicate:
      return "duplicate";
    case RecipeLiveRecognizer::Verdict::kAfterEnd:
      return "after_end";
  }
  return "accepted";
}

/// The live recognizer of a recipe model, sample by sample.
class PyRecipeStream {
 public:
  PyRecipeStream(const PyRecipeModel& model, double optional_timeout_s, double clock_jump_s) : model_(model.shared()) {
    if (!std::isfinite(optional_timeout_s) || optional_timeout_s < 0.0) {
      throw py::value_error(
          fmt::format("optional_timeout_s: {} must be a finite number >= 0 (0 = the default)", optional_timeout_s));
    }
    if (!std::isfinite(clock_jump_s) || clock_jump_s < 0.0) {
      throw py::value_error(
          fmt::format("clock_jump_s: {} must be a finite number >= 0 (0 = the default)", clock_jump_s));
    }
    pipelines::RecipeLiveConfig o;
    o.optional_timeout_s = optional_timeout_s;
    o.clock_jump_s = clock_jump_s;
    recognizer_ = std::make_unique<RecipeLiveRecognizer>(*model_, o);
  }

  py::list Push(const std::string& stream, double time_s, const py::object& values) {
    const std::size_t s = StreamIndex(stream, "push");
    const auto v = Values(s, values);
    last_verdict_ = recognizer_->Step(s, time_s, v, records_);
    return Records();
  }

  py::list PushMany(const std::string& stream, const DoubleArray& times, const DoubleArray& values) {
    const std::size_t s = StreamIndex(stream, "push_many");
    const auto& spec = model_->recipe().streams[s];
    const auto t = Vector(times, "times");
    const std::size_t width = spec.channels.size();
    if (values.ndim() != 2 || static_cast<std::size_t>(values.shape(1)) != width) {
      throw py::value_error(
          fmt::format("push_many: values must be a 2-D array of samples x {} channels of stream {} ({}), got shape {}",
                      width, spec.name, fmt::join(spec.channels, ", "), ShapeText(values)));
    }
    const MatrixView x = Matrix(values, "values");
    if (x.rows != t.size())
      throw py::value_error(fmt::format("push_many: {} times but {} rows of values", t.size(), x.rows));
    for (std::size_t i = 0; i < t.size(); ++i) last_verdict_ = recognizer_->Step(s, t[i], x.Row(i), records_);
    return Records();
  }

  py::list EndStream(const std::string& stream) {
    recognizer_->EndStream(StreamIndex(stream, "end_stream"), records_);
    return Records();
  }

  py::list Finish() {
    recognizer_->Finish(records_);
    return Records();
  }

  [[nodiscard]] py::dict Counters() const {
    const auto& r = model_->recipe();
    const auto& c = recognizer_->counters();
    py::dict d;
    d["clock_samples"] = c.clock_samples;
    d["windows"] = c.windows;
    d["skipped_invalid"] = c.skipped_invalid;
    d["clock_resets"] = c.clock_resets;
    py::dict views;
    for (std::size_t v = 0; v < model_->views.size(); ++v) views[py::str(model_->views[v].name)] = c.view_windows[v];
    d["view_windows"] = views;
    py::dict streams;
    for (std::size_t s = 0; s < r.streams.size(); ++s) {
      const auto& sc = recognizer_->stream_counters()[s];
      py::dict sd;
      sd["samples"] = sc.samples;
      sd["dropped"] = sc.non_finite + sc.not_increasing + sc.duplicate + sc.overflow_dropped + sc.after_end;
      sd["non_finite"] = sc.non_finite;
      sd["not_increasing"] = sc.not_increasing;
      sd["duplicate"] = sc.duplicate;
      sd["overflow_dropped"] = sc.overflow_dropped;
      sd["after_end"] = sc.after_end;
      sd["silences"] = sc.silences;
      sd["started"] = sc.started;
      sd["ended"] = sc.ended;
      sd["silent"] = sc.silent;
      sd["first_s"] = sc.started ? py::object(py::float_(sc.first_s)) : py::object(py::none());
      sd["last_s"] = sc.started ? py::object(py::float_(sc.last_s)) : py::object(py::none());
      sd["optional_timeout_s"] =
          r.streams[s].required ? py::object(py::none()) : py::object(py::float_(recognizer_->optional_timeout_s(s)));
      streams[py::str(r.streams[s].name)] = sd;
    }
    d["streams"] = streams;
    return d;
  }

  [[nodiscard]] std::optional<std::string> LastVerdict() const {
    if (!last_verdict_) return std::nullopt;
    return std::string(VerdictName(*last_verdict_));
  }
  [[nodiscard]] double ClockJump() const { return recognizer_->clock_jump_s(); }
  [[nodiscard]] PyRecipeModel Model() const { return PyRecipeModel(model_); }

 private:
  std::size_t StreamIndex(const std::string& stream, const char* where) const {
    const auto& r = model_->recipe();
    for (std::size_t s = 0; s < r.streams.size(); ++s) {
      if (r.streams[s].name == stream) return s;
    }
    throw py::value_error(fmt::format("{}: \"{}\" is not a stream of the model's recipe (streams: {})", where,
                                      io::ShownText(stream), JoinedStreamNames(r)));
  }

  static std::string ShapeText(const py::array& a) {
    std::string s = "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s += fmt::format("{}{}", i == 0 ? "" : ", ", a.shape(i));
    return s + (a.ndim() == 1 ? ",)" : ")");
  }

  /// One sample's channel values: a sequence in the recipe's channel order, or a mapping channel ->
  /// value with every channel of the stream.
  std::span<const double> Values(std::size_t s, const py::object& values) {
    const auto& spec = model_->recipe().streams[s];
    const std::size_t width = spec.channels.size();
    values_.assign(width, 0.0);
    if (py::isinstance<py::dict>(values)) {
      const auto d = values.cast<py::dict>();
      for (std::size_t c = 0; c < width; ++c) {
        const py::str key(spec.channels[c]);
        if (!d.contains(key)) {
          throw py::value_error(fmt::format("push: stream {}: channel {} is missing (channels: {})", spec.name,
                                            spec.channels[c], fmt::join(spec.channels, ", ")));
        }
        values_[c] = py::float_(d[key]).cast<double>();
      }
      if (d.size() != width) {
        for (const auto& [k, v] : d) {
          bool known = false;
          for (const auto& ch : spec.channels)
            known = known || (py::isinstance<py::str>(k) && k.cast<std::string>() == ch);
          if (!known) {
            throw py::value_error(fmt::format("push: stream {} has no channel {} (channels: {})", spec.name,
                                              py::repr(k).cast<std::string>(), fmt::join(spec.channels, ", ")));
          }
        }
      }
      return values_;
    }
    const auto a = DoubleArray::ensure(values);
    if (!a) {
      throw py::type_error(fmt::format(
          "push: values of stream {}: expected {} numbers ({}) or a mapping channel -> number, got {}", spec.name,
          width, fmt::join(spec.channels, ", "), py::repr(values).cast<std::string>().substr(0, 80)));
    }
    if (a.ndim() != 1 || static_cast<std::size_t>(a.shape(0)) != width) {
      throw py::value_error(fmt::format("push: stream {} has {} channels ({}), got values of shape {}", spec.name,
                                        width, fmt::join(spec.channels, ", "), ShapeText(a)));
    }
    std::copy(a.data(), a.data() + width, values_.begin());
    return values_;
  }

  /// The records made since the last call, as the dicts of the JSON lines `underfoot stream` prints.
  py::list Records() {
    py::list out;
    for (const auto& r : records_) out.append(JsonLoads(pipelines::FormatRecipeRecord(*model_, r)));
    records_.clear();
    return out;
  }

  std::shared_ptr<const RecipeModel> model_;
  std::unique_ptr<RecipeLiveRecognizer> recognizer_;
  std::vector<LiveRecord> records_;
  std::vector<double> values_;
  std::optional<RecipeLiveRecognizer::Verdict> last_verdict_;
};

}  // namespace

void RegisterRecipeModels(py::module_& m) {
  py::class_<PyRecipeModel>(
      m, "RecipeModel",
      "A recipe model (docs/recipes.md, 'From a recipe to the robot'): classifiers trained on every window of a "
      "recipe's dataset, kept with the recipe in one checksummed model file of kind 'recipe_model', the file "
      "`underfoot train --recipe` writes and `underfoot predict` / `underfoot stream` read. Made by "
      "RecipeModel.train or underfoot.load / RecipeModel.load; picklable.")
      .def_static(
          "train", &PyRecipeModel::Train, py::arg("recipe"), py::arg("data"), py::arg("model") = py::none(),
          py::arg("view") = py::none(), py::arg("quick") = false, py::arg("threads") = 2,
          py::arg("progress") = py::none(),
          "Train on every window of the recipe's dataset, as `underfoot train --recipe recipe --data data` does (the "
          "same "
          "model): recipe is the path of the TOML file, data the dataset folder; model replaces the recipe's model "
          "type "
          "(--model, default parameters), view is 'full', 'required' or 'both' (--view; None: both when the recipe has "
          "an "
          "optional stream and missing_streams = 'fallback', else full), quick caps the trees at 20 (--quick), threads "
          "(--threads) read, featurise and train; progress(stage, done, total) is called with the GIL held. Raises "
          "underfoot.RecipeError, underfoot.recipes.DataError or ValueError naming the problem.")
      .def_static("load", &PyRecipeModel::Load, py::arg("path"),
                  "Read a 'recipe_model' file (train's or the CLI's); raises underfoot.ModelFileError naming the file "
                  "and problem.")
      .def("save", &PyRecipeModel::Save, py::arg("path"),
           "Write the model file (kind 'recipe_model', read by `underfoot predict` and `underfoot stream`), after the "
           "loader's "
           "checks; refuses (underfoot.OutputFileError) to replace the recipe or a run file it was trained on.")
      .def("predict_run", &PyRecipeModel::PredictRun, py::arg("recording"), py::arg("run") = py::none(),
           "Classify a recording as `underfoot predict -m M -i ... --json F` does: recording is a run folder (with "
           "run='ID' "
           "when it holds several runs, --run) or a mapping {stream name: file} (-i stream=file; None for a missing "
           "optional "
           "stream). Returns the dict of the CLI's JSON file, number for number: type, recipe, run, streams, "
           "measured_rate_hz, clock, windows_classified, windows_skipped_invalid, view_windows, labelled_windows, "
           "accuracy, "
           "smoothed_accuracy and windows (per window: window, start_s, end_s, view, label, probabilities, "
           "smoothed_label, "
           "smoothed, truth).")
      .def("prediction_csv", &PyRecipeModel::PredictionCsv, py::arg("recording"), py::arg("run") = py::none(),
           "The same prediction as the text of the CLI's --csv file.")
      .def(
          "stream",
          [](const PyRecipeModel& self, double timeout, double jump) {
            return std::make_unique<PyRecipeStream>(self, timeout, jump);
          },
          py::arg("optional_timeout_s") = 0.0, py::arg("clock_jump_s") = 0.0,
          "A new live recognizer over this model (underfoot.RecipeStream(model, ...)).")
      .def_property_readonly(
          "classes", [](const PyRecipeModel& s) { return s.get().classes(); },
          "The recipe's class names, class 0 first.")
      .def_property_readonly(
          "feature_names", [](const PyRecipeModel& s) { return s.get().plan().names(); },
          "Every feature of the recipe's plan (the full view's, in order); views[v]['feature_names'] are a view's.")
      .def_property_readonly(
          "views", &PyRecipeModel::Views,
          "The model's views, 'full' first, then 'required': per view its streams, feature_names, classifier kind, "
          "priors, feature_min / feature_max over the training windows, training_windows and training_runs.")
      .def_property_readonly(
          "recipe_text", [](const PyRecipeModel& s) { return s.get().recipe_text(); },
          "The recipe file's text, as trained.")
      .def_property_readonly(
          "recipe", [](const PyRecipeModel& s) { return RecipeSummary(s.get().recipe()); },
          "The recipe's summary (the dict of underfoot.recipes.load_recipe).")
      .def_property_readonly(
          "name", [](const PyRecipeModel& s) { return s.get().recipe().name; }, "The recipe's name.")
      .def_property_readonly(
          "streams", &PyRecipeModel::Streams,
          "Per recipe stream: name, channels (the order push takes), required, rate_hz (the rate the model checks "
          "its samples against: the recipe's or the training median).")
      .def_property_readonly("model_description", [](const PyRecipeModel& s) { return s.get().model_description; })
      .def_property_readonly(
          "runs", [](const PyRecipeModel& s) { return s.get().runs; }, "Runs it was trained on.")
      .def_property_readonly(
          "recipe_file", [](const PyRecipeModel& s) { return s.get().recipe_file; },
          "The recipe file it was trained from.")
      .def_property_readonly(
          "data_dir", [](const PyRecipeModel& s) { return s.get().data_dir; }, "The data folder it was trained on.")
      .def("__repr__", &PyRecipeModel::Repr)
      .def(py::pickle([](const PyRecipeModel& s) { return s.Pickled(); },
                      [](const std::string& t) { return PyRecipeModel::Unpickled(t); }));

  py::class_<PyRecipeStream>(
      m, "RecipeStream",
      "The live recognizer of a recipe model (pipelines::RecipeLiveRecognizer): samples of the recipe's streams, "
      "each at its own rate and in any interleaving, put on the recipe's clock, windowed, classified and "
      "smoothed as `underfoot stream -m M --input STREAM=...` does. push, push_many, end_stream and finish "
      "return the records they complete, each the dict of the JSON line the CLI prints (a window: window, "
      "time_s, start_s, view, label, probabilities, smoothed_label, smoothed, latency_us; or an event: "
      "stream_silent, stream_back, clock_reset), numbers exactly the CLI's. A sample with NaN or Inf, a time "
      "that repeats or goes back, or one after end_stream is dropped and counted (counters, last_verdict), "
      "as in the CLI. Use one object from one thread at a time.")
      .def(
          py::init<const PyRecipeModel&, double, double>(), py::arg("model"), py::arg("optional_timeout_s") = 0.0,
          py::arg("clock_jump_s") = 0.0,
          "optional_timeout_s: an optional stream this much older than the required streams is silent (the CLI's "
          "--optional-timeout; 0 = max(1 s, 3 sample periods)); clock_jump_s: a time jump beyond it restarts the clock "
          "(--clock-jump; 0 = max(10 s, 10 window lengths)).")
      .def("push", &PyRecipeStream::Push, py::arg("stream"), py::arg("time"), py::arg("values"),
           "One sample of stream `stream` (a name of model.streams): time in seconds, values its channels in the "
           "recipe's "
           "order (a sequence) or a mapping channel -> value. Returns the list of records it completed (often empty). "
           "Raises "
           "ValueError for an unknown stream or the wrong number of values.")
      .def("push_many", &PyRecipeStream::PushMany, py::arg("stream"), py::arg("times"), py::arg("values"),
           "Samples of one stream: times (n) and values (n x channels), as n push calls; returns every record they "
           "completed.")
      .def("end_stream", &PyRecipeStream::EndStream, py::arg("stream"),
           "The stream has no more samples (its input ended; an optional stream that never comes): windows stop "
           "waiting for "
           "it. Returns the records this completes.")
      .def("finish", &PyRecipeStream::Finish,
           "Every input ended: completes what can be completed and returns those records.")
      .def_property_readonly(
          "counters", &PyRecipeStream::Counters,
          "What the recognizer did (the recognizer part of the CLI's health report): clock_samples, windows, "
          "skipped_invalid, clock_resets, view_windows and per stream samples (accepted), dropped, non_finite, "
          "not_increasing, duplicate, overflow_dropped, after_end, silences, started, ended, silent, first_s, "
          "last_s, optional_timeout_s.")
      .def_property_readonly(
          "last_verdict", &PyRecipeStream::LastVerdict,
          "What became of the last pushed sample: 'accepted', 'non_finite', 'not_increasing', 'duplicate' or "
          "'after_end' (None before the first push).")
      .def_property_readonly("clock_jump_s", &PyRecipeStream::ClockJump, "The clock-jump limit in use (seconds).")
      .def_property_readonly("model", &PyRecipeStream::Model, "The RecipeModel it runs.");
}

}  // namespace underfoot::python
