#pragma once
/// The wheel-energy setup end to end on the simulator (issue 5, docs/wheel_energy.md): simulated
/// sweeps and paths of sim::OmniWheel, K_e per frame (wheel_energy_core.hpp), the surface models,
/// the membership classifier with and without memory on linear runs, circles and squares, the
/// unknown-surface detectors, the identification of a new surface from a few directions, and the
/// classification with identified against fully measured models.
///
/// Sessions (sim trials) are split three ways so that nothing is scored on the data it was fitted
/// on: the surface models are fitted on the model trials, the detectors and the memory coefficient
/// are chosen on the detector trials, and every reported figure comes from the test trials.
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/eval/metrics.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/wheel_energy_core.hpp"
#include "underfoot/sim/omni_wheel_sim.hpp"

namespace underfoot::pipelines {

/// (step, done, total) of a long step.
using WheelEnergyProgress = std::function<void(const std::string& step, std::size_t done, std::size_t total)>;

struct WheelEnergyDataOptions {
  sim::OmniWheelSimConfig sim{};
  WheelEnergyFrontEndConfig front_end = OmniWheelFrontEndConfig();
  /// Length of each of the sweep's 216 linear legs (s), and the start-up left out of each (the
  /// robot accelerating from rest: not a property of the surface; sim::OmniWheel settles in 0.5 s).
  /// 2.6 s leaves 2 s = one detector window of 60 frames in a single direction.
  double leg_duration_s = 2.6;
  double settle_s = 0.6;
  std::size_t threads = 2;
  WheelEnergyProgress progress;
};

/// One linear leg of a sweep after the start-up: its per-frame K_e and direction.
struct EnergyLeg {
  int surface = 0;
  int trial = 0;
  double direction_deg = 0.0;
  double speed_m_s = 0.0;
  std::vector<double> alpha, ke;
};

/// Per-frame K_e of a whole run through one front end (filters reset at the start).
std::vector<EnergySample> ProcessRun(const sim::OmniWheelRun& run, const WheelEnergyFrontEndConfig& config);
/// A simulator frame as the drive reports it (measured and commanded values only).
WheelEnergyFrame FrameOf(const sim::OmniWheelSample& s);

/// The 216 legs of LinearSweep(surface, leg_duration_s, trial), each processed and cut after settle_s.
std::vector<EnergyLeg> SimulateSweepLegs(const sim::OmniWheelSimulator& sim, int surface, int trial,
                                         const WheelEnergyDataOptions& options);

/// legs[surface] for every surface in `surfaces` and every trial in `trials` (in parallel; legs of a
/// surface in trial order, then sweep order).
std::vector<std::vector<EnergyLeg>> SimulateSweeps(std::span<const int> surfaces, std::span<const int> trials,
                                                   const WheelEnergyDataOptions& options, const std::string& step);

/// Every sample of the legs, concatenated.
void PoolLegs(std::span<const EnergyLeg> legs, std::vector<double>& alpha, std::vector<double>& ke);

/// One surface entry per `surfaces[i]` (named by sim::kOmniWheelSurfaces), fitted on legs[surfaces[i]].
SurfaceDatabase BuildSurfaceDatabase(const std::vector<std::vector<EnergyLeg>>& legs, std::span<const int> surfaces);

struct DetectorWindowConfig {
  std::size_t window = 60;  ///< samples per window: 2 s at 30 Hz
  std::size_t min_directions = 1, max_directions = 10;
  /// Windows per known model and class ("same surface" / "another surface"): balanced.
  std::size_t windows_per_class = 500;
  std::uint64_t seed = 1;
};

/// A window of `window` samples from `directions` distinct legs of `legs` (each a contiguous run of
/// about window / directions samples, from a random start): the robot driving in a few directions
/// within 2 s. Throws std::invalid_argument if the legs are too few or too short.
void SampleWindow(std::span<const EnergyLeg> legs, std::size_t window, std::size_t directions, core::SplitMix64& rng,
                  std::vector<double>& alpha, std::vector<double>& ke);

struct DetectorDataset {
  std::vector<double> X;        ///< rows x kDetectorFeatureCount
  std::vector<std::int32_t> y;  ///< kDetectorDifferent if the window is not of the model's surface
  std::vector<int> model_surface, data_surface, directions;
  [[nodiscard]] std::size_t rows() const { return y.size(); }
};

/// The method's training set: for each surface of `db` (db.surfaces[i] is of sim surface
/// db_surfaces[i]) windows_per_class windows of that surface against its own model (label 0) and
/// as many of the other known surfaces (label 1, the other surfaces in turn), 1..10 directions per
/// window, from legs[sim surface].
DetectorDataset BuildDetectorDataset(const std::vector<std::vector<EnergyLeg>>& legs, const SurfaceDatabase& db,
                                     std::span<const int> db_surfaces, const DetectorWindowConfig& options);

// ---- The evaluation (underfoot evaluate --recipe wheel_energy)

/// The published K_e (no friction compensation), and the default without the Kalman filter.
std::vector<WheelEnergyFrontEndConfig> DefaultFrontEndAblations();

struct WheelEnergyStudyOptions {
  WheelEnergyDataOptions data{};
  /// Session split (sim trials).
  std::vector<int> model_trials = {0, 1, 2, 3, 4}, detector_trials = {5, 6, 7},
                   test_trials = {8, 9, 10, 11, 12, 13, 14, 15};
  /// Memory coefficients tried (a = 1: no memory); the one used is chosen on the detector trials.
  std::vector<double> memory_candidates = {1.0, 0.5, 0.3, 0.2, 0.1, 0.05, 0.03, 0.02, 0.01};
  /// The classifier study again with these front ends (ablations of the default's choices).
  std::vector<WheelEnergyFrontEndConfig> front_end_ablations = DefaultFrontEndAblations();
  /// Paths across two surfaces (every unordered pair of known surfaces, both ways round).
  double circle_radius_m = 1.0, square_side_m = 2.0, path_speed_m_s = 0.2;
  int path_laps = 2;
  DetectorWindowConfig windows{};
  /// Test windows per surface for the detector comparison.
  std::size_t test_windows_per_surface = 600;
  /// The detectors compared: name and model.
  std::vector<std::pair<std::string, models::train::ModelSpec>> detectors;
  /// Identification study: window width per direction (s) x number of directions.
  std::vector<double> identification_widths_s = {0.1, 0.25, 0.5, 1.0};
  std::size_t max_identification_directions = 12;
  double identification_speed_m_s = 0.2;
  /// The published setting compared in the classification study.
  std::size_t identification_directions = 9;
  double identification_width_s = 0.5;
  /// The study blocks to run after the surface models (classifier, detectors, identification; empty =
  /// all). identification needs classifier (its memory coefficient).
  std::vector<std::string> studies;
  std::size_t threads = 2;
  std::uint64_t seed = 1;
  WheelEnergyProgress progress;
};

/// "friction-compensated K_e, Kalman-filtered" and the like.
std::string FrontEndName(const WheelEnergyFrontEndConfig& fe);

/// The default comparison: MLP, logistic regression, decision tree, random forest, xgboost (those
/// this build has).
std::vector<std::pair<std::string, models::train::ModelSpec>> DefaultDetectors(std::size_t threads);

struct WheelEnergyResults {
  WheelEnergyStudyOptions options;
  std::vector<std::string> surfaces;  ///< sim::kOmniWheelSurfaces
  int unknown_surface = sim::kOmniWheelUnknownSurface;
  SurfaceDatabase database;  ///< every surface, fitted on the model trials
  std::size_t model_samples = 0, test_samples = 0;

