#include "underfoot/pipelines/foot_force.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "underfoot/io/model_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/models/descriptor_fusion.hpp"
#include "underfoot/pipelines/model_names.hpp"

namespace underfoot::pipelines {
namespace {

using features::Descriptor;
using nlohmann::json;

constexpr const char* kModelKind = kFootForceModelKind;

FootForceExtractor MakeExtractor(const features::StrideFeatureConfig& config) {
  auto e = FootForceExtractor::Make(config);
  if (!e) throw std::invalid_argument(e.error().message);
  return std::move(e).value();
}

std::string SegmentationName(core::SegmentationMode m) {
  return m == core::SegmentationMode::kContactOnset ? "contact_onset" : "fixed_count";
}

[[noreturn]] void Bad(const std::string& name, const std::string& field, const std::string& what) {
  throw io::ModelFileError(fmt::format("{}: field '{}': {}", name, field, what));
}

template <class T>
T Get(const json& j, const char* key, const std::string& name, const std::string& path) {
  const std::string field = path.empty() ? key : path + "." + key;
  if (!j.is_object() || !j.contains(key)) Bad(name, field, "missing");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // get<T>() would cast a float (or an out-of-range integer) to T: undefined or wrapped.
    const json& v = j.at(key);
    const bool in_range = v.is_number_unsigned()  ? std::in_range<T>(v.get<std::uint64_t>())
                          : v.is_number_integer() ? std::in_range<T>(v.get<std::int64_t>())
                                                  : false;
    if (!in_range) {
      Bad(name, field,
          fmt::format("expected an integer in {}..{}, found {}", std::numeric_limits<T>::min(),
                      std::numeric_limits<T>::max(), v.dump()));
    }
  }
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    Bad(name, field, "has the wrong type");
  }
}

// The features' values per pattern, after the checks every model passes: ADC counts fit the
// recordings' 16-bit values, and the host extractor's capacities (N <= 512, strides <= 1024
// samples, d <= 64) bound every allocation the model causes (the microcontroller's extractor takes
// at least as much).
std::size_t CheckedFeatureDim(const features::StrideFeatureConfig& c, const std::string& name) {
  if (!(c.adc_max > 0.0 && c.adc_max <= 65535.0))
    Bad(name, "features.adc_max", fmt::format("{} is not in (0, 65535]", c.adc_max));
  auto probe = FootForceExtractor::Make(c);
  if (!probe)
    Bad(name, "features",
        fmt::format("{} (this build takes windows of 2..512 samples, 2..64 points and strides of up to "
                    "1024 samples)",
                    probe.error().message));
  return probe->dim();
}

}  // namespace

features::StrideFeatureConfig DefaultFootForceFeatures(std::size_t stride_samples) {
  features::StrideFeatureConfig c;
  c.window_length = stride_samples / 2;
  c.points = 20;
  c.segmenter.fixed_stride_samples = stride_samples;
  c.segmenter.min_stride_samples = stride_samples / 2;
  c.segmenter.max_stride_samples = 2 * stride_samples;
  return c;
}

features::StrideFeatureConfig FootForceFeatureConfig::Config() const {
  auto c = DefaultFootForceFeatures(stride_samples);
  if (window != 0) c.window_length = window;
  if (window > stride_samples)
    throw std::invalid_argument(fmt::format("--window {} exceeds the stride length M = {}", window, stride_samples));
  c.points = points;
  c.feet = feet == "left" ? features::FeetMode::kLeft
                          : (feet == "right" ? features::FeetMode::kRight : features::FeetMode::kBoth);
  c.segmenter.mode =
      segmentation == "onset" ? core::SegmentationMode::kContactOnset : core::SegmentationMode::kFixedCount;
  c.quantise_8bit = quantise_8bit;
  c.segmenter.warmup_strides = warmup_strides;
  return c;
}

std::vector<std::pair<std::string, std::string>> FootForceFeatureConfig::Settings(
    const features::StrideFeatureConfig& c) const {
  return {{"stride M", fmt::format("{} samples", stride_samples)},
          {"window N", fmt::format("{} samples", c.window_length)},
          {"points d", fmt::format("{}", c.points)},
          {"feet", feet},
          {"segmentation", segmentation},
          {"8-bit", quantise_8bit ? "yes" : "no"}};
}

