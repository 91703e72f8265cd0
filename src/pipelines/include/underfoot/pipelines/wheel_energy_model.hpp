#pragma once
/// The wheel-energy method's live path (issue 5, docs/wheel_energy_live.md, docs/formats.md): the
/// model file of kind "wheel_energy", its training on simulated sweeps, simulated sessions for the
/// stream, and the live recognizer that turns frame lines (io/wheel_energy_csv.hpp) into
/// recognitions, flags surfaces it has never seen and, on command, identifies a new surface and adds
/// it to the surface database.
///
/// Live and training compute the same numbers: the recognizer runs the same WheelEnergyFrontEnd,
/// leaves out the same start-up frames after a start from rest (SimulateSweepLegs' settle_s, counted
/// in frames) and asks the detector with the same DetectorFeatures / DetectUnknown.
///
/// The recognizer's rules (docs/wheel_energy_live.md):
/// - A frame is **at rest** when the robot is not commanded to translate (set velocity 0) or every
///   measured wheel speed is below rest_speed_rad_s (the frame of a set-point step from standstill).
///   At rest the front end's filters and the membership memory restart; the first
///   settle_frames = round(settle_s x rate) frames after the last frame at rest (that frame counted as
///   0, as SimulateSweepLegs counts time from the run's first frame) are not used. A time step larger
///   than max_gap_s also restarts everything (a new session) and clears the detector's window.
/// - Every used frame (moving, settled) is one K_e sample: a membership step (memory a), appended to
///   the sliding window of the last `window` samples. When the window is full, and then every `hop`
///   used samples, the unknown decision (DetectUnknown over the database) is taken and a
///   recognition is emitted.
/// - `!identify NAME`: the used samples whose direction falls in a planned direction's 5-degree bin
///   are gathered (at most seconds_per_direction x rate per direction; other directions are
///   ignored). When every planned direction has its samples, FitSurfaceEntry(NAME, ..., "identified")
///   is upserted into the database, the membership classifier rebuilt (memory restarts) and an
///   `identified` event emitted. `!identify-end` fits from what was gathered (>= 3 directions),
///   `!identify-cancel` drops it, and identification_timeout_s of stream time after the command it
///   is dropped with an error event. Refusals (a name measured in the database, an identification
///   already running, a full database, a failing fit) are error events, never exceptions.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/io/wheel_energy_csv.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"
#include "underfoot/pipelines/wheel_energy_core.hpp"

namespace underfoot::pipelines {

inline constexpr const char* kWheelEnergyModelKind = "wheel_energy";
/// Surfaces the live database may hold (the membership classifier's capacity).
inline constexpr std::size_t kMaxWheelEnergySurfaces = kMaxSurfaceDatabaseSurfaces;

/// How a new surface is identified: the robot drives each direction from rest for
/// settle_s + seconds_per_direction (+ a margin) at speed_m_s.
struct WheelEnergyIdentificationPlan {
  /// Default: 9 evenly spaced, 0, 40, ..., 320 deg (9 distinct directions modulo 180 deg, 20 deg
  /// apart, so both even harmonics of the model are determined).
  std::vector<double> directions_deg = {0, 40, 80, 120, 160, 200, 240, 280, 320};
  double seconds_per_direction = 0.5;
  double speed_m_s = 0.2;
  /// Stream time after the command at which an unfinished identification is dropped.
  double timeout_s = 120.0;

  bool operator==(const WheelEnergyIdentificationPlan&) const = default;
};

struct WheelEnergyStreamConfig;

struct WheelEnergyModel {
  WheelEnergyFrontEndConfig front_end = OmniWheelFrontEndConfig();
  /// The known surfaces (each "measured" on full sweeps, or "identified").
  SurfaceDatabase database;
  /// The membership memory's weight of the newest sample (a = 1: no memory).
  double memory_coefficient = 0.1;
  /// The unknown-surface detector: fitted, 2 classes, the kDetectorFeatureCount features.
  std::shared_ptr<const models::train::Classifier> detector;
  std::size_t window = 60;  ///< K_e samples per detector window (2 s at 30 Hz)
  std::size_t hop = 30;     ///< used samples between two decisions (1 s)
  /// Start-up after a start from rest that is not used (s), as in training.
  double settle_s = 0.6;
  WheelEnergyIdentificationPlan identification;
  std::string training_source;
  std::size_t detector_rows = 0;
  std::vector<int> model_trials, detector_trials;

