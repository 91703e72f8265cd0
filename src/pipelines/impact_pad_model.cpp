// The impact pad's model file, training, simulated sessions and live recognizer
// (src/pipelines/include/underfoot/pipelines/impact_pad_model.hpp, docs/formats.md).
#include "underfoot/pipelines/impact_pad_model.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <set>
#include <stdexcept>

#include "underfoot/eval/parallel.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/model_names.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::pipelines {
namespace {

using nlohmann::json;

// Every field of the feature config is stored in the model file: a new field must be added to
// FeaturesToJson / FeaturesFromJson (and to docs/formats.md), or a model would silently run with
// its default.
static_assert(sizeof(features::ImpactPadFeatureConfig) == 21 * sizeof(double),
              "ImpactPadFeatureConfig changed: store the new field in the impact_pad model file");

[[noreturn]] void Bad(const std::string& name, const std::string& field, const std::string& what) {
  throw io::ModelFileError(fmt::format("{}: field '{}': {}", name, field, what));
}

const json& Member(const json& j, const char* key, const std::string& name, const std::string& path) {
  const std::string field = path.empty() ? key : path + "." + key;
  if (!j.is_object() || !j.contains(key)) Bad(name, field, "missing");
  return j.at(key);
}

double GetDouble(const json& j, const char* key, const std::string& name, const std::string& path) {
  const json& v = Member(j, key, name, path);
  if (!v.is_number()) Bad(name, path + "." + key, fmt::format("expected a number, found {}", v.dump()));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Bad(name, path + "." + key, "must be finite");
  return x;
}

std::uint64_t GetUnsigned(const json& j, const char* key, const std::string& name, const std::string& path) {
  const json& v = Member(j, key, name, path);
  if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<std::int64_t>() < 0))
    Bad(name, path + "." + key, fmt::format("expected an integer >= 0, found {}", v.dump()));
  return v.get<std::uint64_t>();
}

int GetInt(const json& j, const char* key, const std::string& name, const std::string& path) {
  const json& v = Member(j, key, name, path);
  if (!v.is_number_integer()) Bad(name, path + "." + key, fmt::format("expected an integer, found {}", v.dump()));
  const auto x = v.get<std::int64_t>();
  if (x < -1000000000 || x > 1000000000) Bad(name, path + "." + key, fmt::format("{} is out of range", x));
  return static_cast<int>(x);
}

json FeaturesToJson(const features::ImpactPadFeatureConfig& c) {
  return {{"slow_rate_hz", c.slow_rate_hz},
          {"fast_rate_hz", c.fast_rate_hz},
          {"margin_s", c.margin_s},
          {"on_score", c.on_score},
          {"off_score", c.off_score},
          {"off_frames", c.off_frames},
          {"min_contact_s", c.min_contact_s},
          {"max_contact_s", c.max_contact_s},
          {"rest_frames", c.rest_frames},
          {"rest_alpha", c.rest_alpha},
          {"tactile_noise_floor_kpa", c.tactile_noise_floor_kpa},
          {"accel_noise_floor_g", c.accel_noise_floor_g},
          {"acoustic_noise_floor", c.acoustic_noise_floor},
          {"capacitive_noise_floor", c.capacitive_noise_floor},
          {"acoustic_highpass_hz", c.acoustic_highpass_hz},
          {"nfft", c.nfft},
          {"acoustic_first_band_hz", c.acoustic_first_band_hz},
          {"band_width_hz", c.band_width_hz},
          {"band_hop_hz", c.band_hop_hz},
          {"band_floor", c.band_floor},
          {"rise_fraction", c.rise_fraction}};
}

