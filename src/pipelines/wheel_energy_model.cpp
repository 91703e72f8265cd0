// The wheel-energy live path: model file, training, simulated sessions and the live recognizer
// (src/pipelines/include/underfoot/pipelines/wheel_energy_model.hpp, docs/wheel_energy_live.md).
#include "underfoot/pipelines/wheel_energy_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <set>
#include <stdexcept>
#include <system_error>

#include "underfoot/eval/parallel.hpp"
#include "underfoot/io/classifier_file.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/model_names.hpp"

namespace underfoot::pipelines {
namespace {

using nlohmann::json;

[[noreturn]] void Bad(const std::string& name, const std::string& field, const std::string& what) {
  throw io::ModelFileError(fmt::format("{}: field '{}': {}", name, field, what));
}

std::string Join(const std::string& path, const char* key) { return path.empty() ? key : path + "." + key; }

const json& Member(const json& j, const char* key, const std::string& name, const std::string& path) {
  if (!j.is_object() || !j.contains(key)) Bad(name, Join(path, key), "missing");
  return j.at(key);
}

double GetDouble(const json& j, const char* key, const std::string& name, const std::string& path) {
  const json& v = Member(j, key, name, path);
  if (!v.is_number()) Bad(name, Join(path, key), fmt::format("expected a number, found {}", v.dump()));
  const double x = v.get<double>();
  if (!std::isfinite(x)) Bad(name, Join(path, key), "must be finite");
  return x;
}

std::uint64_t GetUnsigned(const json& j, const char* key, const std::string& name, const std::string& path) {
  const json& v = Member(j, key, name, path);
  if (!v.is_number_integer() || (!v.is_number_unsigned() && v.get<std::int64_t>() < 0))
    Bad(name, Join(path, key), fmt::format("expected an integer >= 0, found {}", v.dump()));
  return v.get<std::uint64_t>();
}

std::vector<int> GetInts(const json& j, const char* key) {
  std::vector<int> out;
  if (j.is_object() && j.contains(key) && j[key].is_array())
    for (const auto& v : j[key])
      if (v.is_number_integer()) out.push_back(v.get<int>());
  return out;
}

double ElapsedUs(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

void ValidatePlan(const WheelEnergyIdentificationPlan& p, const std::string& name, const std::string& path) {
  if (p.directions_deg.size() < 3)
    Bad(name, path + ".directions_deg", fmt::format("has {} directions, at least 3 needed", p.directions_deg.size()));
  std::set<std::size_t> bins;
  for (std::size_t k = 0; k < p.directions_deg.size(); ++k) {
    const double d = p.directions_deg[k];
    if (!(std::isfinite(d) && d >= 0.0 && d < 360.0))
      Bad(name, fmt::format("{}.directions_deg[{}]", path, k), "must be in [0, 360)");
    if (!bins.insert(models::DirectionBin(d)).second)
      Bad(name, fmt::format("{}.directions_deg[{}]", path, k),
          fmt::format("{} deg falls in the 5-degree bin of an earlier direction", d));
  }
  if (!(p.seconds_per_direction > 0.0 && p.seconds_per_direction <= 60.0))
    Bad(name, path + ".seconds_per_direction", "must be in (0, 60]");
  if (!(p.speed_m_s > 0.0 && p.speed_m_s <= 1.0)) Bad(name, path + ".speed_m_s", "must be in (0, 1] m/s");
  if (!(p.timeout_s > 0.0)) Bad(name, path + ".timeout_s", "must be > 0");
}

}  // namespace

// The one check of a wheel-energy model (wheel_energy_model.hpp states the rule and its bounds).
void ValidateWheelEnergyModel(const WheelEnergyModel& m, const std::string& name) {
  if (m.database.surfaces.empty() || m.database.surfaces.size() > kMaxWheelEnergySurfaces)
    Bad(name, "database.surfaces",
        fmt::format("has {} surfaces, expected 1..{}", m.database.surfaces.size(), kMaxWheelEnergySurfaces));
  ValidateSurfaceDatabase(m.database, fmt::format("{}: field 'database'", name));
  const double period = m.front_end.kalman.sample_period;
  if (!(period >= 1e-4 && period <= 10.0))
    Bad(name, "front_end.kalman.sample_period",
        fmt::format("{} s is not in [0.0001, 10] s (frame rates of 0.1 Hz to 10 kHz)", period));
  if (!(m.memory_coefficient > 0.0 && m.memory_coefficient <= 1.0)) Bad(name, "memory.a", "must be in (0, 1]");
  if (m.window < 2 || m.window > 100000) Bad(name, "detector.window", "must be in 2..100000 samples");
  if (m.hop < 1 || m.hop > m.window) Bad(name, "detector.hop", "must be in 1..window");
  if (!(m.settle_s >= 0.0 && m.settle_s <= 60.0)) Bad(name, "startup.settle_s", "must be in [0, 60] s");
  if (!m.detector || m.detector->Dim() != kDetectorFeatureCount || m.detector->NumClasses() != 2)
    Bad(name, "detector.classifier",
        fmt::format("must be a fitted 2-class model of the {} detector features", kDetectorFeatureCount));
  ValidatePlan(m.identification, name, "identification");
  // What `stream` and `export` build from the model: refused here, not there.
  if (auto ok =
          features::WheelEnergyLiveSampler<double>::Make(m.front_end, m.RecipeLiveConfig(WheelEnergyStreamConfig{}));
      !ok)
    Bad(name, "front_end", ok.error().message);
  std::vector<models::HarmonicSurfaceModel> surfaces;
  std::vector<double> sigmas;
  for (const auto& e : m.database.surfaces) {
    surfaces.push_back(e.model);
    sigmas.push_back(e.sigma);
  }
  if (auto ok = models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, kMaxWheelEnergySurfaces>::Make(
          surfaces, sigmas, {.alpha = m.memory_coefficient});
      !ok)
    Bad(name, "database", ok.error().message);
}

namespace {
void ValidateModel(const WheelEnergyModel& m, const std::string& name) { ValidateWheelEnergyModel(m, name); }
}  // namespace

std::size_t WheelEnergyModel::SettleFrames() const {
  return static_cast<std::size_t>(std::llround(settle_s * FrameRate()));
}

features::WheelEnergyLiveConfig WheelEnergyModel::RecipeLiveConfig(const WheelEnergyStreamConfig& stream) const {
  return {.rest_speed_rad_s = stream.rest_speed_rad_s,
          .max_gap_s = stream.max_gap_s,
          .settle_frames = static_cast<std::uint32_t>(SettleFrames())};
}

std::size_t WheelEnergyModel::SamplesPerDirection() const {
  return std::max<std::size_t>(
      1, static_cast<std::size_t>(std::llround(identification.seconds_per_direction * FrameRate())));
}

// ---- Training

WheelEnergyModel TrainWheelEnergyModel(const WheelEnergyTrainOptions& o) {
  if (o.model_trials.empty() || o.detector_trials.empty())
    throw std::invalid_argument("wheel-energy training: model and detector trials must be non-empty");
  for (const int t : o.model_trials)
    if (std::find(o.detector_trials.begin(), o.detector_trials.end(), t) != o.detector_trials.end())
      throw std::invalid_argument(
          fmt::format("wheel-energy training: trial {} is both a model and a detector trial", t));
  std::vector<int> known;
  for (int s = 0; s < static_cast<int>(sim::kOmniWheelSurfaces.size()); ++s)
    if (s != sim::kOmniWheelUnknownSurface) known.push_back(s);
  const auto model_legs = SimulateSweeps(known, o.model_trials, o.data, "simulate model sweeps");
  const auto det_legs = SimulateSweeps(known, o.detector_trials, o.data, "simulate detector sweeps");
  WheelEnergyModel m;
  m.front_end = o.data.front_end;
  m.database = BuildSurfaceDatabase(model_legs, known);
  m.memory_coefficient = o.memory_coefficient;
  m.window = o.windows.window;
  m.hop = o.hop;
  m.settle_s = o.data.settle_s;
  m.identification = o.identification;
  m.model_trials = o.model_trials;
  m.detector_trials = o.detector_trials;
  const DetectorDataset data = BuildDetectorDataset(det_legs, m.database, known, o.windows);
  auto det = models::train::MakeClassifier(o.detector);
  if (o.data.progress)
    det->SetFitProgress([&](std::size_t d, std::size_t t) { o.data.progress("fit the detector", d, t); });
  det->Fit(data.X, data.rows(), kDetectorFeatureCount, data.y, 2);
  m.detector = std::move(det);
  m.detector_rows = data.rows();
  std::string trials;
  for (const int t : o.model_trials) trials += fmt::format("{}{}", trials.empty() ? "" : ",", t);
  std::string dtrials;
  for (const int t : o.detector_trials) dtrials += fmt::format("{}{}", dtrials.empty() ? "" : ",", t);
  m.training_source = fmt::format(
      "simulated omni-wheel sweeps (seed {}, 216 legs of {} s per surface and trial): surface models on trials {}, "
      "detector on "
      "{} windows of trials {}; {} known surfaces ({} never trained on)",
      o.data.sim.seed, o.data.leg_duration_s, trials, data.rows(), dtrials, known.size(),
      sim::kOmniWheelSurfaces[static_cast<std::size_t>(sim::kOmniWheelUnknownSurface)]);
  ValidateModel(m, "wheel-energy model");
  return m;
}

// ---- The model file

json WheelEnergyModelToJson(const WheelEnergyModel& m) {
  ValidateModel(m, "wheel-energy model");
  json names = json::array();
  for (const auto& n : DetectorFeatureNames()) names.push_back(n);
  const auto& p = m.identification;
  return {{"setup", "wheel_energy"},
          {"front_end", ToJson(m.front_end)},
          {"database", ToJson(m.database)},
          {"memory", {{"a", m.memory_coefficient}}},
          {"startup", {{"settle_s", m.settle_s}}},
          {"detector",
           {{"feature_names", std::move(names)},
            {"window", m.window},
            {"hop", m.hop},
            {"classifier", m.detector->ToJson()}}},
          {"identification",
           {{"directions_deg", p.directions_deg},
            {"seconds_per_direction", p.seconds_per_direction},
            {"speed_m_s", p.speed_m_s},
            {"timeout_s", p.timeout_s}}},
          {"training",
           {{"source", m.training_source},
            {"detector_rows", m.detector_rows},
            {"model_trials", m.model_trials},
            {"detector_trials", m.detector_trials}}}};
}

WheelEnergyModel WheelEnergyModelFromJson(const json& j, const std::string& name) {
  WheelEnergyModel m;
  if (!j.is_object()) Bad(name, "(payload)", "expected a JSON object");
  const json& setup = Member(j, "setup", name, "");
  if (!setup.is_string() || setup.get<std::string>() != "wheel_energy")
    Bad(name, "setup", fmt::format("expected \"wheel_energy\", found {}", setup.dump()));
  try {
    m.front_end = FrontEndConfigFromJson(Member(j, "front_end", name, ""));
  } catch (const std::invalid_argument& e) {
    Bad(name, "front_end", e.what());
  }
  m.database = SurfaceDatabaseFromJson(Member(j, "database", name, ""), fmt::format("{}: field 'database'", name));

  const json& mem = Member(j, "memory", name, "");
  m.memory_coefficient = GetDouble(mem, "a", name, "memory");
  m.settle_s = GetDouble(Member(j, "startup", name, ""), "settle_s", name, "startup");

  const json& det = Member(j, "detector", name, "");
  const json& fnames = Member(det, "feature_names", name, "detector");
  const auto expected = DetectorFeatureNames();
  if (!fnames.is_array() || fnames.size() != expected.size())
    Bad(name, "detector.feature_names", fmt::format("expected {} names", expected.size()));
  for (std::size_t k = 0; k < expected.size(); ++k)
    if (!fnames[k].is_string() || fnames[k].get<std::string>() != expected[k])
      Bad(name, fmt::format("detector.feature_names[{}]", k),
          fmt::format("the model was trained on {}, this build computes \"{}\" there", fnames[k].dump(), expected[k]));
  m.window = GetUnsigned(det, "window", name, "detector");
  m.hop = GetUnsigned(det, "hop", name, "detector");
  m.detector = io::ClassifierFromPayload(Member(det, "classifier", name, "detector"),
                                         fmt::format("{}: field 'detector.classifier'", name));

  const json& id = Member(j, "identification", name, "");
  const json& dirs = Member(id, "directions_deg", name, "identification");
  if (!dirs.is_array()) Bad(name, "identification.directions_deg", "expected an array of degrees");
  m.identification.directions_deg.clear();
  // Each direction has its own 5-degree bin (ValidatePlan): at most 72.
  if (dirs.size() > models::kDirectionBins)
    Bad(name, "identification.directions_deg",
        fmt::format("has {} directions, at most {} (one per 5-degree bin)", dirs.size(), models::kDirectionBins));
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    if (!dirs[k].is_number()) Bad(name, fmt::format("identification.directions_deg[{}]", k), "expected a number");
    m.identification.directions_deg.push_back(dirs[k].get<double>());
  }
  m.identification.seconds_per_direction = GetDouble(id, "seconds_per_direction", name, "identification");
  m.identification.speed_m_s = GetDouble(id, "speed_m_s", name, "identification");
  m.identification.timeout_s = GetDouble(id, "timeout_s", name, "identification");