  /// Frames per second (1 / the filter's sample period).
  [[nodiscard]] double FrameRate() const { return 1.0 / front_end.kalman.sample_period; }
  [[nodiscard]] std::size_t SettleFrames() const;
  [[nodiscard]] std::size_t SamplesPerDirection() const;
  /// The live sampler's rules for this model and the stream's options.
  [[nodiscard]] features::WheelEnergyLiveConfig RecipeLiveConfig(const WheelEnergyStreamConfig& stream) const;
};

struct WheelEnergyTrainOptions {
  /// Sweeps: 216 legs of leg_duration_s per (surface, trial); 2.6 s so that a leg holds 60 samples
  /// after the 0.6 s start-up (a one-direction detector window).
  WheelEnergyDataOptions data = [] {
    WheelEnergyDataOptions d;
    d.leg_duration_s = 2.6;
    return d;
  }();
  /// Surface models on these trials, the detector's windows on the others (sim trials).
  /// The evaluation's split (pipelines/wheel_energy.hpp).
  std::vector<int> model_trials = {0, 1, 2, 3, 4}, detector_trials = {5, 6, 7};
  DetectorWindowConfig windows{};
  /// The detector: Gaussian naive Bayes, the best of the evaluation's comparison on the held-out
  /// surface (docs/wheel_energy.md: 97.7 %; the method's MLP 53.5 %). Any ModelSpec works.
  models::train::ModelSpec detector = models::train::GaussianNbParams{};
  /// The memory coefficient the evaluation chose on its detector sessions (a = 0.5).
  double memory_coefficient = 0.5;
  std::size_t hop = 30;
  WheelEnergyIdentificationPlan identification{};
};

/// Simulates the four known surfaces (sim::kOmniWheelUnknownSurface never), fits their models on
/// the model trials and the detector on windows of the detector trials (BuildDetectorDataset).
WheelEnergyModel TrainWheelEnergyModel(const WheelEnergyTrainOptions& options);

/// The one check of a wheel-energy model, used by training, SaveWheelEnergyModel (through the
/// loader), the loader (hence `stream`) and `export`. Throws io::ModelFileError "name: field 'F':
/// problem". The rule and its bounds: 1..16 surfaces (kMaxWheelEnergySurfaces) passing
/// ValidateSurfaceDatabase; a frame period in [0.0001, 10] s; memory a in (0, 1]; detector window
/// 2..100000 samples, hop 1..window; settle_s in [0, 60] s; a fitted 2-class detector over the 4
/// detector features (its own loader's bounds); an identification plan of 3..72 directions in
/// distinct 5-degree bins, 0 < seconds_per_direction <= 60, 0 < speed <= 1 m/s, timeout > 0; and the
/// live sampler and membership classifier that stream and export build must accept it.
void ValidateWheelEnergyModel(const WheelEnergyModel& model, const std::string& name);

/// The payload (docs/formats.md, "wheel_energy model").
nlohmann::json WheelEnergyModelToJson(const WheelEnergyModel& model);
/// Rebuilds and validates; throws io::ModelFileError "name: field 'path': problem".
WheelEnergyModel WheelEnergyModelFromJson(const nlohmann::json& payload, const std::string& name);
void SaveWheelEnergyModel(const std::filesystem::path& path, const WheelEnergyModel& model);
WheelEnergyModel LoadWheelEnergyModel(const std::filesystem::path& path);

/// Writes the database to `path` atomically (SaveSurfaceDatabase: validated, then io::WriteModelFile),
/// so that a crash never leaves a half-written database. Throws io::ModelFileError for a database
/// the loader would refuse, io::OutputFileError for a failed write.
void SaveSurfaceDatabaseAtomic(const std::filesystem::path& path, const SurfaceDatabase& db);

// ---- Simulated sessions (`underfoot simulate wheel_energy`)

struct WheelEnergySessionPlan {
  sim::OmniWheelSimConfig sim{};
  /// Sim trial of every run: beyond training's 0..4 (and the studies' test trials 5..7).
  int trial = 8;
  double speed_m_s = 0.2;
  /// Each ordinary run: from rest, this long, in one direction.
  double run_s = 3.0;
  /// Directions driven on each known surface, then on the unknown one before and after the
  /// identification.
  std::vector<double> known_directions_deg = {30, 150, 270};
  std::vector<double> unknown_before_deg = {10, 100, 190, 280};
  std::vector<double> unknown_after_deg = {55, 145, 235, 325};
  /// Known surfaces driven again at the end (sim indices).
  std::vector<int> known_after = {3, 0};
  /// The identification manoeuvre (the model's plan) and start-up; each planned direction is driven
  /// from rest for settle_s + seconds_per_direction + margin_s.
  WheelEnergyIdentificationPlan identification{};
  double settle_s = 0.6;
  double margin_s = 0.2;
  std::string new_surface_name = "artificial_grass";
  std::size_t threads = 2;
};

struct WheelEnergySession {
  io::WheelEnergyRecording recording;
  struct Segment {
    std::string phase;  ///< "known", "unknown", "identify", "identified", "known_after"
    int surface = 0;
    double direction_deg = 0, start_s = 0, end_s = 0;
  };
  std::vector<Segment> segments;
  double unknown_start_s = 0;   ///< first frame on the unknown surface
  double identify_start_s = 0;  ///< the command's time (the next frame's)
};

/// The runs concatenated in time at the frame rate (each run starts from rest, as the sim does).
WheelEnergySession SimulateWheelEnergySession(const WheelEnergySessionPlan& plan);

// ---- Live recognition (`underfoot stream` with a wheel_energy model)

struct WheelEnergyStreamConfig {
  /// Every measured wheel speed below this (rad/s): the robot is at rest.
  double rest_speed_rad_s = 0.3;
  /// A larger time step between frames starts a new session.
  double max_gap_s = 0.25;
};

struct WheelEnergyEvent {
  enum class Kind : std::uint8_t {
    kRecognition,        ///< a decision over the window
    kIdentifyStarted,    ///< !identify accepted: drive the plan
    kIdentified,         ///< the surface was fitted and added
    kIdentifyCancelled,  ///< !identify-cancel
    kError,              ///< a refused command, a failed fit, a timeout
  };
  Kind kind = Kind::kRecognition;
  std::size_t line = 0;  ///< input line (1-based; 0 when fed frames directly)
  double time_s = 0;     ///< the frame's time (commands: the last frame's)