features::ImpactPadFeatureConfig FeaturesFromJson(const json& j, const std::string& name) {
  const std::string p = "features";
  if (!j.is_object()) Bad(name, p, "expected an object");
  features::ImpactPadFeatureConfig c;
  c.slow_rate_hz = GetDouble(j, "slow_rate_hz", name, p);
  c.fast_rate_hz = GetDouble(j, "fast_rate_hz", name, p);
  c.margin_s = GetDouble(j, "margin_s", name, p);
  c.on_score = GetDouble(j, "on_score", name, p);
  c.off_score = GetDouble(j, "off_score", name, p);
  c.off_frames = GetInt(j, "off_frames", name, p);
  c.min_contact_s = GetDouble(j, "min_contact_s", name, p);
  c.max_contact_s = GetDouble(j, "max_contact_s", name, p);
  c.rest_frames = GetInt(j, "rest_frames", name, p);
  c.rest_alpha = GetDouble(j, "rest_alpha", name, p);
  c.tactile_noise_floor_kpa = GetDouble(j, "tactile_noise_floor_kpa", name, p);
  c.accel_noise_floor_g = GetDouble(j, "accel_noise_floor_g", name, p);
  c.acoustic_noise_floor = GetDouble(j, "acoustic_noise_floor", name, p);
  c.capacitive_noise_floor = GetDouble(j, "capacitive_noise_floor", name, p);
  c.acoustic_highpass_hz = GetDouble(j, "acoustic_highpass_hz", name, p);
  c.nfft = GetUnsigned(j, "nfft", name, p);
  c.acoustic_first_band_hz = GetDouble(j, "acoustic_first_band_hz", name, p);
  c.band_width_hz = GetDouble(j, "band_width_hz", name, p);
  c.band_hop_hz = GetDouble(j, "band_hop_hz", name, p);
  c.band_floor = GetDouble(j, "band_floor", name, p);
  c.rise_fraction = GetDouble(j, "rise_fraction", name, p);
  try {
    features::ValidateImpactPadFeatureConfig(c);
  } catch (const std::invalid_argument& e) {
    Bad(name, p, e.what());
  }
  return c;
}

models::MemoryFunction<models::kMaxClasses> MakeMemory(std::size_t classes, const models::MemoryFunctionConfig& c) {
  auto m = models::MemoryFunction<models::kMaxClasses>::Make(classes, c);
  if (!m) throw std::invalid_argument(std::string("impact-pad model: memory: ") + m.error().message);
  return std::move(m).value();
}

double ElapsedUs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

std::int32_t Argmax(std::span<const double> p) {
  return static_cast<std::int32_t>(std::max_element(p.begin(), p.end()) - p.begin());
}

}  // namespace

// ---- Training and the model file

ImpactPadModel TrainImpactPadModel(const ImpactPadDataset& data, const features::ImpactPadFeatureConfig& features,
                                   const ImpactPadTrainOptions& options) {
  features::ValidateImpactPadFeatureConfig(features);
  if (data.rows() == 0) throw std::invalid_argument("impact-pad training: the dataset has no impacts");
  if (data.classes.size() < 2 || data.classes.size() > models::kMaxClasses)
    throw std::invalid_argument(
        fmt::format("impact-pad training: {} classes, expected 2..{}", data.classes.size(), models::kMaxClasses));
  MakeMemory(data.classes.size(), options.memory);  // validates
  for (std::size_t i = 0; i < data.classes.size(); ++i)
    CheckModelName(data.classes[i], "terrain name", fmt::format("impact-pad training: class {}", i));
  auto classifier = models::train::MakeClassifier(options.model);
  if (options.progress) {
    classifier->SetFitProgress(
        [&](std::size_t done, std::size_t total) { options.progress("fit the classifier", done, total); });
  }
  classifier->Fit(data.X, data.rows(), features::kImpactPadFeatureCount, data.y, data.classes.size());
  ImpactPadModel m;
  if (options.unknown_enabled && data.points.size() != data.rows()) {
    m.unknown_note = "the impacts' runs are not known (a feature matrix without them): nothing to calibrate on";
  } else if (options.unknown_enabled) {
    // Every impact's run (its group) keeps calibration windows away from the fold models that saw their run.
    std::vector<std::uint32_t> groups(data.rows());
    for (std::size_t i = 0; i < data.rows(); ++i) groups[i] = static_cast<std::uint32_t>(data.points[i].group);
    try {
      m.unknown =
          FitUnknownDetector(options.model, options.unknown, data.X, data.rows(), features::kImpactPadFeatureCount,
                             data.y, data.classes.size(), groups, options.unknown_folds, options.unknown_seed,
                             [&](std::size_t done, std::size_t total) {
                               if (options.progress) options.progress("calibrate the unknown score", done, total);
                             });
    } catch (const std::exception& e) {
      m.unknown_note = e.what();  // too few runs to calibrate on: a model without the score, said so
    }
  } else {
    m.unknown_note = "turned off (unknown_enabled = false)";
  }
  m.classes = data.classes;
  m.features = features;
  m.memory = options.memory;
  m.classifier = std::move(classifier);
  m.training_rows = data.rows();
  m.trained_classes = m.classes.size();
  ValidateImpactPadModel(m, "impact-pad training");
  return m;
}