  if (j.contains("training") && j["training"].is_object()) {
    const json& t = j["training"];
    if (t.contains("source") && t["source"].is_string()) m.training_source = t["source"].get<std::string>();
    if (t.contains("detector_rows") && t["detector_rows"].is_number_unsigned())
      m.detector_rows = t["detector_rows"].get<std::size_t>();
    m.model_trials = GetInts(t, "model_trials");
    m.detector_trials = GetInts(t, "detector_trials");
  }
  ValidateModel(m, name);
  return m;
}

void SaveWheelEnergyModel(const std::filesystem::path& path, const WheelEnergyModel& model) {
  const json payload = WheelEnergyModelToJson(model);
  // What the loader would refuse is not written: the payload passes the loader itself first.
  WheelEnergyModelFromJson(payload, path.string());
  io::WriteModelFile(path, kWheelEnergyModelKind, payload);
}

WheelEnergyModel LoadWheelEnergyModel(const std::filesystem::path& path) {
  return WheelEnergyModelFromJson(io::ReadModelFile(path, kWheelEnergyModelKind), path.string());
}

void SaveSurfaceDatabaseAtomic(const std::filesystem::path& path, const SurfaceDatabase& db) {
  // SaveSurfaceDatabase validates (ValidateSurfaceDatabase) and writes through io::WriteModelFile:
  // an exclusive temporary file beside the target, checked writes, fsync, rename.
  SaveSurfaceDatabase(path, db);
}

// ---- Simulated sessions

WheelEnergySession SimulateWheelEnergySession(const WheelEnergySessionPlan& plan) {
  const sim::OmniWheelSimulator simulator(plan.sim);
  struct Job {
    std::string phase;
    int surface;
    double direction, duration;
  };
  std::vector<Job> jobs;
  const int unknown = sim::kOmniWheelUnknownSurface;
  for (int s = 0; s < static_cast<int>(sim::kOmniWheelSurfaces.size()); ++s) {
    if (s == unknown) continue;
    for (const double d : plan.known_directions_deg) jobs.push_back({"known", s, d, plan.run_s});
  }
  for (const double d : plan.unknown_before_deg) jobs.push_back({"unknown", unknown, d, plan.run_s});
  const std::size_t identify_job = jobs.size();
  const double id_run = plan.settle_s + plan.identification.seconds_per_direction + plan.margin_s;
  for (const double d : plan.identification.directions_deg) jobs.push_back({"identify", unknown, d, id_run});
  for (const double d : plan.unknown_after_deg) jobs.push_back({"identified", unknown, d, plan.run_s});
  for (std::size_t k = 0; k < plan.known_after.size(); ++k)
    jobs.push_back({"known_after", plan.known_after[k], plan.known_directions_deg[k % plan.known_directions_deg.size()],
                    plan.run_s});

  std::vector<sim::OmniWheelRun> runs(jobs.size());
  eval::ParallelFor(jobs.size(), plan.threads, [&](std::size_t i) {
    runs[i] = simulator.Linear(jobs[i].surface, jobs[i].direction, plan.speed_m_s, jobs[i].duration, plan.trial);
  });

  WheelEnergySession s;
  s.recording.has_truth = true;
  const double rate = plan.sim.sample_rate_hz;
  std::size_t n = 0;  // frame index over the whole session: time = n / rate
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (i == identify_job) {
      s.recording.commands.emplace_back(
          s.recording.frames.size(),
          io::WheelEnergyCommand{io::WheelEnergyCommandKind::kIdentify, plan.new_surface_name});
      s.identify_start_s = static_cast<double>(n) / rate;
    }
    WheelEnergySession::Segment seg{jobs[i].phase, jobs[i].surface, jobs[i].direction, static_cast<double>(n) / rate,
                                    0};
    if (jobs[i].phase == "unknown" && s.unknown_start_s == 0) s.unknown_start_s = seg.start_s;
    for (const auto& x : runs[i].samples) {
      io::WheelEnergyCsvFrame f;
      f.time_s = static_cast<double>(n++) / rate;
      f.current_a = x.current_a;
      f.speed_rad_s = x.speed_rad_s;
      f.setpoint_rad_s = x.speed_setpoint_rad_s;
      f.set_vx_m_s = x.set_vx_m_s;
      f.set_vy_m_s = x.set_vy_m_s;
      if (x.surface >= 0) f.surface = std::string(sim::kOmniWheelSurfaces[static_cast<std::size_t>(x.surface)]);
      s.recording.frames.push_back(std::move(f));
    }
    seg.end_s = s.recording.frames.back().time_s;
    s.segments.push_back(seg);
  }
  return s;
}

