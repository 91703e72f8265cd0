#include "underfoot/pipelines/wheel_energy.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <mutex>
#include <numeric>
#include <stdexcept>

#include "underfoot/eval/parallel.hpp"
#include "underfoot/models/surface_identification.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/pipelines/block_config.hpp"

namespace underfoot::pipelines {

WheelEnergyFrame FrameOf(const sim::OmniWheelSample& s) {
  WheelEnergyFrame f;
  f.current_a = s.current_a;
  f.speed_rad_s = s.speed_rad_s;
  f.setpoint_rad_s = s.speed_setpoint_rad_s;
  f.set_vx_m_s = s.set_vx_m_s;
  f.set_vy_m_s = s.set_vy_m_s;
  return f;
}

std::vector<EnergySample> ProcessRun(const sim::OmniWheelRun& run, const WheelEnergyFrontEndConfig& config) {
  WheelEnergyFrontEnd fe(config);
  std::vector<EnergySample> out;
  out.reserve(run.samples.size());
  for (const auto& s : run.samples) out.push_back(fe.Step(FrameOf(s)));
  return out;
}

std::vector<EnergyLeg> SimulateSweepLegs(const sim::OmniWheelSimulator& sim, int surface, int trial,
                                         const WheelEnergyDataOptions& options) {
  const auto runs = sim.LinearSweep(surface, options.leg_duration_s, trial);
  std::vector<EnergyLeg> legs;
  legs.reserve(runs.size());
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const auto& run = runs[k];
    const auto samples = ProcessRun(run, options.front_end);
    EnergyLeg leg;
    leg.surface = surface;
    leg.trial = trial;
    leg.direction_deg = sim::kOmniWheelSweepStepDeg * static_cast<double>(k / sim::kOmniWheelSweepSpeeds.size());
    leg.speed_m_s = sim::kOmniWheelSweepSpeeds[k % sim::kOmniWheelSweepSpeeds.size()];
    for (std::size_t i = 0; i < samples.size(); ++i) {
      if (run.samples[i].time_s < options.settle_s || !samples[i].moving) continue;
      leg.alpha.push_back(samples[i].alpha_deg);
      leg.ke.push_back(samples[i].ke);
    }
    legs.push_back(std::move(leg));
  }
  return legs;
}

std::vector<std::vector<EnergyLeg>> SimulateSweeps(std::span<const int> surfaces, std::span<const int> trials,
                                                   const WheelEnergyDataOptions& options, const std::string& step) {
  const sim::OmniWheelSimulator sim(options.sim);
  int max_surface = 0;
  for (const int s : surfaces) max_surface = std::max(max_surface, s);
  std::vector<std::vector<EnergyLeg>> legs(static_cast<std::size_t>(max_surface) + 1);
  const std::size_t n = surfaces.size() * trials.size();
  std::vector<std::vector<EnergyLeg>> parts(n);
  eval::ParallelFor(
      n, options.threads,
      [&](std::size_t i) {
        parts[i] = SimulateSweepLegs(sim, surfaces[i / trials.size()], trials[i % trials.size()], options);
      },
      [&](std::size_t done, std::size_t total) {
        if (options.progress) options.progress(step, done, total);
      });
  for (std::size_t i = 0; i < n; ++i) {
    auto& dst = legs[static_cast<std::size_t>(surfaces[i / trials.size()])];
    for (auto& leg : parts[i]) dst.push_back(std::move(leg));
  }
  return legs;
}

void PoolLegs(std::span<const EnergyLeg> legs, std::vector<double>& alpha, std::vector<double>& ke) {
  alpha.clear();
  ke.clear();
  for (const auto& leg : legs) {
    alpha.insert(alpha.end(), leg.alpha.begin(), leg.alpha.end());
    ke.insert(ke.end(), leg.ke.begin(), leg.ke.end());
  }
}

SurfaceDatabase BuildSurfaceDatabase(const std::vector<std::vector<EnergyLeg>>& legs, std::span<const int> surfaces) {
  SurfaceDatabase db;
  std::vector<double> alpha, ke;
  for (const int s : surfaces) {
    if (s < 0 || static_cast<std::size_t>(s) >= legs.size() || legs[static_cast<std::size_t>(s)].empty())
      throw std::invalid_argument(fmt::format("BuildSurfaceDatabase: no legs of surface {}", s));
    PoolLegs(legs[static_cast<std::size_t>(s)], alpha, ke);
    db.surfaces.push_back(
        FitSurfaceEntry(std::string(sim::kOmniWheelSurfaces[static_cast<std::size_t>(s)]), alpha, ke));
  }
  return db;
}