json ImpactPadModelToJson(const ImpactPadModel& m) {
  if (!m.classifier || m.classifier->Dim() == 0)
    throw std::logic_error("impact-pad model: the classifier is not fitted");
  json names = json::array();
  for (const auto& n : features::ImpactPadFeatureNames()) names.push_back(n);
  return {
      {"setup", "impact_pad"},
      {"classes", m.classes},
      {"features", FeaturesToJson(m.features)},
      {"feature_names", std::move(names)},
      {"memory", {{"form", std::string(models::MemoryFormName(m.memory.form))}, {"a", m.memory.a}, {"b", m.memory.b}}},
      {"classifier", m.classifier->ToJson()},
      {"training",
       {{"rows", m.training_rows}, {"source", ValidUtf8Text(m.training_source)}, {"classes", m.trained_classes}}},
      {m.unknown ? "unknown" : "unknown_note", m.unknown ? m.unknown->ToJson() : json(m.unknown_note)}};
}

ImpactPadModel ImpactPadModelFromJson(const json& j, const std::string& name) {
  ImpactPadModel m;
  if (!j.is_object()) Bad(name, "(payload)", "expected a JSON object");
  const json& setup = Member(j, "setup", name, "");
  if (!setup.is_string() || setup.get<std::string>() != "impact_pad")
    Bad(name, "setup", fmt::format("expected \"impact_pad\", found {}", setup.dump()));

  const json& classes = Member(j, "classes", name, "");
  if (!classes.is_array()) Bad(name, "classes", "expected an array of terrain names");
  if (classes.size() < 2 || classes.size() > models::kMaxClasses)
    Bad(name, "classes", fmt::format("has {} names, expected 2..{}", classes.size(), models::kMaxClasses));
  for (std::size_t i = 0; i < classes.size(); ++i) {
    if (!classes[i].is_string()) Bad(name, fmt::format("classes[{}]", i), "expected a terrain name");
    m.classes.push_back(classes[i].get<std::string>());
  }

  m.features = FeaturesFromJson(Member(j, "features", name, ""), name);

  // The model's columns must be the features this build computes, in the same order.
  const json& names = Member(j, "feature_names", name, "");
  if (!names.is_array() || names.size() != features::kImpactPadFeatureCount)
    Bad(name, "feature_names",
        fmt::format("expected {} names, found {}", features::kImpactPadFeatureCount,
                    names.is_array() ? names.size() : 0));
  for (std::size_t k = 0; k < names.size(); ++k) {
    const auto& expected = features::ImpactPadFeatureNames()[k];
    if (!names[k].is_string() || names[k].get<std::string>() != expected)
      Bad(name, fmt::format("feature_names[{}]", k),
          fmt::format("the model was trained on {}, this build computes \"{}\" there", names[k].dump(), expected));
  }

  const json& mem = Member(j, "memory", name, "");
  const json& form = Member(mem, "form", name, "memory");
  const std::string form_name = form.is_string() ? form.get<std::string>() : form.dump();
  if (form_name == "linear")
    m.memory.form = models::MemoryForm::kLinear;
  else if (form_name == "polynomial")
    m.memory.form = models::MemoryForm::kPolynomial;
  else if (form_name == "exponential")
    m.memory.form = models::MemoryForm::kExponential;
  else
    Bad(name, "memory.form", fmt::format("expected linear, polynomial or exponential, found '{}'", form_name));
  m.memory.a = GetDouble(mem, "a", name, "memory");
  m.memory.b = GetDouble(mem, "b", name, "memory");
  if (auto probe = models::MemoryFunction<models::kMaxClasses>::Make(m.classes.size(), m.memory); !probe)
    Bad(name, "memory", probe.error().message);

  m.classifier =
      io::ClassifierFromPayload(Member(j, "classifier", name, ""), fmt::format("{}: field 'classifier'", name));

  if (j.contains("training") && j["training"].is_object()) {
    const json& t = j["training"];
    if (t.contains("rows") && t["rows"].is_number_unsigned()) m.training_rows = t["rows"].get<std::size_t>();
    if (t.contains("source") && t["source"].is_string()) m.training_source = t["source"].get<std::string>();
    if (t.contains("classes")) m.trained_classes = GetUnsigned(t, "classes", name, "training");
  }
  // A file written before terrains could be learned: every terrain was trained.
  if (!(j.contains("training") && j["training"].is_object() && j["training"].contains("classes")))
    m.trained_classes = m.classes.size();
  ValidateImpactPadModel(m, name);
  if (m.trained_classes < 2 || m.trained_classes > m.classes.size()) {
    Bad(name, "training.classes",
        fmt::format("{} trained terrains, expected 2..{} (the terrains in 'classes')", m.trained_classes,
                    m.classes.size()));
  }
  // After the classes and the classifier are known good: the score's shape is checked against them.
  if (j.contains("unknown")) {
    try {
      m.unknown = models::train::UnknownDetector::FromJson(j.at("unknown"), features::kImpactPadFeatureCount,
                                                           m.classes.size(), "unknown");
    } catch (const std::invalid_argument& e) {
      Bad(name, "unknown", e.what());
    }
    if (!m.unknown->calibrated()) Bad(name, "unknown", "not calibrated");
  } else {
    m.unknown_note = j.contains("unknown_note") && j["unknown_note"].is_string()
                         ? j["unknown_note"].get<std::string>()
                         : std::string("the model file was written before the unknown score existed");
  }
  return m;
}