// ---- Live recognition

namespace {
WheelEnergyModel Checked(const WheelEnergyModel& m) {
  try {
    ValidateModel(m, "wheel-energy model");
  } catch (const io::ModelFileError& e) {
    throw std::invalid_argument(e.what());
  }
  return m;
}
}  // namespace

namespace {
features::WheelEnergyLiveSampler<double> MakeSampler(const WheelEnergyModel& model,
                                                     const WheelEnergyStreamConfig& options) {
  if (!(options.rest_speed_rad_s >= 0.0) || !(options.max_gap_s > 0.0))
    throw std::invalid_argument("wheel-energy recognizer: rest_speed_rad_s must be >= 0 and max_gap_s > 0");
  auto s = features::WheelEnergyLiveSampler<double>::Make(model.front_end, model.RecipeLiveConfig(options));
  if (!s) throw std::invalid_argument(s.error().message);
  return *s;
}
}  // namespace

WheelEnergyRecognizer::WheelEnergyRecognizer(const WheelEnergyModel& model, const WheelEnergyStreamConfig& options)
    : model_(Checked(model)), options_(options), db_(model.database), sampler_(MakeSampler(model_, options)) {
  per_direction_ = model_.SamplesPerDirection();
  ring_alpha_.assign(model_.window, 0.0);
  ring_ke_.assign(model_.window, 0.0);
  ring_truth_.assign(model_.window, -1);
  win_alpha_.reserve(model_.window);
  win_ke_.reserve(model_.window);
  RebuildMembership();
}

