// The C++ side of bench/compare_wheel_energy.py (issue 5): the wheel-energy front end (three
// motor Kalman filters + K_e per frame), the membership classifier step, and the unknown-surface
// detectors, each timed on data the script's numpy / scikit-learn / xgboost peer reads too.
//
//   underfoot_wheel_energy_bench_driver models
//       prints {"models": [...]}: the detector models this build has (the script skips the others).
//   underfoot_wheel_energy_bench_driver data --out-dir D [--model-trials 0,1,2] [--detector-trials 3,4]
//       [--test-trials 5,6] [--windows-per-class 500] [--test-windows-per-class 300]
//       [--unknown-windows-per-model 150] [--frames-surface 0] [--frames-legs 216] [--memory 0.1]
//       [--repeats 5] [--threads 2] [--seed 1]
//   underfoot_wheel_energy_bench_driver detectors --train D/detector_train.csv --test D/detector_test.csv
//       [--models mlp,logistic_regression,decision_tree,decision_tree_exact,random_forest,xgboost]
//       [--repeats 3] [--latency-calls 20000] [--threads 2] [--mlp-epochs 200] [--trees 100]
//       [--xgb-rounds 100] [--predictions P.csv]
//
// data: simulates sweeps with sim::OmniWheelSimulator through pipelines::SimulateSweeps (the
// default front end, pipelines::OmniWheelFrontEndConfig), as pipelines::RunWheelEnergyStudies
// does: the surface database (BuildSurfaceDatabase) of the four known surfaces on the model trials,
// the detector training set (BuildDetectorDataset) on the detector trials, and a test set on the
// test trials (BuildDetectorDataset again, plus windows of the unknown surface against every known
// model, label 1). Writes into D:
//   frames.csv       the raw frames of --frames-legs legs of one sweep (surface --frames-surface, the
//                    first test trial): leg, reset (1 = first frame of a leg: the filters restart, as
//                    ProcessRun), I0..I2, w0..w2, sp0..sp2 (set-points), vx, vy; %.17g, so the
//                    script reads the very doubles the driver used;
//   frontend_cpp.csv per frame the driver's K_e, alpha and moving flag;
//   frontend.json    the front-end configuration and the filter's discretised matrices (Ad, Bd, Q,
//                    R, P0), for the record (the peer discretises on its own);
//   database.json    the known surfaces' harmonic models (A0..A2, basis, sigma) and the memory a;
//   membership_cpp.csv per moving frame of frames.csv: the memory m (4 values) and the label of
//                    SurfaceMembershipClassifier::Step, its memory restarted at every leg;
//   detector_train.csv, detector_test.csv: model_surface, data_surface, directions, label, then
//                    the four DetectorFeatures.
// and prints one JSON object: the timings (front end ns/frame, membership ns/step) and the data's
// sizes. Every leg starts from reset, so each leg is timed on its own in each of --repeats passes:
// "best" is the sum of the per-leg minima over the passes, "best_pass" / "median" are over whole
// passes.
//
// detectors: reads the two CSVs, and for each model fits (--repeats times, median fit time) through
// models::train::MakeClassifier, the accuracy on the test rows, and single-window predict latency:
// Classifier::PredictProba on one row of the 4 features (the call DetectUnknown makes per known
// surface), --latency-calls calls cycling through the test rows, each timed with steady_clock
// (median, p99; the clock's own cost is clock_overhead_ns, included), and a plain loop without
// clocks (loop_mean_us). --predictions writes P(label 1) of every test row for every model.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"
#include "underfoot/pipelines/wheel_energy_core.hpp"
#include "underfoot/sim/omni_wheel_sim.hpp"

namespace {

namespace fs = std::filesystem;
namespace pl = underfoot::pipelines;
namespace mt = underfoot::models::train;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }
double Nanoseconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::nano>(b - a).count();
}