io::FootForceRecording SimulateFootForceRecording(const SimulatedWalkPlan& plan, const eval::ProgressFn& progress) {
  io::FootForceRecording rec;
  const std::size_t total = 2 * sim::kFootForceSurfaces.size();
  std::size_t done = 0;
  for (std::size_t s = 0; s < sim::kFootForceSurfaces.size(); ++s) {
    rec.classes.emplace_back(sim::kFootForceSurfaces[s]);
    for (int trial = 0; trial < 2; ++trial) {
      const auto walk = sim::SimulateFootForceWalk(plan.sim, static_cast<int>(s), trial,
                                                   trial == 0 ? plan.train_strides : plan.test_strides);
      io::FootForceTrial t;
      t.label = rec.classes.back();
      t.trial = trial;
      t.rows.reserve(walk.samples.size());
      for (const auto& x : walk.samples) t.rows.push_back({x.time_s, x.left, x.right});
      rec.trials.push_back(std::move(t));
      if (progress) progress("simulate", ++done, total);
    }
  }
  return rec;
}

eval::FootForceStrides ExtractFootForceStrides(const io::FootForceRecording& recording,
                                               const features::StrideFeatureConfig& config,
                                               const eval::ProgressFn& progress) {
  FootForceExtractor extractor = MakeExtractor(config);
  eval::FootForceStrides out;
  out.classes = recording.classes;
  out.dim = extractor.dim();
  out.points = config.points;
  std::size_t done = 0;
  for (const auto& trial : recording.trials) {
    std::int32_t label = -1;
    for (std::size_t c = 0; c < recording.classes.size(); ++c) {
      if (recording.classes[c] == trial.label) label = static_cast<std::int32_t>(c);
    }
    if (label < 0) throw std::invalid_argument("recording: trial label '" + trial.label + "' is not among its classes");
    extractor.Reset();
    for (const auto& row : trial.rows) {
      if (extractor.Step(row.left, row.right) != core::StrideEvent::kStrideAccepted) continue;
      out.labels.push_back(label);
      out.trials.push_back(trial.trial);
      out.stride_lengths.push_back(extractor.last_stride_length());
      for (std::size_t d = 0; d < features::kNumDescriptors; ++d) {
        const auto f = extractor.Features(static_cast<Descriptor>(d));
        out.features[d].insert(out.features[d].end(), f.begin(), f.end());
      }
    }
    if (progress) progress("features", ++done, recording.trials.size());
  }
  return out;
}

std::size_t FootForceModel::dim() const { return references.empty() ? 0 : references.front().dim(); }

FootForceModel TrainFootForceModel(const eval::FootForceStrides& strides, const features::StrideFeatureConfig& config,
                                   const std::vector<Descriptor>& descriptors, std::size_t max_per_class) {
  if (descriptors.empty()) throw std::invalid_argument("train: no descriptors chosen");
  // The model's rule (ValidateFootForceModel): a recogniser chooses among 2..32 surfaces. Refused
  // here, in the recording's terms, before anything is trained or written.
  if (strides.classes.size() < 2) {
    std::string names;
    for (const auto& c : strides.classes) names += (names.empty() ? "'" : ", '") + c + "'";
    throw std::invalid_argument(
        fmt::format("train: a foot-force model needs at least 2 surfaces, the recording has {}{}{}",
                    strides.classes.size(), names.empty() ? "" : ": ", names));
  }
  if (strides.classes.size() > models::kMaxClasses) {
    throw std::invalid_argument(fmt::format("train: a foot-force model takes at most {} surfaces, the recording has {}",
                                            models::kMaxClasses, strides.classes.size()));
  }
  FootForceModel m;
  m.classes = strides.classes;
  m.features = config;
  m.descriptors = descriptors;
  // Training rows: each surface's first trial (later trials are kept for testing).
  std::vector<int> first_trial(strides.classes.size(), -1);
  std::vector<std::size_t> taken(strides.classes.size(), 0);
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < strides.rows(); ++r) {
    const auto c = static_cast<std::size_t>(strides.labels[r]);
    if (first_trial[c] < 0) first_trial[c] = strides.trials[r];
    if (strides.trials[r] != first_trial[c]) continue;
    if (max_per_class != 0 && taken[c] >= max_per_class) continue;
    ++taken[c];
    rows.push_back(r);
  }
  for (const Descriptor d : descriptors) {
    models::train::LabelledSet set(strides.dim, strides.classes.size());
    for (const auto r : rows) set.Add({strides.Row(d, r), strides.dim}, strides.labels[r]);
    m.references.push_back(models::train::ReferencePatterns(set, strides.classes));
  }
  m.training_strides = rows.size();
  ValidateFootForceModel(m, "train");
  return m;
}