void WheelEnergyRecognizer::RebuildMembership() {
  std::vector<models::HarmonicSurfaceModel> models;
  std::vector<double> sigmas;
  for (const auto& e : db_.surfaces) {
    models.push_back(e.model);
    sigmas.push_back(e.sigma);
  }
  auto c = Membership::Make(models, sigmas, {.alpha = model_.memory_coefficient});
  if (!c) throw std::invalid_argument(std::string("wheel-energy recognizer: ") + c.error().message);
  membership_ = *c;
}

WheelEnergyLineOutcome WheelEnergyRecognizer::Step(std::string_view line) {
  events_.clear();
  ++counters_.lines;
  switch (parser_.Parse(line)) {
    case io::WheelEnergyLineKind::kFrame:
      Frame(parser_.frame(), parser_.line_number());
      return WheelEnergyLineOutcome::kFrame;
    case io::WheelEnergyLineKind::kCommand:
      DoCommand(parser_.command(), parser_.line_number());
      return WheelEnergyLineOutcome::kCommand;
    case io::WheelEnergyLineKind::kComment:
      ++counters_.comment_lines;
      return WheelEnergyLineOutcome::kComment;
    case io::WheelEnergyLineKind::kBlank:
      error_ = {io::WheelEnergyLineProblem::kNone,
                parser_.line_number(),
                1,
                0,
                {},
                "empty line, expected a frame or a '!' command"};
      ++counters_.bad_lines;
      return WheelEnergyLineOutcome::kBad;
    case io::WheelEnergyLineKind::kError:
      error_ = parser_.error();
      ++counters_.bad_lines;
      return WheelEnergyLineOutcome::kBad;
  }
  return WheelEnergyLineOutcome::kBad;
}

