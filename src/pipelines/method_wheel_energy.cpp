// The wheel-energy method as a recipe (recipes/wheel_energy.toml, docs/wheel_energy.md): the omni-wheel
// simulator's sessions, the energy front end and the study blocks; with a recorded dataset
// (BorealTC), the energy classifier adapted to a skid-steer robot (docs/wheel_energy_borealtc.md).
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <stdexcept>

#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"
#include "underfoot/pipelines/wheel_energy_borealtc.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"

namespace underfoot::pipelines {
namespace {

constexpr std::array<std::string_view, 3> kStudyBlocks = {"classifier", "detectors", "identification"};

class WheelEnergyMethod final : public Method {
 public:
  WheelEnergyMethod() { blocks_.assign(kStudyBlocks.begin(), kStudyBlocks.end()); }

  [[nodiscard]] std::string_view Name() const override { return "wheel_energy"; }
  [[nodiscard]] std::string_view Doc() const override { return "wheel_energy.md"; }
  [[nodiscard]] std::span<const std::string_view> StudyBlocks() const override { return kStudyBlocks; }

  void Describe(ConfigVisitor& v) override {
    auto& d = study_.data;
    v.Table("simulator", "the source: the seeded omni-wheel robot simulator (docs/sim_omni_wheel.md)");
    v.Seed("seed", d.sim.seed, "seeds every session of the simulator");
    v.Real("sample_rate_hz", d.sim.sample_rate_hz, 1.0, 10000.0, "the drive's frame rate");
    v.Real("leg_duration_s", d.leg_duration_s, 0.1, 1000.0, "length of each of the sweep's 216 linear legs");
    v.Real("settle_s", d.settle_s, 0.0, 1000.0, "start-up left out of each leg");

    v.Table("study", "the study blocks, the session split and their settings (docs/wheel_energy.md)");
    v.Choices("blocks", blocks_, kStudyBlocks, true,
              "the study blocks run after the surface models (identification needs classifier)");
    v.Integers("model_trials", study_.model_trials, 0, 100000, "simulator sessions that fit the surface models");
    v.Integers("detector_trials", study_.detector_trials, 0, 100000,
               "sessions that train the detectors and choose the memory coefficient");
    v.Integers("test_trials", study_.test_trials, 0, 100000, "sessions every figure is measured on");
    v.Reals("memory_candidates", study_.memory_candidates, 1e-6, 1.0,
            "memory coefficients tried (1 = no memory), chosen on the detector sessions");
    v.Count("front_end_ablations", ablations_, 0, DefaultFrontEndAblations().size(),
            "how many of the front-end ablations to run again (the published K_e, then without the Kalman filter)");
    v.Real("circle_radius_m", study_.circle_radius_m, 0.01, 100.0, "the circle path's radius");
    v.Real("square_side_m", study_.square_side_m, 0.01, 100.0, "the square path's side");
    v.Real("path_speed_m_s", study_.path_speed_m_s, 0.01, 10.0, "speed along the paths");
    v.Integer("path_laps", study_.path_laps, 1, 1000, "laps of each path");
    v.Count("detector_window", study_.windows.window, 2, 100000, "samples per detector window (60 = 2 s at 30 Hz)");
    v.Count("windows_per_class", study_.windows.windows_per_class, 1, 1000000,
            "training windows per known model and class of the detectors");
    v.Count("test_windows_per_surface", study_.test_windows_per_surface, 1, 1000000,
            "test windows per surface of the detector comparison");
    v.Reals("identification_widths_s", study_.identification_widths_s, 0.01, 100.0,
            "window width per direction of the identification study");
    v.Count("max_identification_directions", study_.max_identification_directions, 3, 72,
            "most directions of the identification study");
    v.Real("identification_speed_m_s", study_.identification_speed_m_s, 0.01, 10.0, "speed of the identification legs");
    v.Count("identification_directions", study_.identification_directions, 1, 72,
            "directions of the published identification setting");
    v.Real("identification_width_s", study_.identification_width_s, 0.01, 100.0,
           "window width of the published identification setting");
    v.Seed("seed", study_.seed, "seeds the splits, windows and detectors");

    v.Table("train", "the online model `train` writes (docs/wheel_energy_live.md): the four known surfaces");
    v.Integers("model_trials", train_.model_trials, 0, 100000, "sessions that fit the surface models");
    v.Integers("detector_trials", train_.detector_trials, 0, 100000,
               "sessions of the unknown-surface detector's windows");
    v.Count("windows_per_class", train_.windows.windows_per_class, 1, 1000000,
            "detector training windows per known model and class");
    v.Real("memory_coefficient", train_.memory_coefficient, 1e-6, 1.0,
           "the classifier's memory a (the evaluation's choice on its detector sessions)");
    v.Count("hop", train_.hop, 1, 100000, "frames between two detector decisions");

    v.Table("recorded", "with --data, a BorealTC-layout dataset (docs/wheel_energy_borealtc.md)");
    v.Counts("degrees", recorded_.degrees, 1, 12, "polynomial degrees of K_e over speed, chosen by inner CV");
    v.Reals("memory_coefficients", recorded_.memory_coefficients, 1e-6, 1.0,
            "memory coefficients tried besides 1 (no memory)");
    v.Counts("energy_windows", recorded_.energy_windows, 1, 10000, "K_e over the last N samples, candidates");
    v.Real("nominal_current", recorded_.nominal_current, 1e-9, 1e9, "I_n (A): a scale of K_e only");
    v.Real("standstill_speed", recorded_.standstill_speed, 0.0, 100.0, "m/s below which a sample is standstill");
    v.Real("speed_range", recorded_.speed_range, 1e-6, 100.0, "m/s, the polynomial's scaling");
    v.Flag("clamp_to_fitted_speeds", recorded_.clamp_to_fitted_speeds,
           "hold each terrain's model at the edges of the speeds it was fitted on");
    v.Real("clamp_quantile", recorded_.clamp_quantile, 0.0, 0.5, "the clamp's speed quantiles (0: min and max)");
    v.Real("residual_bin_width", recorded_.residual_bin_width, 1e-6, 100.0, "m/s bins of the residual spread");
    v.Count("residual_min_bin_samples", recorded_.residual_min_bin_samples, 1, 1000000,
            "bins with fewer samples do not enter sigma");
    v.Count("folds", recorded_.folds, 2, 100, "outer folds, grouped by run");
    v.Count("inner_folds", recorded_.inner_folds, 2, 100, "inner folds choosing the configuration");
    v.Seed("seed", recorded_.seed, "seeds the folds");
    v.Flag("full_grid", recorded_.full_grid, "also the outer-CV accuracy of every fixed configuration");
    v.Flag("mixed", recorded_.mixed, "classify the MIXED run when present");
  }