void ValidateFootForceModel(const FootForceModel& m, const std::string& name) {
  const std::size_t nc = m.classes.size();
  if (nc < 2 || nc > models::kMaxClasses) {
    Bad(name, "classes", fmt::format("has {} surfaces, a foot-force model needs 2..{}", nc, models::kMaxClasses));
  }
  std::set<std::string> seen;
  for (std::size_t k = 0; k < nc; ++k) {
    const std::string field = fmt::format("classes[{}]", k);
    CheckModelName(m.classes[k], "surface name", fmt::format("{}: field '{}'", name, field));
    if (!seen.insert(m.classes[k]).second)
      Bad(name, field, fmt::format("the surface '{}' appears twice", m.classes[k]));
  }
  const std::size_t dim = CheckedFeatureDim(m.features, name);
  if (m.descriptors.empty()) Bad(name, "recognizer.descriptors", "is empty");
  if (m.descriptors.size() != m.references.size()) {
    Bad(name, "references",
        fmt::format("holds {} descriptors, 'recognizer.descriptors' names {}", m.references.size(),
                    m.descriptors.size()));
  }
  std::set<Descriptor> descs;
  for (std::size_t i = 0; i < m.descriptors.size(); ++i) {
    const std::string dn(features::DescriptorName(m.descriptors[i]));
    if (!descs.insert(m.descriptors[i]).second)
      Bad(name, "recognizer.descriptors", fmt::format("the descriptor '{}' appears twice", dn));
    const auto& set = m.references[i];
    if (set.rows() != nc || set.num_classes() != nc) {
      Bad(name, "references." + dn, fmt::format("has {} rows, expected one per surface ({})", set.rows(), nc));
    }
    if (set.dim() != dim)
      Bad(name, "references." + dn, fmt::format("has {} values per row, the features give {}", set.dim(), dim));
    for (std::size_t k = 0; k < set.rows(); ++k) {
      if (set.Label(static_cast<std::size_t>(k)) != static_cast<std::int32_t>(k)) {
        Bad(name, fmt::format("references.{}[{}]", dn, k), "is not the pattern of surface " + std::to_string(k));
      }
      for (const double v : set.Row(k)) {
        // Finite, and a float on the microcontroller.
        if (!std::isfinite(v) || std::abs(v) > static_cast<double>(std::numeric_limits<float>::max())) {
          Bad(name, fmt::format("references.{}[{}]", dn, k), fmt::format("holds {}, not a finite 32-bit float", v));
        }
      }
    }
  }
}

json FootForceModelToJson(const FootForceModel& m) {
  const auto& f = m.features;
  const auto& s = f.segmenter;
  json refs = json::object();
  for (std::size_t i = 0; i < m.descriptors.size(); ++i) {
    json rows = json::array();
    for (std::size_t c = 0; c < m.references[i].rows(); ++c) {
      const auto r = m.references[i].Row(c);
      rows.push_back(std::vector<double>(r.begin(), r.end()));
    }
    refs[std::string(features::DescriptorName(m.descriptors[i]))] = rows;
  }
  json descs = json::array();
  for (const auto d : m.descriptors) descs.push_back(std::string(features::DescriptorName(d)));
  return {{"setup", "foot_force"},
          {"classes", m.classes},
          {"features",
           {{"window_length", f.window_length},
            {"points", f.points},
            {"feet", std::string(features::FeetModeName(f.feet))},
            {"quantise_8bit", f.quantise_8bit},
            {"adc_max", f.adc_max},
            {"segmenter",
             {{"mode", SegmentationName(s.mode)},
              {"on_threshold", s.on_threshold},
              {"off_threshold", s.off_threshold},
              {"min_stride_samples", s.min_stride_samples},
              {"max_stride_samples", s.max_stride_samples},
              {"fixed_stride_samples", s.fixed_stride_samples},
              {"warmup_strides", s.warmup_strides},
              {"steady_tolerance", s.steady_tolerance}}}}},
          {"recognizer", {{"k", 1}, {"fusion", "confirm_majority_random"}, {"seed", m.seed}, {"descriptors", descs}}},
          {"references", refs},
          {"training", {{"strides", m.training_strides}, {"source", ValidUtf8Text(m.training_source)}}}};
}