template <class T>
void KeepAlive(const T& v) {
  asm volatile("" : : "g"(&v) : "memory");
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

struct Args {
  std::vector<std::pair<std::string, std::string>> kv;
  [[nodiscard]] std::string Get(const std::string& key, const std::string& fallback) const {
    for (const auto& [k, v] : kv)
      if (k == key) return v;
    return fallback;
  }
  [[nodiscard]] std::size_t Size(const std::string& key, std::size_t fallback) const {
    const std::string v = Get(key, "");
    return v.empty() ? fallback : static_cast<std::size_t>(std::stoull(v));
  }
  [[nodiscard]] double Number(const std::string& key, double fallback) const {
    const std::string v = Get(key, "");
    return v.empty() ? fallback : std::stod(v);
  }
  [[nodiscard]] std::vector<int> Ints(const std::string& key, const std::vector<int>& fallback) const {
    const std::string v = Get(key, "");
    if (v.empty()) return fallback;
    std::vector<int> out;
    std::stringstream ss(v);
    for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stoi(item));
    return out;
  }
};

Args ParseArgs(int argc, char** argv, int first) {
  Args a;
  for (int i = first; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag.rfind("--", 0) != 0 || i + 1 >= argc)
      throw std::invalid_argument("bad argument " + flag + " (flags take a value)");
    a.kv.emplace_back(flag.substr(2), argv[i + 1]);
  }
  return a;
}

// ---------------------------------------------------------------- CSV
std::string G17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void WriteDetectorCsv(const fs::path& path, const pl::DetectorDataset& d) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
  out << "model_surface,data_surface,directions,label";
  for (const auto& n : pl::DetectorFeatureNames()) out << ',' << n;
  out << '\n';
  for (std::size_t r = 0; r < d.rows(); ++r) {
    out << d.model_surface[r] << ',' << d.data_surface[r] << ',' << d.directions[r] << ',' << d.y[r];
    for (std::size_t j = 0; j < pl::kDetectorFeatureCount; ++j)
      out << ',' << G17(d.X[r * pl::kDetectorFeatureCount + j]);
    out << '\n';
  }
}

struct Table {
  std::vector<double> x;  // rows x kDetectorFeatureCount
  std::vector<std::int32_t> y;
  [[nodiscard]] std::size_t rows() const { return y.size(); }
};

Table ReadDetectorCsv(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path.string() + ": cannot open");
  std::string line;
  std::getline(in, line);
  Table t;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string cell;
    std::vector<std::string> cells;
    while (std::getline(ss, cell, ',')) cells.push_back(cell);
    if (cells.size() != 4 + pl::kDetectorFeatureCount) throw std::runtime_error(path.string() + ": bad row " + line);
    t.y.push_back(static_cast<std::int32_t>(std::stoi(cells[3])));
    for (std::size_t j = 0; j < pl::kDetectorFeatureCount; ++j) t.x.push_back(std::stod(cells[4 + j]));
  }
  return t;
}

json MatrixJson(const double* a, std::size_t rows, std::size_t cols) {
  json m = json::array();
  for (std::size_t i = 0; i < rows; ++i) {
    json row = json::array();
    for (std::size_t j = 0; j < cols; ++j) row.push_back(a[i * cols + j]);
    m.push_back(row);
  }
  return m;
}