void SampleWindow(std::span<const EnergyLeg> legs, std::size_t window, std::size_t directions, core::SplitMix64& rng,
                  std::vector<double>& alpha, std::vector<double>& ke) {
  if (directions < 1 || window < directions)
    throw std::invalid_argument("SampleWindow: need 1 <= directions <= window");
  alpha.clear();
  ke.clear();
  // Distinct directions: pick legs until `directions` different direction bins are covered.
  std::vector<std::size_t> chosen;
  std::array<bool, models::kDirectionBins> used{};
  std::size_t attempts = 0;
  while (chosen.size() < directions) {
    if (++attempts > 100 * (directions + legs.size()))
      throw std::invalid_argument("SampleWindow: the legs do not cover enough distinct directions");
    const std::size_t k = rng.UniformIndex(legs.size());
    const std::size_t bin = models::DirectionBin(legs[k].direction_deg);
    if (used[bin]) continue;
    used[bin] = true;
    chosen.push_back(k);
  }
  for (std::size_t d = 0; d < directions; ++d) {
    const std::size_t take = window / directions + (d < window % directions ? 1 : 0);
    const auto& leg = legs[chosen[d]];
    if (leg.ke.size() < take)
      throw std::invalid_argument(fmt::format("SampleWindow: a leg holds {} samples, {} needed", leg.ke.size(), take));
    const std::size_t start = rng.UniformIndex(leg.ke.size() - take + 1);
    alpha.insert(alpha.end(), leg.alpha.begin() + static_cast<std::ptrdiff_t>(start),
                 leg.alpha.begin() + static_cast<std::ptrdiff_t>(start + take));
    ke.insert(ke.end(), leg.ke.begin() + static_cast<std::ptrdiff_t>(start),
              leg.ke.begin() + static_cast<std::ptrdiff_t>(start + take));
  }
}

DetectorDataset BuildDetectorDataset(const std::vector<std::vector<EnergyLeg>>& legs, const SurfaceDatabase& db,
                                     std::span<const int> db_surfaces, const DetectorWindowConfig& options) {
  if (db.surfaces.size() != db_surfaces.size() || db.surfaces.size() < 2)
    throw std::invalid_argument(
        "BuildDetectorDataset: need at least 2 known surfaces, one sim surface per database entry");
  if (options.min_directions < 1 || options.max_directions < options.min_directions)
    throw std::invalid_argument("BuildDetectorDataset: need 1 <= min_directions <= max_directions");
  core::SplitMix64 rng(options.seed);
  DetectorDataset d;
  std::vector<double> alpha, ke;
  const auto add = [&](std::size_t model, int data_surface, std::int32_t label) {
    const std::size_t dirs =
        options.min_directions + rng.UniformIndex(options.max_directions - options.min_directions + 1);
    SampleWindow(legs.at(static_cast<std::size_t>(data_surface)), options.window, dirs, rng, alpha, ke);
    const auto x = DetectorFeatures(alpha, ke, db.surfaces[model]);
    d.X.insert(d.X.end(), x.begin(), x.end());
    d.y.push_back(label);
    d.model_surface.push_back(db_surfaces[model]);
    d.data_surface.push_back(data_surface);
    d.directions.push_back(static_cast<int>(dirs));
  };
  for (std::size_t m = 0; m < db.surfaces.size(); ++m) {
    for (std::size_t w = 0; w < options.windows_per_class; ++w) add(m, db_surfaces[m], 0);
    std::size_t other = 0;
    for (std::size_t w = 0; w < options.windows_per_class; ++w) {
      other = (other + 1) % db.surfaces.size();
      if (other == m) other = (other + 1) % db.surfaces.size();
      add(m, db_surfaces[other], kDetectorDifferent);
    }
  }
  return d;
}

}  // namespace underfoot::pipelines

// ---- The evaluation

namespace underfoot::pipelines {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

constexpr std::size_t kKnownSurfaces = sim::kOmniWheelSurfaces.size() - 1;
using Membership = models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, sim::kOmniWheelSurfaces.size()>;

/// A scored sequence: the classifier's memory restarts at its start; truth -1 = undefined.
struct Sequence {
  std::vector<double> alpha, ke;
  std::vector<int> truth;
  std::vector<bool> scored;
};

Sequence FromLeg(const EnergyLeg& leg) {
  Sequence s;
  s.alpha = leg.alpha;
  s.ke = leg.ke;
  s.truth.assign(leg.ke.size(), leg.surface);
  s.scored.assign(leg.ke.size(), true);
  return s;
}

// A path: every moving frame is fed to the classifier; frames of the start-up from rest and
// undefined frames (wheels on two surfaces) are not scored.
Sequence FromPath(const sim::OmniWheelRun& run, const WheelEnergyDataOptions& o) {
  const auto samples = ProcessRun(run, o.front_end);
  Sequence s;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].moving) continue;
    s.alpha.push_back(samples[i].alpha_deg);
    s.ke.push_back(samples[i].ke);
    s.truth.push_back(run.samples[i].surface);
    s.scored.push_back(run.samples[i].time_s >= o.settle_s);
  }
  return s;
}