FootForceModel FootForceModelFromJson(const json& j, const std::string& name) {
  FootForceModel m;
  if (Get<std::string>(j, "setup", name, "") != "foot_force") Bad(name, "setup", "expected 'foot_force'");
  m.classes = Get<std::vector<std::string>>(j, "classes", name, "");
  if (m.classes.size() < 2 || m.classes.size() > models::kMaxClasses) {
    Bad(name, "classes",
        fmt::format("has {} surfaces, a foot-force model needs 2..{}", m.classes.size(), models::kMaxClasses));
  }
  if (!j.contains("features")) Bad(name, "features", "missing");
  const json& f = j.at("features");
  auto& c = m.features;
  c.window_length = Get<std::size_t>(f, "window_length", name, "features");
  c.points = Get<std::size_t>(f, "points", name, "features");
  const auto feet = Get<std::string>(f, "feet", name, "features");
  if (feet == "left")
    c.feet = features::FeetMode::kLeft;
  else if (feet == "right")
    c.feet = features::FeetMode::kRight;
  else if (feet == "both")
    c.feet = features::FeetMode::kBoth;
  else
    Bad(name, "features.feet", "expected left, right or both, found '" + feet + "'");
  c.quantise_8bit = Get<bool>(f, "quantise_8bit", name, "features");
  c.adc_max = Get<double>(f, "adc_max", name, "features");
  if (!f.contains("segmenter")) Bad(name, "features.segmenter", "missing");
  const json& s = f.at("segmenter");
  const auto mode = Get<std::string>(s, "mode", name, "features.segmenter");
  if (mode == "contact_onset")
    c.segmenter.mode = core::SegmentationMode::kContactOnset;
  else if (mode == "fixed_count")
    c.segmenter.mode = core::SegmentationMode::kFixedCount;
  else
    Bad(name, "features.segmenter.mode", "expected contact_onset or fixed_count, found '" + mode + "'");
  c.segmenter.on_threshold = Get<double>(s, "on_threshold", name, "features.segmenter");
  c.segmenter.off_threshold = Get<double>(s, "off_threshold", name, "features.segmenter");
  c.segmenter.min_stride_samples = Get<std::size_t>(s, "min_stride_samples", name, "features.segmenter");
  c.segmenter.max_stride_samples = Get<std::size_t>(s, "max_stride_samples", name, "features.segmenter");
  c.segmenter.fixed_stride_samples = Get<std::size_t>(s, "fixed_stride_samples", name, "features.segmenter");
  c.segmenter.warmup_strides = Get<std::uint32_t>(s, "warmup_strides", name, "features.segmenter");
  c.segmenter.steady_tolerance = Get<double>(s, "steady_tolerance", name, "features.segmenter");
  const std::size_t dim = CheckedFeatureDim(c, name);
  if (!j.contains("recognizer")) Bad(name, "recognizer", "missing");
  const json& r = j.at("recognizer");
  if (Get<int>(r, "k", name, "recognizer") != 1)
    Bad(name, "recognizer.k", "only k = 1 (one reference per surface) is supported");
  m.seed = Get<std::uint64_t>(r, "seed", name, "recognizer");
  const auto descs = Get<std::vector<std::string>>(r, "descriptors", name, "recognizer");
  if (descs.empty()) Bad(name, "recognizer.descriptors", "empty");
  if (descs.size() > features::kNumDescriptors) {
    Bad(name, "recognizer.descriptors",
        fmt::format("names {} descriptors, there are {}", descs.size(), features::kNumDescriptors));
  }
  if (!j.contains("references")) Bad(name, "references", "missing");
  const json& refs = j.at("references");
  if (!refs.is_object()) Bad(name, "references", "expected an object of one list of patterns per descriptor");
  for (const auto& [key, value] : refs.items()) {
    if (std::find(descs.begin(), descs.end(), key) == descs.end()) {
      Bad(name, "references",
          fmt::format("holds patterns for '{}', which 'recognizer.descriptors' does not name", io::ShownText(key)));
    }
  }
  for (const auto& dn : descs) {
    const auto d = features::DescriptorFromName(dn);
    if (!d) Bad(name, "recognizer.descriptors", "unknown descriptor '" + io::ShownText(dn) + "'");
    if (std::find(m.descriptors.begin(), m.descriptors.end(), *d) != m.descriptors.end()) {
      Bad(name, "recognizer.descriptors", fmt::format("the descriptor '{}' appears twice", dn));
    }
    m.descriptors.push_back(*d);
    const auto rows = Get<std::vector<std::vector<double>>>(j.at("references"), dn.c_str(), name, "references");
    if (rows.size() != m.classes.size()) {
      Bad(name, "references." + dn,
          fmt::format("has {} rows, expected one per surface ({})", rows.size(), m.classes.size()));
    }
    models::train::LabelledSet set(dim, m.classes.size());
    for (std::size_t k = 0; k < rows.size(); ++k) {
      if (rows[k].size() != dim)
        Bad(name, fmt::format("references.{}[{}]", dn, k),
            fmt::format("has {} values, expected {}", rows[k].size(), dim));
      for (const double v : rows[k]) {
        if (!std::isfinite(v)) Bad(name, fmt::format("references.{}[{}]", dn, k), "holds a non-finite value");
      }
      set.Add(rows[k], static_cast<std::int32_t>(k));
    }
    m.references.push_back(std::move(set));
  }
  if (j.contains("training")) {
    const json& t = j.at("training");
    if (!t.is_object()) Bad(name, "training", "has the wrong type");
    if (t.contains("strides")) m.training_strides = Get<std::size_t>(t, "strides", name, "training");
    if (t.contains("source")) m.training_source = Get<std::string>(t, "source", name, "training");
  }
  ValidateFootForceModel(m, name);
  return m;
}