void ValidateImpactPadModel(const ImpactPadModel& m, const std::string& name) {
  const std::size_t nc = m.classes.size();
  if (nc < 2 || nc > models::kMaxClasses)
    Bad(name, "classes", fmt::format("has {} names, expected 2..{}", nc, models::kMaxClasses));
  std::set<std::string> seen;
  for (std::size_t i = 0; i < nc; ++i) {
    const std::string field = fmt::format("classes[{}]", i);
    CheckModelName(m.classes[i], "terrain name", fmt::format("{}: field '{}'", name, field));
    if (!seen.insert(m.classes[i]).second)
      Bad(name, field, fmt::format("the terrain '{}' appears twice", m.classes[i]));
  }
  try {
    features::ValidateImpactPadFeatureConfig(m.features);
  } catch (const std::invalid_argument& e) {
    Bad(name, "features", e.what());
  }
  if (auto probe = models::MemoryFunction<models::kMaxClasses>::Make(nc, m.memory); !probe)
    Bad(name, "memory", probe.error().message);
  if (!m.classifier || m.classifier->Dim() == 0) Bad(name, "classifier", "missing (the model is not fitted)");
  if (m.classifier->Dim() != features::kImpactPadFeatureCount)
    Bad(name, "classifier",
        fmt::format("has dim {}, expected the {} impact features", m.classifier->Dim(),
                    features::kImpactPadFeatureCount));
  if (m.classifier->NumClasses() != nc)
    Bad(name, "classifier", fmt::format("has {} classes, 'classes' names {}", m.classifier->NumClasses(), nc));
}

std::string LearnImpactPadClass(ImpactPadModel& m, const std::string& name, std::span<const double> rows, std::size_t n,
                                std::uint64_t seed) {
  CheckClassName(name, m.classes);
  if (m.classes.size() + 1 > models::kMaxClasses)
    throw std::invalid_argument(
        fmt::format("learn: the model has {} terrains, the most an impact-pad model takes", m.classes.size()));
  if (!m.unknown)
    throw std::invalid_argument(fmt::format(
        "learn: the model has no reservoir of training impacts to learn from ({}); train it again", m.unknown_note));
  constexpr std::size_t D = features::kImpactPadFeatureCount;
  if (n == 0) throw std::invalid_argument(fmt::format("learn: no impact to learn {} from", name));
  if (rows.size() != n * D) throw std::invalid_argument("learn: the rows are not impacts of 81 features");
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (!std::isfinite(rows[i]))
      throw std::invalid_argument(fmt::format("learn: impact {} feature {} is not finite", i / D, i % D));
  }
  // Built aside and committed at the end: an exception leaves the model as it was.
  const std::size_t C = m.classes.size();
  models::train::UnknownDetector det = *m.unknown;
  det.AddClass(rows, n, seed + 104729 * (C + 1));
  auto c = io::ClassifierFromPayload(m.classifier->ToJson(), "learn");
  std::string how;
  if (c->AddClass(rows, n, m.training_rows)) {
    how = fmt::format("added incrementally ({})", c->Kind());
  } else {
    c = models::train::MakeClassifier(c->Spec());
    c->Fit(det.reference(), det.reference_rows(), det.dim(), det.reference_labels(), C + 1);
    how = fmt::format("refitted on the reservoir of {} impacts", det.reference_rows());
  }
  ImpactPadModel next = m;
  next.unknown = std::move(det);
  next.classifier = std::move(c);
  next.classes.push_back(name);
  next.training_rows += n;
  ValidateImpactPadModel(next, "learn");
  m = std::move(next);
  return how;
}