  // kRecognition
  std::size_t recognition = 0;  ///< 1-based
  std::int32_t label = 0;       ///< membership argmax (with memory), database index
  std::vector<double> memberships;
  bool unknown = false;
  std::vector<double> p_different;  ///< per database surface
  bool identifying = false;
  std::string truth;  ///< the frame's truth column ("" if none)
  /// The truth of the window: the surface if all of its samples carry the same truth, else "" (a
  /// window across a surface change, or no truth column).
  std::string window_truth;
  double latency_us = 0;  ///< wall time of this frame's step (front end + membership + detector)

  // kIdentifyStarted / kIdentified / kIdentifyCancelled / kError
  std::string surface;
  SurfaceEntry entry;  ///< kIdentified
  bool replaced = false;
  double duration_s = 0;                           ///< kIdentified: stream time from the command
  std::vector<std::size_t> samples_per_direction;  ///< gathered, in plan order
  std::string message;                             ///< kError
};

struct WheelEnergyLiveCounters {
  std::size_t lines = 0, frames = 0, commands = 0, comment_lines = 0, bad_lines = 0;
  std::size_t used_samples = 0, sessions = 0;
  std::size_t recognitions = 0, unknown_flags = 0, identifications = 0, errors = 0;
  /// Recognitions of frames with a truth column: scored, and agreeing (a surface in the database:
  /// labelled so and not flagged; a surface not in it: flagged unknown).
  std::size_t truth_scored = 0, truth_agree = 0;
  std::size_t known_scored = 0, known_agree = 0, novel_scored = 0, novel_flagged = 0;
  /// The same over the recognitions whose window lies on one surface (window_truth).
  std::size_t pure_scored = 0, pure_agree = 0;
  /// Wall time of the recognitions' frames, and of every frame.
  double latency_us_sum = 0, latency_us_max = 0;
  double frame_us_sum = 0, frame_us_max = 0;
};

enum class WheelEnergyLineOutcome : std::uint8_t { kFrame, kCommand, kComment, kBad };

class WheelEnergyRecognizer {
 public:
  /// Throws std::invalid_argument if the model is incomplete (no fitted detector, empty database).
  explicit WheelEnergyRecognizer(const WheelEnergyModel& model, const WheelEnergyStreamConfig& options = {});
  WheelEnergyRecognizer(const WheelEnergyRecognizer&) = delete;
  WheelEnergyRecognizer& operator=(const WheelEnergyRecognizer&) = delete;