void SaveFootForceModel(const std::filesystem::path& path, const FootForceModel& m) {
  // What the loader would refuse is not written (the same validation, with the file's name).
  ValidateFootForceModel(m, path.string());
  io::WriteModelFile(path, kModelKind, FootForceModelToJson(m));
}

FootForceModel LoadFootForceModel(const std::filesystem::path& path) {
  return FootForceModelFromJson(io::ReadModelFile(path, kModelKind), path.string());
}

FootForceRecognizer::FootForceRecognizer(const FootForceModel& model)
    : model_(model),
      extractor_(MakeExtractor(model.features)),
      votes_(model.descriptors.size() * model.classes.size()),
      proba_(model.classes.size()),
      rng_(model.seed) {
  for (const auto& r : model.references) {
    auto v = models::ValidateKnnModel(r.View());
    if (!v) throw std::invalid_argument(v.error().message);
    views_.push_back(v.value());
  }
}

std::optional<StrideRecognition> FootForceRecognizer::Step(std::int32_t left, std::int32_t right) {
  if (extractor_.Step(left, right) != core::StrideEvent::kStrideAccepted) return std::nullopt;
  const std::size_t nc = model_.classes.size();
  for (std::size_t i = 0; i < model_.descriptors.size(); ++i) {
    models::KnnPredictProba(views_[i], 1, extractor_.Features(model_.descriptors[i]), {votes_.data() + i * nc, nc});
  }
  const auto label = models::FuseDescriptorVotes(votes_, nc, rng_, proba_);
  return StrideRecognition{label, proba_, extractor_.last_stride_length()};
}

void FootForceRecognizer::Reset() {
  extractor_.Reset();
  rng_ = core::SplitMix64(model_.seed);
}

}  // namespace underfoot::pipelines