void WheelEnergyRecognizer::Step(const io::WheelEnergyCsvFrame& frame) {
  events_.clear();
  if (has_time_ && !(frame.time_s > last_time_s_))
    throw std::invalid_argument(
        fmt::format("wheel-energy recognizer: time {} s is not after {} s", frame.time_s, last_time_s_));
  Frame(frame, 0);
}

void WheelEnergyRecognizer::Command(const io::WheelEnergyCommand& command) {
  events_.clear();
  DoCommand(command, 0);
}

void WheelEnergyRecognizer::Error(std::string surface, std::string message, std::size_t line) {
  WheelEnergyEvent e;
  e.kind = WheelEnergyEvent::Kind::kError;
  e.line = line;
  e.time_s = last_time_s_;
  e.surface = std::move(surface);
  e.message = std::move(message);
  ++counters_.errors;
  events_.push_back(std::move(e));
}

void WheelEnergyRecognizer::DoCommand(const io::WheelEnergyCommand& c, std::size_t line) {
  ++counters_.commands;
  switch (c.kind) {
    case io::WheelEnergyCommandKind::kIdentify: {
      // The name goes into the database file (and its JSON): the one rule for names from data.
      if (const auto problem = io::NameProblem(c.surface))
        return Error(c.surface, fmt::format("surface name '{}' {}", io::ShownText(c.surface), *problem), line);
      if (!IsValidUtf8(c.surface)) return Error(c.surface, "surface name is not valid UTF-8", line);
      if (identifying_)
        return Error(
            c.surface,
            fmt::format("an identification of '{}' is running; send !identify-end or !identify-cancel first", id_name_),
            line);
      const int k = db_.Find(c.surface);
      if (k >= 0 && db_.surfaces[static_cast<std::size_t>(k)].source == "measured")
        return Error(
            c.surface,
            fmt::format("'{}' is a measured surface of the database; identify a new surface under another name",
                        c.surface),
            line);
      if (k < 0 && db_.surfaces.size() >= kMaxWheelEnergySurfaces)
        return Error(c.surface, fmt::format("the surface database is full ({} surfaces)", kMaxWheelEnergySurfaces),
                     line);
      identifying_ = true;
      id_name_ = c.surface;
      id_start_s_ = last_time_s_;
      id_bins_.clear();
      for (const double d : model_.identification.directions_deg) id_bins_.push_back(models::DirectionBin(d));
      id_alpha_.assign(id_bins_.size(), {});
      id_ke_.assign(id_bins_.size(), {});
      WheelEnergyEvent e;
      e.kind = WheelEnergyEvent::Kind::kIdentifyStarted;
      e.line = line;
      e.time_s = last_time_s_;
      e.surface = c.surface;
      e.replaced = k >= 0;
      e.samples_per_direction.assign(id_bins_.size(), 0);
      events_.push_back(std::move(e));
      return;
    }
    case io::WheelEnergyCommandKind::kIdentifyEnd:
      if (!identifying_) return Error({}, "!identify-end: no identification is running", line);
      return FinishIdentification(last_time_s_, line);
    case io::WheelEnergyCommandKind::kIdentifyCancel: {
      if (!identifying_) return Error({}, "!identify-cancel: no identification is running", line);
      identifying_ = false;
      WheelEnergyEvent e;
      e.kind = WheelEnergyEvent::Kind::kIdentifyCancelled;
      e.line = line;
      e.time_s = last_time_s_;
      e.surface = id_name_;
      for (const auto& v : id_ke_) e.samples_per_direction.push_back(v.size());
      events_.push_back(std::move(e));
      return;
    }
  }
}