  /// Surface models: MAPE (%) on the test trials of the published harmonic model, the DCT's 3
  /// largest coefficients, polynomials of degree 4 and 8 (fitted on the model trials).
  struct ModelFitRow {
    std::string surface;
    double harmonic_mape = 0, dct_mape = 0, poly4_mape = 0, poly8_mape = 0, sigma = 0;
    std::array<double, 3> amplitude{};
    double dct_order1 = 0, dct_order2 = 0, dct_phase1 = 0, dct_phase2 = 0;
  };
  std::vector<ModelFitRow> model_fits;
  /// Per surface, the test-trial K_e mean per direction bin (72; NaN where empty), for the figure.
  std::vector<std::array<double, 72>> ke_by_direction;

  /// Classifier (known surfaces only): accuracy without memory (a = 1) and with the chosen a, on
  /// linear legs, circles and squares (undefined frames excluded).
  double memory_coefficient = 1.0;
  std::vector<std::pair<double, double>> memory_validation;  ///< (a, mean validation accuracy)
  struct ClassifierRow {
    std::string experiment;
    std::string front_end;
    double memory_coefficient = 1.0;
    double accuracy_no_memory = 0, accuracy_memory = 0;
    std::size_t scored = 0, undefined = 0;
    double published_no_memory = 0, published_memory = 0;
  };
  std::vector<ClassifierRow> classifier;
  eval::ConfusionMatrix linear_confusion_memory;

  /// Detectors, with the designated unknown surface held out: per surface the fraction of test
  /// windows classified right (known surfaces: "known"; the unknown one: "unknown"), the unknown's
  /// F-score, fit time.
  struct DetectorRow {
    std::string name;
    std::vector<double> accuracy_per_surface;  ///< per sim surface
    double balanced_accuracy = 0;              ///< mean of the held-out's and the known surfaces' mean
    double f_score = 0;
    double fit_s = 0;
    /// Held-out surface rotation: accuracy on each surface when it is the one held out.
    std::vector<double> rotation_heldout_accuracy;
  };
  std::vector<DetectorRow> detectors;
  std::string best_detector;
  /// Best detector, single-direction windows: accuracy per direction bin (72) per surface.
  std::vector<std::array<double, 72>> detection_by_direction;

  /// Identification: direction order chosen on the known surfaces; MAPE (%) of the model identified
  /// on the unknown surface against its full same-session sweep, per width x number of directions.
  std::vector<double> direction_order_deg;
  std::vector<std::vector<double>> identification_mape;        ///< [width][directions - 3], mean over test trials
  std::vector<std::vector<double>> identification_mape_known;  ///< the same on the known surfaces (mean)
  /// The floor: the model fitted on the whole same-session sweep (every direction and speed), MAPE
  /// against that sweep's own direction means (what the three-term model cannot express).
  double identification_floor_mape = 0, identification_floor_mape_known = 0;
  /// Classification of every surface (unknown included) with the unknown's model identified on the
  /// spot against measured on the model trials.
  struct IdentifiedRow {
    std::string database;
    std::vector<double> accuracy_per_surface;
    double accuracy = 0;
  };
  std::vector<IdentifiedRow> identified;

  double simulate_s = 0, total_s = 0;
};

WheelEnergyResults RunWheelEnergyStudies(const WheelEnergyStudyOptions& options);

nlohmann::json ToJson(const WheelEnergyResults& r);
std::string FormatWheelEnergyTables(const WheelEnergyResults& r);
void WriteWheelEnergyHtml(const WheelEnergyResults& r, const std::filesystem::path& path);

}  // namespace underfoot::pipelines