Membership MakeMembership(const SurfaceDatabase& db, double a) {
  std::vector<models::HarmonicSurfaceModel> m;
  std::vector<double> sd;
  for (const auto& e : db.surfaces) {
    m.push_back(e.model);
    sd.push_back(e.sigma);
  }
  auto c = Membership::Make(m, sd, {.alpha = a});
  if (!c) throw std::invalid_argument(c.error().message);
  return *c;
}

struct Score {
  std::size_t correct = 0, scored = 0, undefined = 0;
  [[nodiscard]] double Accuracy() const {
    return scored ? 100.0 * static_cast<double>(correct) / static_cast<double>(scored) : 0.0;
  }
};

/// Classifies every sequence; `db_of_surface[sim surface]` is the database index (-1: not in it,
/// never correct). Adds to `confusion` (sim surfaces x database entries) if given.
Score Classify(const SurfaceDatabase& db, double a, const std::vector<Sequence>& seqs,
               const std::vector<int>& db_of_surface, eval::ConfusionMatrix* confusion = nullptr) {
  Membership c = MakeMembership(db, a);
  std::array<double, sim::kOmniWheelSurfaces.size()> m{};
  Score s;
  for (const auto& q : seqs) {
    c.Reset();
    for (std::size_t i = 0; i < q.ke.size(); ++i) {
      const std::int32_t label = c.Step(q.ke[i], q.alpha[i], m);
      if (!q.scored[i]) continue;
      if (q.truth[i] < 0) {
        ++s.undefined;
        continue;
      }
      ++s.scored;
      const int want = db_of_surface[static_cast<std::size_t>(q.truth[i])];
      if (label == want) ++s.correct;
      if (confusion != nullptr && want >= 0) confusion->Add(want, label);
    }
  }
  return s;
}

std::vector<int> IndexOf(const SurfaceDatabase& db) {
  std::vector<int> idx(sim::kOmniWheelSurfaces.size(), -1);
  for (std::size_t s = 0; s < sim::kOmniWheelSurfaces.size(); ++s)
    idx[s] = db.Find(std::string(sim::kOmniWheelSurfaces[s]));
  return idx;
}

SurfaceDatabase Subset(const SurfaceDatabase& all, std::span<const int> surfaces) {
  SurfaceDatabase db;
  for (const int s : surfaces) db.surfaces.push_back(all.surfaces.at(static_cast<std::size_t>(s)));
  return db;
}

struct Paths {
  std::vector<Sequence> circle, square;
};

Paths SimulatePaths(std::span<const int> trials, const WheelEnergyStudyOptions& o, const std::string& step) {
  const sim::OmniWheelSimulator sim(o.data.sim);
  std::vector<std::array<int, 3>> jobs;  // a, b, trial
  for (const int t : trials)
    for (std::size_t a = 0; a < kKnownSurfaces; ++a)
      for (std::size_t b = 0; b < kKnownSurfaces; ++b)
        if (a != b) jobs.push_back({static_cast<int>(a), static_cast<int>(b), t});
  Paths p;
  p.circle.resize(jobs.size());
  p.square.resize(jobs.size());
  eval::ParallelFor(
      jobs.size(), o.threads,
      [&](std::size_t i) {
        const auto [a, b, t] = jobs[i];
        p.circle[i] = FromPath(sim.Circle(a, b, o.circle_radius_m, o.path_speed_m_s, o.path_laps, t), o.data);
        p.square[i] = FromPath(sim.Square(a, b, o.square_side_m, o.path_speed_m_s, o.path_laps, t), o.data);
      },
      [&](std::size_t done, std::size_t total) {
        if (o.progress) o.progress(step, done, total);
      });
  return p;
}

std::vector<Sequence> LegSequences(const std::vector<std::vector<EnergyLeg>>& legs, std::span<const int> surfaces) {
  std::vector<Sequence> seqs;
  for (const int s : surfaces)
    for (const auto& leg : legs[static_cast<std::size_t>(s)]) seqs.push_back(FromLeg(leg));
  return seqs;
}

std::vector<EnergyLeg> TrialLegs(const std::vector<EnergyLeg>& legs, int trial) {
  std::vector<EnergyLeg> out;
  for (const auto& l : legs)
    if (l.trial == trial) out.push_back(l);
  return out;
}