void WheelEnergyRecognizer::Gather(double alpha, double ke, double time_s, std::size_t line) {
  const std::size_t bin = models::DirectionBin(alpha);
  bool complete = true;
  for (std::size_t k = 0; k < id_bins_.size(); ++k) {
    if (id_bins_[k] == bin && id_ke_[k].size() < per_direction_) {
      id_alpha_[k].push_back(alpha);
      id_ke_[k].push_back(ke);
    }
    complete = complete && id_ke_[k].size() >= per_direction_;
  }
  if (complete) FinishIdentification(time_s, line);
}

void WheelEnergyRecognizer::FinishIdentification(double time_s, std::size_t line) {
  std::vector<double> alpha, ke;
  std::vector<std::size_t> counts;
  std::size_t directions = 0;
  for (std::size_t k = 0; k < id_ke_.size(); ++k) {
    alpha.insert(alpha.end(), id_alpha_[k].begin(), id_alpha_[k].end());
    ke.insert(ke.end(), id_ke_[k].begin(), id_ke_[k].end());
    counts.push_back(id_ke_[k].size());
    directions += id_ke_[k].empty() ? 0 : 1;
  }
  if (directions < 3) {
    // Keep gathering: the robot may still drive the missing directions.
    return Error(
        id_name_,
        fmt::format(
            "identification of '{}': samples from {} of the planned directions, at least 3 needed; keep driving "
            "the plan or send !identify-cancel",
            id_name_, directions),
        line);
  }
  identifying_ = false;
  SurfaceEntry entry;
  try {
    entry = FitSurfaceEntry(id_name_, alpha, ke, models::HarmonicBasis{}, "identified");
    ApplySpreadPrior(entry, db_);
  } catch (const std::invalid_argument& e) {
    return Error(id_name_, fmt::format("identification failed: {}", e.what()), line);
  }
  const bool replaced = db_.Find(id_name_) >= 0;
  db_.Upsert(entry);
  RebuildMembership();
  ++counters_.identifications;
  WheelEnergyEvent e;
  e.kind = WheelEnergyEvent::Kind::kIdentified;
  e.line = line;
  e.time_s = time_s;
  e.surface = id_name_;
  e.entry = std::move(entry);
  e.replaced = replaced;
  e.duration_s = time_s - id_start_s_;
  e.samples_per_direction = std::move(counts);
  events_.push_back(std::move(e));
}