  MethodReport RunStudies(const MethodEnv& env) override {
    MethodReport report;
    if (!env.data.empty()) {
      report.name = "wheel_energy_borealtc";
      auto r =
          std::make_shared<BorealEnergyResult>(RunBorealEnergyStudy(env.data, recorded_, [&](std::string_view step) {
            if (env.progress) env.progress(std::string(step), 1, 1);
          }));
      report.tables = FormatBorealEnergyTables(*r);
      report.json = r->ToJson().dump(1) + "\n";
      report.write_html = [r](const std::filesystem::path& path) { WriteBorealEnergyHtml(*r, path); };
      return report;
    }
    auto options = study_;
    options.front_end_ablations.resize(ablations_);
    options.studies = env.studies.empty() ? blocks_ : env.studies;
    if (options.studies.empty()) options.studies = {"none"};  // the surface models alone
    options.threads = env.threads;
    options.progress = env.progress;
    auto r = std::make_shared<WheelEnergyResults>(RunWheelEnergyStudies(options));
    report.name = "wheel_energy";
    report.tables = FormatWheelEnergyTables(*r);
    report.json = ToJson(*r).dump(1) + "\n";
    report.write_html = [r](const std::filesystem::path& path) { WriteWheelEnergyHtml(*r, path); };
    return report;
  }

  std::string Train(const MethodEnv& env, const std::filesystem::path& out) override {
    if (!env.data.empty())
      throw std::invalid_argument("the wheel_energy recipe trains on simulated sweeps; it takes no -i or --data");
    auto o = train_;
    o.data.sim = study_.data.sim;  // [simulator]: the seed and the frame rate
    o.data.leg_duration_s = study_.data.leg_duration_s;
    o.data.settle_s = study_.data.settle_s;
    o.data.progress = env.progress;
    const auto t0 = std::chrono::steady_clock::now();
    auto model = TrainWheelEnergyModel(o);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    SaveWheelEnergyModel(out, model);
    return fmt::format(
        "wrote {}: {} known surfaces, detector {} on {} windows, memory a = {}, identification plan {} directions x "
        "{} s ({:.1f} s)\n",
        out.string(), model.database.surfaces.size(), model.detector->Kind(), model.detector_rows,
        model.memory_coefficient, model.identification.directions_deg.size(),
        model.identification.seconds_per_direction, s);
  }

 private:
  WheelEnergyTrainOptions train_;
  WheelEnergyStudyOptions study_;
  BorealEnergyOptions recorded_;
  std::size_t ablations_ = DefaultFrontEndAblations().size();
  std::vector<std::string> blocks_;
};

}  // namespace

std::unique_ptr<Method> MakeWheelEnergyMethod() { return std::make_unique<WheelEnergyMethod>(); }

}  // namespace underfoot::pipelines