std::string ForgetImpactPadClass(ImpactPadModel& m, const std::string& name) {
  const auto it = std::find(m.classes.begin(), m.classes.end(), name);
  if (it == m.classes.end())
    throw std::invalid_argument(fmt::format("forget: the model has no terrain \"{}\" (terrains: {})",
                                            io::ShownText(name), fmt::join(m.classes, ", ")));
  const auto k = static_cast<std::size_t>(it - m.classes.begin());
  if (k < m.trained_classes)
    throw std::invalid_argument(fmt::format(
        "forget: {} is one of the terrains the model was trained on, not one learned in the field: retrain without it",
        name));
  if (!m.unknown) throw std::invalid_argument("forget: the model has no reservoir of training impacts");
  models::train::UnknownDetector det = *m.unknown;  // committed at the end, as in LearnImpactPadClass
  det.RemoveClass(k);
  auto c = io::ClassifierFromPayload(m.classifier->ToJson(), "forget");
  std::string how;
  if (c->RemoveClass(k, m.training_rows)) {
    how = fmt::format("removed incrementally ({})", c->Kind());
  } else {
    c = models::train::MakeClassifier(c->Spec());
    c->Fit(det.reference(), det.reference_rows(), det.dim(), det.reference_labels(), m.classes.size() - 1);
    how = fmt::format("refitted on the reservoir of {} impacts", det.reference_rows());
  }
  ImpactPadModel next = m;
  next.unknown = std::move(det);
  next.classifier = std::move(c);
  next.classes.erase(next.classes.begin() + static_cast<std::ptrdiff_t>(k));
  ValidateImpactPadModel(next, "forget");
  m = std::move(next);
  return how;
}