/// The first `samples` of each leg at `speed` whose direction is in `directions` (bins).
void IdentificationSamples(const std::vector<EnergyLeg>& legs, double speed, std::span<const double> directions,
                           std::size_t samples, std::vector<double>& alpha, std::vector<double>& ke) {
  alpha.clear();
  ke.clear();
  for (const double d : directions)
    for (const auto& l : legs) {
      if (std::fabs(l.speed_m_s - speed) > 1e-9 || models::DirectionBin(l.direction_deg) != models::DirectionBin(d))
        continue;
      const std::size_t n = std::min(samples, l.ke.size());
      alpha.insert(alpha.end(), l.alpha.begin(), l.alpha.begin() + static_cast<std::ptrdiff_t>(n));
      ke.insert(ke.end(), l.ke.begin(), l.ke.begin() + static_cast<std::ptrdiff_t>(n));
    }
}

double IdentifiedMape(const std::vector<EnergyLeg>& session_legs, double speed, std::span<const double> directions,
                      std::size_t samples, models::HarmonicSurfaceModel* out = nullptr) {
  std::vector<double> a, k, ra, rk;
  IdentificationSamples(session_legs, speed, directions, samples, a, k);
  auto m = models::FitHarmonicSurfaceModel(a, k);
  if (!m) throw std::invalid_argument(fmt::format("identification: {}", m.error().message));
  PoolLegs(session_legs, ra, rk);
  if (out != nullptr) *out = *m;
  return models::detail::BinMape(*m, models::detail::MeansPerBin(ra, rk));
}

std::size_t Frames(double seconds, double rate) { return static_cast<std::size_t>(std::lround(seconds * rate)); }

struct ClassifierOutcome {
  double a = 1.0;
  std::vector<std::pair<double, double>> validation;
  eval::ConfusionMatrix confusion;
  std::vector<WheelEnergyResults::ClassifierRow> rows;
};

// The memory coefficient chosen on the detector sessions (linear, circle, square averaged), then
// every test experiment with and without memory.
ClassifierOutcome ClassifierStudy(const SurfaceDatabase& db, const std::vector<std::vector<EnergyLeg>>& det_legs,
                                  const Paths& val_paths, const std::vector<std::vector<EnergyLeg>>& test_legs,
                                  const Paths& test_paths, std::span<const int> known, const WheelEnergyStudyOptions& o,
                                  const std::string& front_end) {
  ClassifierOutcome c;
  const auto idx = IndexOf(db);
  const auto val_linear = LegSequences(det_legs, known);
  double best = -1.0;
  for (const double a : o.memory_candidates) {
    const double acc =
        (Classify(db, a, val_linear, idx).Accuracy() + Classify(db, a, val_paths.circle, idx).Accuracy() +
         Classify(db, a, val_paths.square, idx).Accuracy()) /
        3.0;
    c.validation.emplace_back(a, acc);
    if (acc > best) {
      best = acc;
      c.a = a;
    }
    if (o.progress)
      o.progress("choose the memory coefficient (" + front_end + ")", c.validation.size(), o.memory_candidates.size());
  }
  const auto test_linear = LegSequences(test_legs, known);
  c.confusion = eval::ConfusionMatrix(db.surfaces.size());
  const struct {
    const char* name;
    const std::vector<Sequence>* seqs;
    double pub0, pub1;
  } experiments[] = {{"linear", &test_linear, 85.9, 91.0},
                     {"circle", &test_paths.circle, 65.1, 83.7},
                     {"square", &test_paths.square, 70.2, 76.0}};
  for (const auto& e : experiments) {
    const Score s0 = Classify(db, 1.0, *e.seqs, idx);
    const Score s1 = Classify(db, c.a, *e.seqs, idx, std::string_view(e.name) == "linear" ? &c.confusion : nullptr);
    c.rows.push_back({e.name, front_end, c.a, s0.Accuracy(), s1.Accuracy(), s0.scored, s0.undefined, e.pub0, e.pub1});
  }
  return c;
}

}  // namespace

std::string FrontEndName(const WheelEnergyFrontEndConfig& fe) {
  std::string n = fe.compensate_viscous_friction ? "friction-compensated K_e" : "published K_e";
  n += fe.use_filter ? ", Kalman-filtered" : ", raw measurements";
  return n;
}

std::vector<std::pair<std::string, models::train::ModelSpec>> DefaultDetectors(std::size_t threads) {
  // The method's comparison (an MLP of two 32-unit ReLU layers with dropout 0.05 trained with Adam,
  // logistic regression, a decision tree, a random forest, gradient-boosted trees), and Gaussian
  // naive Bayes as ours.
  namespace t = models::train;
  std::vector<std::pair<std::string, t::ModelSpec>> d;
  d.emplace_back("MLP 2 x 32, dropout 0.05", t::MlpParams{});
  d.emplace_back("logistic regression", t::LogisticRegressionParams{});
  d.emplace_back("decision tree", t::DecisionTreeParams{.min_samples_leaf = 5});
  d.emplace_back("random forest", t::RandomForestParams{.num_trees = 100, .seed = 1, .threads = threads});
  d.emplace_back("xgboost", t::XgboostParams{.nthread = threads});
  d.emplace_back("Gaussian naive Bayes", t::GaussianNbParams{});
  return d;
}