// ---------------------------------------------------------------- data
int Data(const Args& a) {
  const fs::path dir = a.Get("out-dir", "");
  if (dir.empty()) throw std::invalid_argument("data needs --out-dir");
  fs::create_directories(dir);
  const auto model_trials = a.Ints("model-trials", {0, 1, 2});
  const auto detector_trials = a.Ints("detector-trials", {3, 4});
  const auto test_trials = a.Ints("test-trials", {5, 6});
  const std::size_t repeats = std::max<std::size_t>(1, a.Size("repeats", 5));
  const std::size_t threads = a.Size("threads", 2);
  const std::uint64_t seed = a.Size("seed", 1);
  const double memory = a.Number("memory", 0.1);
  const int frames_surface = static_cast<int>(a.Size("frames-surface", 0));
  const std::size_t frames_legs = a.Size("frames-legs", 216);

  const int unknown = underfoot::sim::kOmniWheelUnknownSurface;
  std::vector<int> all(underfoot::sim::kOmniWheelSurfaces.size()), known;
  std::iota(all.begin(), all.end(), 0);
  for (const int s : all)
    if (s != unknown) known.push_back(s);

  pl::WheelEnergyDataOptions data;
  data.threads = threads;
  const auto t_sim = Clock::now();
  const auto model_legs = pl::SimulateSweeps(known, model_trials, data, "model");
  const auto det_legs = pl::SimulateSweeps(known, detector_trials, data, "detector");
  const auto test_legs = pl::SimulateSweeps(all, test_trials, data, "test");
  const double simulate_s = Seconds(t_sim);

  // ---- Detector data, as RunWheelEnergyStudies: database on the model trials, training windows on
  // the detector trials, test windows on the test trials (plus the unknown surface).
  const pl::SurfaceDatabase db = pl::BuildSurfaceDatabase(model_legs, known);
  pl::DetectorWindowConfig wo;
  wo.windows_per_class = a.Size("windows-per-class", 500);
  wo.seed = seed * 1000 + static_cast<std::uint64_t>(unknown);
  const pl::DetectorDataset train = pl::BuildDetectorDataset(det_legs, db, known, wo);
  pl::DetectorWindowConfig wt = wo;
  wt.windows_per_class = a.Size("test-windows-per-class", 300);
  wt.seed = seed * 7919 + static_cast<std::uint64_t>(unknown);
  pl::DetectorDataset test = pl::BuildDetectorDataset(test_legs, db, known, wt);
  {
    underfoot::core::SplitMix64 rng(seed * 104729);
    const std::size_t per_model = a.Size("unknown-windows-per-model", 150);
    std::vector<double> wa, wk;
    for (std::size_t m = 0; m < db.surfaces.size(); ++m)
      for (std::size_t w = 0; w < per_model; ++w) {
        const std::size_t dirs = wt.min_directions + rng.UniformIndex(wt.max_directions - wt.min_directions + 1);
        pl::SampleWindow(test_legs[static_cast<std::size_t>(unknown)], wt.window, dirs, rng, wa, wk);
        const auto x = pl::DetectorFeatures(wa, wk, db.surfaces[m]);
        test.X.insert(test.X.end(), x.begin(), x.end());
        test.y.push_back(pl::kDetectorDifferent);
        test.model_surface.push_back(known[m]);
        test.data_surface.push_back(unknown);
        test.directions.push_back(static_cast<int>(dirs));
      }
  }
  WriteDetectorCsv(dir / "detector_train.csv", train);
  WriteDetectorCsv(dir / "detector_test.csv", test);

  // ---- Frames of one sweep (raw drive frames), through the front end.
  const underfoot::sim::OmniWheelSimulator sim(data.sim);
  const auto runs = sim.LinearSweep(frames_surface, data.leg_duration_s, test_trials.front());
  std::vector<pl::WheelEnergyFrame> frames;
  std::vector<char> reset;
  std::vector<std::size_t> leg_of;
  for (std::size_t k = 0; k < runs.size() && k < frames_legs; ++k)
    for (std::size_t i = 0; i < runs[k].samples.size(); ++i) {
      frames.push_back(pl::FrameOf(runs[k].samples[i]));
      reset.push_back(i == 0 ? 1 : 0);
      leg_of.push_back(k);
    }
  {
    std::ofstream out(dir / "frames.csv");
    out << "leg,reset,I0,I1,I2,w0,w1,w2,sp0,sp1,sp2,vx,vy\n";
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto& f = frames[i];
      out << leg_of[i] << ',' << int{reset[i]};
      for (const double v : f.current_a) out << ',' << G17(v);
      for (const double v : f.speed_rad_s) out << ',' << G17(v);
      for (const double v : f.setpoint_rad_s) out << ',' << G17(v);
      out << ',' << G17(f.set_vx_m_s) << ',' << G17(f.set_vy_m_s) << '\n';
    }
  }
  // Read the frames back from the CSV text, so the timed run sees exactly the peer's doubles (%.17g
  // round-trips; checked).
  {
    std::ifstream in(dir / "frames.csv");
    std::string line;
    std::getline(in, line);
    for (std::size_t i = 0; i < frames.size(); ++i) {
      std::getline(in, line);
      std::stringstream ss(line);
      std::string cell;
      std::vector<double> v;
      while (std::getline(ss, cell, ',')) v.push_back(std::stod(cell));
      pl::WheelEnergyFrame f;
      for (std::size_t m = 0; m < 3; ++m) {
        f.current_a[m] = v[2 + m];
        f.speed_rad_s[m] = v[5 + m];
        f.setpoint_rad_s[m] = v[8 + m];
      }
      f.set_vx_m_s = v[11];
      f.set_vy_m_s = v[12];
      if (f.current_a != frames[i].current_a || f.speed_rad_s != frames[i].speed_rad_s ||
          f.setpoint_rad_s != frames[i].setpoint_rad_s || f.set_vx_m_s != frames[i].set_vx_m_s)
        throw std::runtime_error("frames.csv does not round-trip");
    }
  }

  const pl::WheelEnergyFrontEndConfig cfg = pl::OmniWheelFrontEndConfig();
  pl::WheelEnergyFrontEnd fe(cfg);
  std::vector<pl::EnergySample> samples(frames.size());
  // Every leg starts from reset, so legs are independent runs: each leg is timed on its own in
  // every pass, and "best" sums the per-leg minima over the passes (a leg of 78 frames takes tens
  // of microseconds, so a pass interrupted by another process does not spoil the whole figure).
  std::vector<std::size_t> leg_start;
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (reset[i]) leg_start.push_back(i);
  leg_start.push_back(frames.size());
  const auto time_legs = [&](const std::vector<std::size_t>& starts, auto&& run_block, std::size_t n_items) {
    const std::size_t legs = starts.size() - 1;
    std::vector<double> best_leg(legs, 1e300), pass_ns;
    for (std::size_t rep = 0; rep < repeats; ++rep) {
      double total = 0.0;
      for (std::size_t l = 0; l < legs; ++l) {
        const auto t0 = Clock::now();
        run_block(starts[l], starts[l + 1]);
        const double ns = Nanoseconds(t0, Clock::now());
        best_leg[l] = std::min(best_leg[l], ns);
        total += ns;
      }
      pass_ns.push_back(total / static_cast<double>(n_items));
    }
    const double best = std::accumulate(best_leg.begin(), best_leg.end(), 0.0) / static_cast<double>(n_items);
    return json{{"best", best},
                {"best_pass", *std::min_element(pass_ns.begin(), pass_ns.end())},
                {"median", Median(pass_ns)},
                {"all", pass_ns}};
  };
  const json fe_timing = time_legs(
      leg_start,
      [&](std::size_t b, std::size_t e) {
        fe.Reset();
        for (std::size_t i = b; i < e; ++i) samples[i] = fe.Step(frames[i]);
        KeepAlive(samples);
      },
      frames.size());
  {
    std::ofstream out(dir / "frontend_cpp.csv");
    out << "ke,alpha_deg,moving\n";
    for (const auto& s : samples) out << G17(s.ke) << ',' << G17(s.alpha_deg) << ',' << (s.moving ? 1 : 0) << '\n';
  }
  {
    const auto filter = underfoot::core::MotorKalmanFilter<double>::Make(cfg.kalman);
    if (!filter) throw std::runtime_error(filter.error().message);
    const auto& m = cfg.kalman.motor;
    json j = pl::ToJson(cfg);
    j["discretised"] = {{"Ad", MatrixJson(filter->Ad().a.data(), 3, 3)},
                        {"Bd", MatrixJson(filter->Bd().a.data(), 3, 1)},
                        {"P0", MatrixJson(filter->InitialCovariance().a.data(), 3, 3)}};
    j["torque_constant"] = m.TorqueConstant();
    std::ofstream(dir / "frontend.json") << j.dump(1) << '\n';
  }

  // ---- Membership classifier over the moving frames, memory restarted at every leg.
  using Membership = underfoot::models::SurfaceMembershipClassifier<underfoot::models::HarmonicSurfaceModel, 5>;
  std::vector<underfoot::models::HarmonicSurfaceModel> models;
  std::vector<double> sigmas;
  json dbj = {{"memory_coefficient", memory}, {"surfaces", json::array()}};
  for (const auto& s : db.surfaces) {
    models.push_back(s.model);
    sigmas.push_back(s.sigma);
    dbj["surfaces"].push_back({{"name", s.name},
                               {"amplitude", s.model.amplitude},
                               {"order1", s.model.basis.order1},
                               {"phase1_degrees", s.model.basis.phase1_degrees},
                               {"order2", s.model.basis.order2},
                               {"phase2_degrees", s.model.basis.phase2_degrees},
                               {"sigma", s.sigma}});
  }
  std::ofstream(dir / "database.json") << dbj.dump(1) << '\n';
  auto made = Membership::Make(models, sigmas, {.alpha = memory});
  if (!made) throw std::runtime_error(made.error().message);
  Membership clf = *made;
  std::vector<double> ke, alpha;
  std::vector<char> restart;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].moving) continue;
    restart.push_back(ke.empty() || leg_of[i] != leg_of[i - 1] || !samples[i - 1].moving ? 1 : 0);
    ke.push_back(samples[i].ke);
    alpha.push_back(samples[i].alpha_deg);
  }
  const std::size_t ns = db.surfaces.size();
  std::vector<double> mem(ke.size() * ns);
  std::vector<std::int32_t> label(ke.size());
  std::vector<std::size_t> seq_start;
  for (std::size_t i = 0; i < ke.size(); ++i)
    if (restart[i]) seq_start.push_back(i);
  seq_start.push_back(ke.size());
  const json mem_timing = time_legs(
      seq_start,
      [&](std::size_t b, std::size_t e) {
        clf.Reset();
        for (std::size_t i = b; i < e; ++i)
          label[i] = clf.Step(ke[i], alpha[i], std::span<double>(mem.data() + i * ns, ns));
        KeepAlive(mem);
      },
      ke.size());
  {
    std::ofstream out(dir / "membership_cpp.csv");
    out << "restart";
    for (std::size_t s = 0; s < ns; ++s) out << ",m" << s;
    out << ",label\n";
    for (std::size_t i = 0; i < ke.size(); ++i) {
      out << int{restart[i]};
      for (std::size_t s = 0; s < ns; ++s) out << ',' << G17(mem[i * ns + s]);
      out << ',' << label[i] << '\n';
    }
  }

  json out = {
      {"compiler", __VERSION__},
      {"simulate_s", simulate_s},
      {"threads", threads},
      {"model_trials", model_trials},
      {"detector_trials", detector_trials},
      {"test_trials", test_trials},
      {"known_surfaces", db.Names()},
      {"unknown_surface", std::string(underfoot::sim::kOmniWheelSurfaces[static_cast<std::size_t>(unknown)])},
      {"detector_train_rows", train.rows()},
      {"detector_test_rows", test.rows()},
      {"window", wo.window},
      {"frames", frames.size()},
      {"frames_legs", std::min(frames_legs, runs.size())},
      {"frames_surface", std::string(underfoot::sim::kOmniWheelSurfaces[static_cast<std::size_t>(frames_surface)])},
      {"frames_trial", test_trials.front()},
      {"moving_frames", ke.size()},
      {"repeats", repeats},
      {"frontend_ns_per_frame", fe_timing},
      {"membership_ns_per_step", mem_timing}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ---------------------------------------------------------------- detectors
/// Whether the alternative T is one of ModelSpec's (a model this build has).
template <class T, class V>
struct InVariant;
template <class T, class... Ts>
struct InVariant<T, std::variant<Ts...>> : std::bool_constant<(std::is_same_v<T, Ts> || ...)> {};
template <class T>
inline constexpr bool kHasModel = InVariant<T, mt::ModelSpec>::value;

template <class T>
void AddSpec(std::vector<std::pair<std::string, mt::ModelSpec>>& s, const char* name, const T& params) {
  if constexpr (kHasModel<T>) s.emplace_back(name, params);
}

/// The detector models this build's ModelSpec holds, by the name the script uses.
std::vector<std::pair<std::string, mt::ModelSpec>> Specs(const Args& a) {
  const std::size_t threads = a.Size("threads", 2);
  std::vector<std::pair<std::string, mt::ModelSpec>> s;
  mt::MlpParams mlp;
  mlp.epochs = a.Size("mlp-epochs", mlp.epochs);
  AddSpec(s, "mlp", mlp);
  AddSpec(s, "logistic_regression", mt::LogisticRegressionParams{});
  AddSpec(s, "decision_tree", mt::DecisionTreeParams{});
  mt::DecisionTreeParams exact;
  exact.max_bins = 0;
  AddSpec(s, "decision_tree_exact", exact);
  mt::RandomForestParams rf;
  rf.num_trees = a.Size("trees", 100);
  rf.seed = 1;
  rf.threads = threads;
  AddSpec(s, "random_forest", rf);
  mt::XgboostParams xgb;
  xgb.num_rounds = a.Size("xgb-rounds", xgb.num_rounds);
  AddSpec(s, "xgboost", xgb);
  return s;
}

json SpecJson(const mt::ModelSpec& spec) {
  return std::visit(
      [](const auto& p) -> json {
        using P = std::decay_t<decltype(p)>;
        if constexpr (std::is_same_v<P, mt::MlpParams>)
          return {{"hidden", p.hidden},
                  {"dropout", p.dropout},
                  {"learning_rate", p.learning_rate},
                  {"beta1", p.beta1},
                  {"beta2", p.beta2},
                  {"epsilon", p.epsilon},
                  {"alpha", p.alpha},
                  {"batch_size", p.batch_size},
                  {"epochs", p.epochs},
                  {"standardize", p.standardize},
                  {"seed", p.seed}};
        else if constexpr (std::is_same_v<P, mt::LogisticRegressionParams>)
          return {{"C", p.C}, {"tolerance", p.tolerance}, {"max_iter", p.max_iter}, {"standardize", p.standardize}};
        else if constexpr (std::is_same_v<P, mt::DecisionTreeParams>)
          return {{"max_depth", p.max_depth},
                  {"min_samples_split", p.min_samples_split},
                  {"min_samples_leaf", p.min_samples_leaf},
                  {"max_bins", p.max_bins},
                  {"seed", p.seed}};
        else if constexpr (std::is_same_v<P, mt::RandomForestParams>)
          return {{"num_trees", p.num_trees}, {"max_depth", p.max_depth}, {"max_features", p.max_features},
                  {"bootstrap", p.bootstrap}, {"seed", p.seed},           {"threads", p.threads},
                  {"max_bins", p.max_bins}};
        else if constexpr (std::is_same_v<P, mt::XgboostParams>) {
          json j = json::object();
          for (const auto& [k, v] : mt::XgboostBoosterParams(p, 2)) j[k] = v;
          j["num_rounds"] = p.num_rounds;
          return j;
        } else
          return json::object();
      },
      spec);
}

double ClockOverheadNs() {
  std::vector<double> ns(10000);
  for (double& v : ns) {
    const auto t0 = Clock::now();
    const auto t1 = Clock::now();
    v = Nanoseconds(t0, t1);
  }
  return Median(ns);
}

int Detectors(const Args& a) {
  const Table train = ReadDetectorCsv(a.Get("train", ""));
  const Table test = ReadDetectorCsv(a.Get("test", ""));
  const std::size_t repeats = std::max<std::size_t>(1, a.Size("repeats", 3));
  const std::size_t calls = std::max<std::size_t>(1, a.Size("latency-calls", 20000));
  std::vector<std::string> wanted;
  {
    std::stringstream ss(
        a.Get("models", "mlp,logistic_regression,decision_tree,decision_tree_exact,random_forest,xgboost"));
    for (std::string m; std::getline(ss, m, ',');) wanted.push_back(m);
  }
  const auto specs = Specs(a);
  const std::size_t dim = pl::kDetectorFeatureCount;
  json out = {{"train_rows", train.rows()}, {"test_rows", test.rows()}, {"dim", dim},
              {"repeats", repeats},         {"latency_calls", calls},   {"clock_overhead_ns", ClockOverheadNs()},
              {"compiler", __VERSION__},    {"models", json::object()}};
  std::vector<std::pair<std::string, std::vector<double>>> predictions;
  for (const auto& name : wanted) {
    const auto it = std::find_if(specs.begin(), specs.end(), [&](const auto& p) { return p.first == name; });
    if (it == specs.end()) {
      out["models"][name] = {{"skipped", "not in this build"}};
      continue;
    }
    std::vector<double> fit_s, fit_cpu_s;
    std::unique_ptr<mt::Classifier> clf;
    for (std::size_t rep = 0; rep < repeats; ++rep) {
      auto c = mt::MakeClassifier(it->second);
      const auto t0 = Clock::now();
      const std::clock_t cpu0 = std::clock();
      c->Fit(train.x, train.rows(), dim, train.y, 2);
      fit_s.push_back(Seconds(t0));
      fit_cpu_s.push_back(static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC);
      if (rep == 0) clf = std::move(c);
    }
    std::array<double, 2> p{};
    std::size_t correct = 0;
    std::vector<double> p1(test.rows());
    for (std::size_t r = 0; r < test.rows(); ++r) {
      const std::int32_t l = clf->PredictProba(std::span<const double>(test.x.data() + r * dim, dim), p);
      correct += l == test.y[r] ? 1 : 0;
      p1[r] = p[1];
    }
    predictions.emplace_back(name, p1);
    // Latency: one window's features per call, cycling through the test rows.
    for (std::size_t i = 0; i < std::min<std::size_t>(100, calls); ++i)
      clf->PredictProba(std::span<const double>(test.x.data() + (i % test.rows()) * dim, dim), p);
    std::vector<double> ns(calls);
    for (std::size_t i = 0; i < calls; ++i) {
      const std::span<const double> x(test.x.data() + (i % test.rows()) * dim, dim);
      const auto t0 = Clock::now();
      clf->PredictProba(x, p);
      KeepAlive(p);
      ns[i] = Nanoseconds(t0, Clock::now());
    }
    const auto t_loop = Clock::now();
    double sink = 0.0;
    for (std::size_t i = 0; i < calls; ++i) {
      clf->PredictProba(std::span<const double>(test.x.data() + (i % test.rows()) * dim, dim), p);
      sink += p[1];
    }
    const double loop_us = Nanoseconds(t_loop, Clock::now()) * 1e-3 / static_cast<double>(calls);
    KeepAlive(sink);
    std::vector<double> sorted = ns;
    std::sort(sorted.begin(), sorted.end());
    const auto p99 = sorted[static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(calls))) - 1];
    json diagnostics = json::object();
    if (const auto* mlp = dynamic_cast<const mt::MlpClassifier*>(clf.get())) {
      // Subnormal parameters make every multiply with them slow on x86 (microcode assists).
      std::size_t params = 0, subnormal = 0;
      for (const auto* layers : {&mlp->model().net.weights, &mlp->model().net.biases})
        for (const auto& layer : *layers)
          for (const double w : layer) {
            ++params;
            subnormal += std::fpclassify(w) == FP_SUBNORMAL ? 1 : 0;
          }
      diagnostics = {
          {"parameters", params}, {"subnormal_parameters", subnormal}, {"final_loss", mlp->model().final_loss}};
    }
    out["models"][name] = {{"kind", std::string(clf->Kind())},
                           {"diagnostics", diagnostics},
                           {"params", SpecJson(it->second)},
                           {"fit_s", fit_s},
                           {"fit_cpu_s", fit_cpu_s},
                           {"median_fit_s", Median(fit_s)},
                           {"accuracy", static_cast<double>(correct) / static_cast<double>(test.rows())},
                           {"predict_latency",
                            {{"median_us", Median(ns) * 1e-3},
                             {"p99_us", p99 * 1e-3},
                             {"min_us", sorted.front() * 1e-3},
                             {"loop_mean_us", loop_us},
                             {"calls", calls},
                             {"call", "Classifier::PredictProba(4 features, out) (virtual, as DetectUnknown)"}}}};
  }
  const std::string pred_path = a.Get("predictions", "");
  if (!pred_path.empty()) {
    std::ofstream pf(pred_path);
    for (std::size_t m = 0; m < predictions.size(); ++m) pf << (m ? "," : "") << predictions[m].first;
    pf << '\n';
    for (std::size_t r = 0; r < test.rows(); ++r) {
      for (std::size_t m = 0; m < predictions.size(); ++m) pf << (m ? "," : "") << G17(predictions[m].second[r]);
      pf << '\n';
    }
  }
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s models | data --out-dir D [...] | detectors --train T.csv --test S.csv [...]\n",
                 argv[0]);
    return 2;
  }
  try {
    const std::string cmd = argv[1];
    const Args a = ParseArgs(argc, argv, 2);
    if (cmd == "models") {
      json names = json::array();
      for (const auto& [n, s] : Specs(a)) names.push_back(n);
      std::printf("%s\n", json{{"models", names}}.dump().c_str());
      return 0;
    }
    if (cmd == "data") return Data(a);
    if (cmd == "detectors") return Detectors(a);
    std::fprintf(stderr, "unknown command %s\n", cmd.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