  /// One input line (without '\n'); the events it caused are in events().
  WheelEnergyLineOutcome Step(std::string_view line);
  /// One frame given directly (line number 0); throws std::invalid_argument if the frame's time is
  /// not after the previous one's (the line parser refuses such a line instead).
  void Step(const io::WheelEnergyCsvFrame& frame);
  /// One command given directly (line number 0).
  void Command(const io::WheelEnergyCommand& command);

  /// The events of the last Step or Command (cleared at each call).
  [[nodiscard]] const std::vector<WheelEnergyEvent>& events() const { return events_; }
  /// Why the last kBad line was refused.
  [[nodiscard]] const io::WheelEnergyLineError& error() const { return error_; }
  [[nodiscard]] const WheelEnergyLiveCounters& counters() const { return counters_; }
  [[nodiscard]] const SurfaceDatabase& database() const { return db_; }
  [[nodiscard]] const WheelEnergyModel& model() const { return model_; }
  [[nodiscard]] bool identifying() const { return identifying_; }

  /// The last frame's sample: whether it was used, and its K_e and direction.
  struct Sample {
    bool used = false;
    double ke = 0, alpha_deg = 0;
    std::int32_t label = -1;
  };
  [[nodiscard]] const Sample& last_sample() const { return last_; }

 private:
  using Membership = models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, kMaxWheelEnergySurfaces>;
  void Frame(const io::WheelEnergyCsvFrame& frame, std::size_t line);
  void DoCommand(const io::WheelEnergyCommand& command, std::size_t line);
  void Gather(double alpha, double ke, double time_s, std::size_t line);
  void FinishIdentification(double time_s, std::size_t line);
  void Error(std::string surface, std::string message, std::size_t line);
  void RebuildMembership();

  WheelEnergyModel model_;
  WheelEnergyStreamConfig options_;
  SurfaceDatabase db_;
  io::WheelEnergyLineParser parser_;
  features::WheelEnergyLiveSampler<double> sampler_;
  Membership membership_;
  std::size_t per_direction_ = 0;
  // Start-up and session state.
  bool has_time_ = false;
  double last_time_s_ = 0;
  // The window: ring of the last model_.window used samples.
  std::vector<double> ring_alpha_, ring_ke_, win_alpha_, win_ke_;
  std::vector<int> ring_truth_;  // index into truth_names_, -1 for none
  std::vector<std::string> truth_names_;
  std::size_t ring_next_ = 0, ring_size_ = 0, since_decision_ = 0;
  bool decided_ = false;
  std::array<double, kMaxWheelEnergySurfaces> m_{};
  // Identification.
  bool identifying_ = false;
  std::string id_name_;
  double id_start_s_ = 0;
  std::vector<std::size_t> id_bins_;
  std::vector<std::vector<double>> id_alpha_, id_ke_;
  WheelEnergyLiveCounters counters_;
  std::vector<WheelEnergyEvent> events_;
  io::WheelEnergyLineError error_;
  Sample last_;
};

}  // namespace underfoot::pipelines