void WheelEnergyRecognizer::Frame(const io::WheelEnergyCsvFrame& f, std::size_t line) {
  const auto t0 = std::chrono::steady_clock::now();
  // Every frame's processing time, whichever way it leaves.
  struct Timer {
    WheelEnergyLiveCounters& c;
    std::chrono::steady_clock::time_point t0;
    ~Timer() {
      const double us = ElapsedUs(t0);
      c.frame_us_sum += us;
      c.frame_us_max = std::max(c.frame_us_max, us);
    }
  } timer{counters_, t0};
  ++counters_.frames;
  last_ = {};
  WheelEnergyFrame frame;
  frame.current_a = f.current_a;
  frame.speed_rad_s = f.speed_rad_s;
  frame.setpoint_rad_s = f.setpoint_rad_s;
  frame.set_vx_m_s = f.set_vx_m_s;
  frame.set_vy_m_s = f.set_vy_m_s;
  CheckWheelEnergyFrame(frame);
  // The session, rest and start-up rules (features/wheel_energy_front_end.hpp).
  const features::WheelEnergyLiveSample live = sampler_.Step(f.time_s, frame);
  if (live.fresh) {
    ++counters_.sessions;
    ring_size_ = ring_next_ = since_decision_ = 0;
    decided_ = false;
  }
  if (live.fresh || live.at_rest) membership_.Reset();
  has_time_ = true;
  last_time_s_ = f.time_s;
  const EnergySample& s = live.energy;

  if (identifying_ && f.time_s - id_start_s_ > model_.identification.timeout_s) {
    identifying_ = false;
    Error(id_name_,
          fmt::format("identification of '{}' timed out after {} s without every planned direction", id_name_,
                      model_.identification.timeout_s),
          line);
  }
  if (!live.used) return;

  last_.used = true;
  last_.ke = s.ke;
  last_.alpha_deg = s.alpha_deg;
  ++counters_.used_samples;
  const std::size_t n = db_.surfaces.size();
  last_.label = membership_.Step(s.ke, s.alpha_deg, std::span<double>(m_.data(), n));
  ring_alpha_[ring_next_] = s.alpha_deg;
  ring_ke_[ring_next_] = s.ke;
  {
    int id = -1;
    if (!f.surface.empty()) {
      const auto it = std::find(truth_names_.begin(), truth_names_.end(), f.surface);
      id = static_cast<int>(it - truth_names_.begin());
      if (it == truth_names_.end()) truth_names_.push_back(f.surface);
    }
    ring_truth_[ring_next_] = id;
  }
  ring_next_ = (ring_next_ + 1) % model_.window;
  ring_size_ = std::min(ring_size_ + 1, model_.window);
  ++since_decision_;
  if (identifying_) Gather(s.alpha_deg, s.ke, f.time_s, line);

  // The first decision when the window fills, then every hop used samples.
  if (ring_size_ < model_.window || (decided_ && since_decision_ < model_.hop)) return;
  decided_ = true;
  since_decision_ = 0;
  win_alpha_.clear();
  win_ke_.clear();
  for (std::size_t k = 0; k < model_.window; ++k) {  // oldest first
    const std::size_t i = (ring_next_ + k) % model_.window;
    win_alpha_.push_back(ring_alpha_[i]);
    win_ke_.push_back(ring_ke_[i]);
  }
  const UnknownDecision d = DetectUnknown(*model_.detector, win_alpha_, win_ke_, db_);
  WheelEnergyEvent e;
  e.kind = WheelEnergyEvent::Kind::kRecognition;
  e.line = line;
  e.time_s = f.time_s;
  e.recognition = ++counters_.recognitions;
  e.label = last_.label;
  e.memberships.assign(m_.begin(), m_.begin() + static_cast<std::ptrdiff_t>(n));
  e.unknown = d.unknown;
  e.p_different = d.p_different;
  e.identifying = identifying_;
  e.truth = f.surface;
  const int t0_id = ring_truth_[0];
  bool pure = t0_id >= 0;
  for (const int id : ring_truth_) pure = pure && id == t0_id;
  if (pure) e.window_truth = truth_names_[static_cast<std::size_t>(t0_id)];
  counters_.unknown_flags += d.unknown ? 1 : 0;
  if (!f.surface.empty()) {
    // Agreement: a surface of the database labelled so and not flagged; another one flagged.
    const bool in_db = db_.Find(f.surface) >= 0;
    const bool ok = in_db ? !d.unknown && db_.surfaces[static_cast<std::size_t>(e.label)].name == f.surface : d.unknown;
    ++counters_.truth_scored;
    counters_.truth_agree += ok ? 1 : 0;
    (in_db ? counters_.known_scored : counters_.novel_scored) += 1;
    (in_db ? counters_.known_agree : counters_.novel_flagged) += ok ? 1 : 0;
    if (pure && e.window_truth == f.surface) {
      ++counters_.pure_scored;
      counters_.pure_agree += ok ? 1 : 0;
    }
  }
  e.latency_us = ElapsedUs(t0);
  counters_.latency_us_sum += e.latency_us;
  counters_.latency_us_max = std::max(counters_.latency_us_max, e.latency_us);
  events_.push_back(std::move(e));
}

}  // namespace underfoot::pipelines