std::vector<double> ImpactPadRecordingFeatures(const ImpactPadModel& model, const std::filesystem::path& csv,
                                               std::optional<double> first_seconds, std::size_t& n) {
  std::ifstream in(csv, std::ios::binary);
  if (!in) throw std::invalid_argument(fmt::format("{}: cannot open the recording", csv.string()));
  ImpactPadRecognizer r(model);
  std::vector<double> rows;
  n = 0;
  std::optional<double> start_s;
  std::string line;
  while (std::getline(in, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto outcome = r.Step(line);
    if (outcome == ImpactPadLineOutcome::kBad)
      throw std::invalid_argument(fmt::format("{}:{} (learn refuses a recording with a bad line; stream skips them)",
                                              csv.string(), r.error().Describe()));
    if (!start_s && (outcome == ImpactPadLineOutcome::kFrame || outcome == ImpactPadLineOutcome::kImpact))
      start_s = r.first_frame_s();  // the recording's start, as `learn --seconds` counts for recipes
    if (outcome != ImpactPadLineOutcome::kImpact) continue;
    const auto& impact = r.recognition().data;
    // Those that end within the first seconds, as `!learn NAME SECONDS` before the first frame takes them.
    if (first_seconds && impact.offset_s > *start_s + *first_seconds) break;
    rows.insert(rows.end(), impact.features.begin(), impact.features.end());
    ++n;
  }
  return rows;
}

void SaveImpactPadModel(const std::filesystem::path& path, const ImpactPadModel& model) {
  const json payload = ImpactPadModelToJson(model);
  // What the loader would refuse is not written: the payload passes the loader itself (which ends
  // with ValidateImpactPadModel and checks the classifier as its own loader does).
  ImpactPadModelFromJson(payload, path.string());
  io::WriteModelFile(path, kImpactPadModelKind, payload);
}

ImpactPadModel LoadImpactPadModel(const std::filesystem::path& path) {
  return ImpactPadModelFromJson(io::ReadModelFile(path, kImpactPadModelKind), path.string());
}

// ---- Simulated sessions

ImpactPadSession SimulateImpactPadSession(const ImpactPadSessionPlan& plan, const ImpactPadProgress& progress) {
  if (plan.terrains.empty()) throw std::invalid_argument("impact-pad session: no terrains");
  for (const int t : plan.terrains) {
    if (t < 0 || t >= static_cast<int>(sim::kImpactPadTerrains.size()))
      throw std::invalid_argument(
          fmt::format("impact-pad session: terrain index {} is not in 0..{}", t, sim::kImpactPadTerrains.size() - 1));
  }
  if (!(plan.gap_s >= 0.0 && std::isfinite(plan.gap_s)))
    throw std::invalid_argument("impact-pad session: gap_s must be >= 0");
  const sim::ImpactPadSimulator simulator(plan.sim);
  std::vector<sim::ImpactPadRecording> runs(plan.terrains.size());
  eval::ParallelFor(
      runs.size(), plan.threads,
      [&](std::size_t r) { runs[r] = simulator.Run(plan.terrains[r], plan.trial, plan.set); },
      [&](std::size_t done, std::size_t total) {
        if (progress) progress("simulate the runs", done, total);
      });

  ImpactPadSession s;
  double offset = 0;
  for (std::size_t r = 0; r < runs.size(); ++r) {
    auto& run = runs[r];
    for (auto& f : run.slow) f.time_s += offset;
    for (auto& f : run.fast) f.time_s += offset;
    double first = std::numeric_limits<double>::infinity(), last = -first;
    if (!run.slow.empty())
      first = std::min(first, run.slow.front().time_s), last = std::max(last, run.slow.back().time_s);
    if (!run.fast.empty())
      first = std::min(first, run.fast.front().time_s), last = std::max(last, run.fast.back().time_s);
    s.run_spans.push_back({first, last});
    s.frames.slow.insert(s.frames.slow.end(), run.slow.begin(), run.slow.end());
    s.frames.fast.insert(s.frames.fast.end(), run.fast.begin(), run.fast.end());
    for (std::size_t i = 0; i < run.contacts.size(); ++i) {
      const auto& c = run.contacts[i];
      s.truth.push_back({r, run.terrain, run.trial, run.set, i, c.start_s + offset, c.end_s + offset, c.peak_force_n});
    }
    offset = last + plan.gap_s;
    run = {};  // free the run's frames
  }
  return s;
}

void WriteImpactPadTruthCsv(const std::filesystem::path& path, const ImpactPadSession& session) {
  std::string text = "run,terrain,trial,set,impact,start_s,end_s,peak_force_n\n";
  for (const auto& t : session.truth) {
    fmt::format_to(std::back_inserter(text), "{},{},{},{},{},{:.6f},{:.6f},{:.3f}\n", t.run,
                   sim::kImpactPadTerrains[static_cast<std::size_t>(t.terrain)], t.trial, t.set, t.impact, t.start_s,
                   t.end_s, t.peak_force_n);
  }
  io::WriteFileAtomically(path, text);  // a fresh temporary file, checked writes, fsync, rename
}

// ---- Live recognition

ImpactPadRecognizer::ImpactPadRecognizer(const ImpactPadModel& model, const ImpactPadStreamConfig& options)
    : model_(model),
      options_(options),
      stream_(model.features, options.history_s),
      memory_(MakeMemory(model.classes.size(), model.memory)),
      unknown_smoother_(model.unknown ? model.unknown->params().smoothing_windows : std::size_t{1}) {
  if (!model_.classifier || model_.classifier->Dim() != features::kImpactPadFeatureCount ||
      model_.classifier->NumClasses() != model_.classes.size())
    throw std::invalid_argument(
        "impact-pad recognizer: the model has no fitted classifier over the 81 features and its classes");
  if (!(options.max_gap_s > 0.0)) throw std::invalid_argument("impact-pad recognizer: max_gap_s must be > 0");
}

void ImpactPadRecognizer::ModelChanged(const ImpactPadModel& model) {
  if (FeaturesToJson(model.features) != FeaturesToJson(model_.features))
    throw std::invalid_argument("impact-pad recognizer: the new model computes other features");
  auto memory = MakeMemory(model.classes.size(), model.memory);
  model_ = model;
  memory_ = std::move(memory);
}

void ImpactPadRecognizer::CheckGap(double time_s) {
  if (session_open_ && time_s - last_time_s_ <= options_.max_gap_s) {
    last_time_s_ = time_s;
    return;
  }
  if (session_open_) {
    stream_.Finish();
    const auto& c = stream_.counters();
    closed_sessions_.slow_frames += c.slow_frames;
    closed_sessions_.fast_frames += c.fast_frames;
    closed_sessions_.contacts += c.contacts;
    closed_sessions_.impacts += c.impacts;
    closed_sessions_.too_short += c.too_short;
    closed_sessions_.too_long += c.too_long;
    closed_sessions_.truncated += c.truncated;
    stream_.Reset();
  }
  if (!session_open_ && counters_.sessions == 0) first_frame_s_ = time_s;
  session_open_ = true;
  ++counters_.sessions;
  unknown_smoother_.Reset();
  last_time_s_ = time_s;
}

ImpactPadLineOutcome ImpactPadRecognizer::Step(std::string_view line) {
  ++counters_.lines;
  const auto kind = parser_.Parse(line);
  const auto bad = [&](io::ImpactPadLineError e) {
    ++counters_.bad_lines;
    error_ = std::move(e);
    return ImpactPadLineOutcome::kBad;
  };
  switch (kind) {
    case io::ImpactPadLineKind::kComment:
      ++counters_.comment_lines;
      return ImpactPadLineOutcome::kComment;
    case io::ImpactPadLineKind::kBlank: {
      io::ImpactPadLineError e;
      e.line = parser_.line_number();
      e.column = 1;
      e.message = "empty line, expected a frame ('s,...' or 'f,...')";
      return bad(std::move(e));
    }
    case io::ImpactPadLineKind::kError:
      return bad(parser_.error());
    case io::ImpactPadLineKind::kFast: {
      const auto& f = parser_.fast();
      CheckGap(f.time_s);
      try {
        stream_.StepFast(f);
      } catch (const std::invalid_argument& e) {  // the parser's checks make this unreachable; never fatal
        return bad({io::ImpactPadLineProblem::kTimeNotIncreasing, parser_.line_number(), 1, 0, {}, e.what()});
      }
      ++counters_.fast_frames;
      return ImpactPadLineOutcome::kFrame;
    }
    case io::ImpactPadLineKind::kSlow:
      break;
  }
  const auto& f = parser_.slow();
  CheckGap(f.time_s);
  const auto t0 = std::chrono::steady_clock::now();
  std::optional<features::ImpactPadImpact> impact;
  try {
    impact = stream_.StepSlow(f);
  } catch (const std::invalid_argument& e) {
    return bad({io::ImpactPadLineProblem::kTimeNotIncreasing, parser_.line_number(), 1, 0, {}, e.what()});
  }
  ++counters_.slow_frames;
  if (!impact) return ImpactPadLineOutcome::kFrame;
  const std::size_t n = model_.classes.size();
  auto& r = recognition_;
  r.data = *impact;
  r.impact = ++counters_.impacts;
  r.line = parser_.line_number();
  r.session = counters_.sessions;
  r.probabilities.fill(0.0);
  r.memory_probabilities.fill(0.0);
  const std::span<double> p(r.probabilities.data(), n), s(r.memory_probabilities.data(), n);
  r.label = model_.classifier->PredictProba(impact->features, p);
  if (model_.unknown) {
    const double doubt = 1.0 - *std::max_element(p.begin(), p.end());
    const double score =
        unknown_smoother_.Step(model_.unknown->Combine(doubt, model_.unknown->Distance(impact->features, r.label)));
    r.p_value = model_.unknown->PValue(score);
    r.unknown = r.p_value < model_.unknown->params().alpha;
  }
  memory_.Step(p, s);
  r.memory_label = Argmax(s);
  r.latency_us = ElapsedUs(t0);
  return ImpactPadLineOutcome::kImpact;
}

void ImpactPadRecognizer::Finish() {
  if (session_open_) stream_.Finish();
}

ImpactPadLiveCounters ImpactPadRecognizer::counters() const {
  ImpactPadLiveCounters c = counters_;
  c.segmentation = closed_sessions_;
  if (session_open_) {
    const auto& s = stream_.counters();
    c.segmentation.slow_frames += s.slow_frames;
    c.segmentation.fast_frames += s.fast_frames;
    c.segmentation.contacts += s.contacts;
    c.segmentation.impacts += s.impacts;
    c.segmentation.too_short += s.too_short;
    c.segmentation.too_long += s.too_long;
    c.segmentation.truncated += s.truncated;
  }
  return c;
}

}  // namespace underfoot::pipelines