WheelEnergyResults RunWheelEnergyStudies(const WheelEnergyStudyOptions& o) {
  const auto t0 = Clock::now();
  if (o.model_trials.empty() || o.detector_trials.empty() || o.test_trials.empty())
    throw std::invalid_argument("wheel_energy: model, detector and test trials must each be non-empty");
  if (RunsStudy(o.studies, "identification") && !RunsStudy(o.studies, "classifier"))
    throw std::invalid_argument(
        "wheel_energy: the identification block classifies with the memory coefficient the classifier block "
        "chooses; select both");
  WheelEnergyResults r;
  r.options = o;
  for (const auto s : sim::kOmniWheelSurfaces) r.surfaces.emplace_back(s);
  const int unknown = sim::kOmniWheelUnknownSurface;
  std::vector<int> all(sim::kOmniWheelSurfaces.size()), known;
  std::iota(all.begin(), all.end(), 0);
  for (const int s : all)
    if (s != unknown) known.push_back(s);
  const double rate = o.data.sim.sample_rate_hz;

  // ---- Data
  WheelEnergyDataOptions data = o.data;
  data.threads = o.threads;
  data.progress = o.progress;
  const auto model_legs = SimulateSweeps(all, o.model_trials, data, "simulate model sweeps");
  const auto det_legs = SimulateSweeps(all, o.detector_trials, data, "simulate detector sweeps");
  const auto test_legs = SimulateSweeps(all, o.test_trials, data, "simulate test sweeps");
  const Paths val_paths = SimulatePaths(o.detector_trials, o, "simulate validation paths");
  const Paths test_paths = SimulatePaths(o.test_trials, o, "simulate test paths");
  r.simulate_s = Since(t0);
  for (const int s : all) {
    for (const auto& l : model_legs[static_cast<std::size_t>(s)]) r.model_samples += l.ke.size();
    for (const auto& l : test_legs[static_cast<std::size_t>(s)]) r.test_samples += l.ke.size();
  }

  // ---- Surface models
  r.database = BuildSurfaceDatabase(model_legs, all);
  {
    std::vector<double> ma, mk, ta, tk;
    for (const int s : all) {
      PoolLegs(model_legs[static_cast<std::size_t>(s)], ma, mk);
      PoolLegs(test_legs[static_cast<std::size_t>(s)], ta, tk);
      WheelEnergyResults::ModelFitRow row;
      row.surface = r.surfaces[static_cast<std::size_t>(s)];
      const auto& e = r.database.surfaces[static_cast<std::size_t>(s)];
      row.sigma = e.sigma;
      row.amplitude = e.model.amplitude;
      row.harmonic_mape = *models::MeanAbsolutePercentageError(e.model, ta, tk);
      if (auto dct = models::FitDctSurfaceModel(ma, mk)) {
        row.dct_mape = *models::MeanAbsolutePercentageError(dct->model, ta, tk);
        row.dct_order1 = dct->model.basis.order1;
        row.dct_order2 = dct->model.basis.order2;
        row.dct_phase1 = dct->model.basis.phase1_degrees;
        row.dct_phase2 = dct->model.basis.phase2_degrees;
      } else {
        row.dct_mape = std::nan("");
      }
      row.poly4_mape = *models::MeanAbsolutePercentageError(*models::FitPolynomialSurfaceModel(ma, mk, 4), ta, tk);
      row.poly8_mape = *models::MeanAbsolutePercentageError(*models::FitPolynomialSurfaceModel(ma, mk, 8), ta, tk);
      r.model_fits.push_back(row);
      const auto bins = models::detail::MeansPerBin(ta, tk);
      std::array<double, 72> by{};
      for (std::size_t b = 0; b < 72; ++b) by[b] = bins.count[b] ? bins.mean[b] : std::nan("");
      r.ke_by_direction.push_back(by);
    }
  }

  // ---- Classifier with and without memory (known surfaces)
  const SurfaceDatabase known_db = Subset(r.database, known);
  if (RunsStudy(o.studies, "classifier")) {
    const auto c =
        ClassifierStudy(known_db, det_legs, val_paths, test_legs, test_paths, known, o, FrontEndName(data.front_end));
    r.memory_coefficient = c.a;
    r.memory_validation = c.validation;
    r.linear_confusion_memory = c.confusion;
    r.classifier = c.rows;
    // Ablations of the front end: the same protocol on sweeps and paths processed otherwise.
    for (const auto& fe : o.front_end_ablations) {
      WheelEnergyDataOptions alt = data;
      alt.front_end = fe;
      const std::string name = FrontEndName(fe);
      const auto ml = SimulateSweeps(known, o.model_trials, alt, "ablation " + name + ": model sweeps");
      const auto dl = SimulateSweeps(known, o.detector_trials, alt, "ablation " + name + ": detector sweeps");
      const auto tl = SimulateSweeps(known, o.test_trials, alt, "ablation " + name + ": test sweeps");
      WheelEnergyStudyOptions oa = o;
      oa.data = alt;
      const Paths vp = SimulatePaths(o.detector_trials, oa, "ablation " + name + ": validation paths");
      const Paths tp = SimulatePaths(o.test_trials, oa, "ablation " + name + ": test paths");
      const auto ca = ClassifierStudy(BuildSurfaceDatabase(ml, known), dl, vp, tl, tp, known, oa, name);
      r.classifier.insert(r.classifier.end(), ca.rows.begin(), ca.rows.end());
    }
  }

  // ---- Unknown-surface detectors
  if (RunsStudy(o.studies, "detectors")) {
    auto specs = o.detectors.empty() ? DefaultDetectors(o.threads) : o.detectors;
    // Held-out surfaces: the designated unknown first, then the others in turn.
    std::vector<int> heldout = {unknown};
    for (const int s : known) heldout.push_back(s);
    for (const auto& [name, spec] : specs) {
      WheelEnergyResults::DetectorRow row;
      row.name = name;
      row.rotation_heldout_accuracy.assign(all.size(), std::nan(""));
      r.detectors.push_back(row);
    }
    std::size_t step = 0;
    const std::size_t steps = heldout.size() * specs.size();
    for (const int h : heldout) {
      std::vector<int> kh;
      for (const int s : all)
        if (s != h) kh.push_back(s);
      const SurfaceDatabase db = Subset(r.database, kh);
      DetectorWindowConfig wo = o.windows;
      wo.seed = o.seed * 1000 + static_cast<std::uint64_t>(h);
      const DetectorDataset train = BuildDetectorDataset(det_legs, db, kh, wo);
      // Test windows: the same per surface for every detector.
      core::SplitMix64 rng(o.seed * 7919 + static_cast<std::uint64_t>(h));
      std::vector<std::vector<std::vector<double>>> wa(all.size()), wk(all.size());
      for (const int s : all)
        for (std::size_t w = 0; w < o.test_windows_per_surface; ++w) {
          std::vector<double> a, k;
          const std::size_t dirs = wo.min_directions + rng.UniformIndex(wo.max_directions - wo.min_directions + 1);
          SampleWindow(test_legs[static_cast<std::size_t>(s)], wo.window, dirs, rng, a, k);
          wa[static_cast<std::size_t>(s)].push_back(std::move(a));
          wk[static_cast<std::size_t>(s)].push_back(std::move(k));
        }
      for (std::size_t d = 0; d < specs.size(); ++d) {
        auto det = models::train::MakeClassifier(specs[d].second);
        const auto tf = Clock::now();
        det->Fit(train.X, train.rows(), kDetectorFeatureCount, train.y, 2);
        const double fit_s = Since(tf);
        auto& row = r.detectors[d];
        std::size_t tp = 0, fp = 0, fn = 0;
        std::vector<double> acc(all.size());
        for (const int s : all) {
          std::size_t ok = 0;
          for (std::size_t w = 0; w < wa[static_cast<std::size_t>(s)].size(); ++w) {
            const bool flagged =
                DetectUnknown(*det, wa[static_cast<std::size_t>(s)][w], wk[static_cast<std::size_t>(s)][w], db).unknown;
            const bool truth = s == h;
            ok += flagged == truth ? 1 : 0;
            tp += flagged && truth ? 1 : 0;
            fp += flagged && !truth ? 1 : 0;
            fn += !flagged && truth ? 1 : 0;
          }
          acc[static_cast<std::size_t>(s)] =
              100.0 * static_cast<double>(ok) / static_cast<double>(wa[static_cast<std::size_t>(s)].size());
        }
        row.rotation_heldout_accuracy[static_cast<std::size_t>(h)] = acc[static_cast<std::size_t>(h)];
        if (h == unknown) {
          row.accuracy_per_surface = acc;
          double known_mean = 0.0;
          for (const int s : known) known_mean += acc[static_cast<std::size_t>(s)];
          known_mean /= static_cast<double>(known.size());
          row.balanced_accuracy = 0.5 * (acc[static_cast<std::size_t>(h)] + known_mean);
          row.f_score = tp ? 200.0 * static_cast<double>(tp) / static_cast<double>(2 * tp + fp + fn) : 0.0;
          row.fit_s = fit_s;
        }
        if (o.progress) o.progress("detectors (held-out surface x model)", ++step, steps);
      }
    }
    // Best by balanced accuracy with the designated unknown held out; its accuracy by direction.
    std::size_t best = 0;
    for (std::size_t d = 1; d < r.detectors.size(); ++d)
      if (r.detectors[d].balanced_accuracy > r.detectors[best].balanced_accuracy) best = d;
    r.best_detector = r.detectors[best].name;
    const SurfaceDatabase db = known_db;
    DetectorWindowConfig wo = o.windows;
    wo.seed = o.seed * 1000 + static_cast<std::uint64_t>(unknown);
    const DetectorDataset train = BuildDetectorDataset(det_legs, db, known, wo);
    auto det = models::train::MakeClassifier(specs[best].second);
    det->Fit(train.X, train.rows(), kDetectorFeatureCount, train.y, 2);
    core::SplitMix64 rng(o.seed * 104729);
    constexpr std::size_t kPerBin = 8;
    for (const int s : all) {
      std::array<double, 72> by{};
      for (std::size_t b = 0; b < 72; ++b) {
        std::vector<EnergyLeg> legs;
        for (const auto& l : test_legs[static_cast<std::size_t>(s)])
          if (models::DirectionBin(l.direction_deg) == b) legs.push_back(l);
        if (legs.empty()) {
          by[b] = std::nan("");
          continue;
        }
        std::size_t ok = 0;
        std::vector<double> a, k;
        for (std::size_t w = 0; w < kPerBin; ++w) {
          SampleWindow(legs, std::min<std::size_t>(wo.window, legs.front().ke.size()), 1, rng, a, k);
          ok += DetectUnknown(*det, a, k, db).unknown == (s == unknown) ? 1 : 0;
        }
        by[b] = 100.0 * static_cast<double>(ok) / static_cast<double>(kPerBin);
      }
      r.detection_by_direction.push_back(by);
    }
  }

  // ---- Identification
  if (RunsStudy(o.studies, "identification")) {
    const double speed = o.identification_speed_m_s;
    const std::size_t max_dirs = std::max<std::size_t>(3, o.max_identification_directions);
    // The direction order, chosen greedily by MAPE on each known surface (detector sessions against
    // the model sessions' sweep), keeping the order best on average over the known surfaces.
    std::vector<std::vector<double>> orders;
    const std::size_t sel_samples = Frames(o.identification_width_s, rate);
    for (const int s : known) {
      std::vector<double> ia, ik, ra, rk;
      std::vector<double> every;
      for (std::size_t b = 0; b < models::kDirectionBins; ++b) every.push_back(5.0 * static_cast<double>(b));
      IdentificationSamples(det_legs[static_cast<std::size_t>(s)], speed, every, sel_samples, ia, ik);
      PoolLegs(model_legs[static_cast<std::size_t>(s)], ra, rk);
      std::vector<models::IdentificationStep> steps(max_dirs);
      auto n = models::SelectIdentificationDirections(ia, ik, ra, rk, max_dirs, steps);
      if (!n)
        throw std::invalid_argument(
            fmt::format("identification on {}: {}", r.surfaces[static_cast<std::size_t>(s)], n.error().message));
      std::vector<double> order;
      std::array<bool, models::kDirectionBins> have{};
      for (std::size_t k = 0; k < *n; ++k)
        for (std::size_t b = 0; b < models::kDirectionBins; ++b)
          if (steps[k].chosen[b] && !have[b]) {
            have[b] = true;
            order.push_back(5.0 * static_cast<double>(b));
          }
      orders.push_back(order);
    }
    double best = std::numeric_limits<double>::infinity();
    const std::size_t at = std::min(o.identification_directions, max_dirs);
    for (const auto& order : orders) {
      double e = 0.0;
      for (const int s : known)
        e += IdentifiedMape(det_legs[static_cast<std::size_t>(s)], speed,
                            std::span(order).first(std::min(at, order.size())), sel_samples);
      if (e < best) {
        best = e;
        r.direction_order_deg = order;
      }
    }
    const auto& order = r.direction_order_deg;
    {
      std::vector<double> every;
      for (std::size_t b = 0; b < models::kDirectionBins; ++b) every.push_back(5.0 * static_cast<double>(b));
      const auto floor = [&](int s, int t) {
        const auto legs = TrialLegs(test_legs[static_cast<std::size_t>(s)], t);
        std::vector<double> a, k;
        PoolLegs(legs, a, k);
        auto m = models::FitHarmonicSurfaceModel(a, k);
        return m ? models::detail::BinMape(*m, models::detail::MeansPerBin(a, k)) : std::nan("");
      };
      for (const int t : o.test_trials) {
        r.identification_floor_mape += floor(unknown, t) / static_cast<double>(o.test_trials.size());
        for (const int s : known)
          r.identification_floor_mape_known += floor(s, t) / static_cast<double>(o.test_trials.size() * known.size());
      }
    }
    for (const double w : o.identification_widths_s) {
      std::vector<double> row, row_known;
      for (std::size_t n = 3; n <= std::min(max_dirs, order.size()); ++n) {
        double e = 0.0, ek = 0.0;
        for (const int t : o.test_trials) {
          e += IdentifiedMape(TrialLegs(test_legs[static_cast<std::size_t>(unknown)], t), speed,
                              std::span(order).first(n), Frames(w, rate));
          for (const int s : known)
            ek += IdentifiedMape(TrialLegs(test_legs[static_cast<std::size_t>(s)], t), speed, std::span(order).first(n),
                                 Frames(w, rate));
        }
        row.push_back(e / static_cast<double>(o.test_trials.size()));
        row_known.push_back(ek / static_cast<double>(o.test_trials.size() * known.size()));
      }
      r.identification_mape.push_back(row);
      r.identification_mape_known.push_back(row_known);
      if (o.progress)
        o.progress("identification study", r.identification_mape.size(), o.identification_widths_s.size());
    }

    // Classification of all five surfaces: the unknown's model measured on the model sessions, or
    // identified on the spot (published setting) in each test session; the legs the identification
    // used are not scored.
    const std::size_t n_id = std::min(at, order.size());
    const std::span<const double> id_dirs = std::span(order).first(n_id);
    const std::size_t id_samples = Frames(o.identification_width_s, rate);
    WheelEnergyResults::IdentifiedRow measured{"unknown surface measured (full sweeps, model sessions)", {}, 0};
    WheelEnergyResults::IdentifiedRow identified{
        fmt::format("unknown surface identified on the spot ({} directions x {} s)", n_id, o.identification_width_s),
        {},
        0};
    std::vector<Score> sm(all.size()), si(all.size());
    for (const int t : o.test_trials) {
      SurfaceDatabase db_id = known_db;
      std::vector<double> a, k;
      const auto grass = TrialLegs(test_legs[static_cast<std::size_t>(unknown)], t);
      IdentificationSamples(grass, speed, id_dirs, id_samples, a, k);
      auto id = FitSurfaceEntry(r.surfaces[static_cast<std::size_t>(unknown)], a, k, {}, "identified");
      ApplySpreadPrior(id, known_db);
      db_id.Upsert(id);
      for (const int s : all) {
        std::vector<Sequence> seqs;
        for (const auto& l : TrialLegs(test_legs[static_cast<std::size_t>(s)], t)) {
          const bool used = s == unknown && std::fabs(l.speed_m_s - speed) < 1e-9 &&
                            std::any_of(id_dirs.begin(), id_dirs.end(), [&](double d) {
                              return models::DirectionBin(d) == models::DirectionBin(l.direction_deg);
                            });
          if (!used) seqs.push_back(FromLeg(l));
        }
        const Score x = Classify(r.database, r.memory_coefficient, seqs, IndexOf(r.database));
        const Score y = Classify(db_id, r.memory_coefficient, seqs, IndexOf(db_id));
        sm[static_cast<std::size_t>(s)].correct += x.correct;
        sm[static_cast<std::size_t>(s)].scored += x.scored;
        si[static_cast<std::size_t>(s)].correct += y.correct;
        si[static_cast<std::size_t>(s)].scored += y.scored;
      }
    }
    for (const int s : all) {
      measured.accuracy_per_surface.push_back(sm[static_cast<std::size_t>(s)].Accuracy());
      identified.accuracy_per_surface.push_back(si[static_cast<std::size_t>(s)].Accuracy());
    }
    measured.accuracy =
        std::accumulate(measured.accuracy_per_surface.begin(), measured.accuracy_per_surface.end(), 0.0) /
        static_cast<double>(all.size());
    identified.accuracy =
        std::accumulate(identified.accuracy_per_surface.begin(), identified.accuracy_per_surface.end(), 0.0) /
        static_cast<double>(all.size());
    r.identified = {measured, identified};
  }
  r.total_s = Since(t0);
  return r;
}

}  // namespace underfoot::pipelines

namespace underfoot::pipelines {
std::vector<WheelEnergyFrontEndConfig> DefaultFrontEndAblations() {
  auto published = OmniWheelFrontEndConfig();
  published.compensate_viscous_friction = false;
  auto raw = OmniWheelFrontEndConfig();
  raw.use_filter = false;
  return {published, raw};
}
}  // namespace underfoot::pipelines
