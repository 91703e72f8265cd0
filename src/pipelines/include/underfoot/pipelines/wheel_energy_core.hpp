#pragma once
/// The wheel-energy method's shared host pieces (issue 5, docs/wheel_energy.md), used by the
/// evaluation (pipelines/wheel_energy.hpp) and by the live path (train / stream) alike, so both
/// compute the same numbers:
///
/// - WheelEnergyFrontEnd: one frame of the robot (per motor measured current, measured speed,
///   speed set-point; the set velocity) -> the energy coefficient K_e of that frame and the
///   direction of motion alpha. Each motor goes through its own core::MotorKalmanFilter (reset when
///   its set-point changes), then
///     U_i = |I_i| R sign(w_i) + C_e w_i,  K_e = sum_i |U_i| |I_i| / (sum_i |U_i| I_n)
///   over the three motors of this frame (features/energy_coefficient.hpp), on the filtered I and w,
///   and alpha = atan2(v_y, v_x) of the set velocity in degrees.
/// - SurfaceEntry / SurfaceDatabase: the known surfaces, each a harmonic model f_s(alpha) with its
///   spread sigma_s (the model's std averaged over directions), saved as a checksummed file of
///   kind "surface_db" (io/model_file.hpp, docs/formats.md).
/// - DetectorFeatures: the unknown-surface detector's inputs for one window of K_e samples
///   against one surface model. The method's four, made scale-free (our reading, below):
///   the mean deviation |mean(K_e - f_s(alpha))| / |A0_s|, the mean direction (circular mean of
///   alpha, degrees), the model's std sigma_s / |A0_s| and the deviation in stds
///   |mean(K_e - f_s(alpha))| / sigma_s.
///   Why a magnitude: with the sign, a detector learns "different" against the heaviest known
///   surface only from lighter surfaces (negative deviations) and calls a heavier unknown surface
///   "same" there, which the AND rule turns into "known" (measured: a random forest flagged 1.5 %
///   of the held-out artificial-grass windows with signed deviations).
///   Why relative to A0: the detector learns what "same" looks like on the known surfaces (K_e
///   1.2-4); in absolute units a heavier surface's own windows (K_e 6) deviate more, so once it was
///   identified and added, its windows still looked "different" from its own model and stayed
///   flagged (measured on the live path: 50 % of the grass decisions after identification right
///   with absolute units, 74 % relative; docs/wheel_energy_live.md).
/// - DetectUnknown: a window is of an unknown surface only when the detector says "different"
///   against every known model (logical AND, the method's rule).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "underfoot/core/motor_kalman.hpp"
#include "underfoot/features/energy_coefficient.hpp"
#include "underfoot/features/wheel_energy_front_end.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/models/wheel_surface_model.hpp"

namespace underfoot::pipelines {

using features::kWheelEnergyMotors;
inline constexpr const char* kSurfaceDatabaseKind = "surface_db";

/// How a frame becomes (K_e, alpha) (features/wheel_energy_front_end.hpp).
using WheelEnergyFrontEndConfig = features::WheelEnergyFrontEndConfig;

/// The defaults for sim::OmniWheel's robot: the published motor constants and I_n = 0.17 A, and the
/// drive's proportional speed gain k_p = 20 V s/rad (the filter's model needs the controller gain;
/// it is a property of the drive, known to whoever programmed it, not of the surface).
WheelEnergyFrontEndConfig OmniWheelFrontEndConfig();

nlohmann::json ToJson(const WheelEnergyFrontEndConfig& c);
/// Throws std::invalid_argument naming the field.
WheelEnergyFrontEndConfig FrontEndConfigFromJson(const nlohmann::json& j);

/// One 30 Hz frame of the robot: what the drive measures and commands.
using WheelEnergyFrame = features::BasicWheelEnergyFrame<double>;
using features::EnergySample;

/// The front end in double with checked input (features::WheelEnergyFrontEndCore).
class WheelEnergyFrontEnd {
 public:
  /// Throws std::invalid_argument with the filter's or the energy config's message.
  explicit WheelEnergyFrontEnd(const WheelEnergyFrontEndConfig& config);
  /// Throws std::invalid_argument if a value of the frame is not finite.
  EnergySample Step(const WheelEnergyFrame& frame);
  /// Every filter starts afresh from its next measurement.
  void Reset() { core_.Reset(); }
  [[nodiscard]] const WheelEnergyFrontEndConfig& config() const { return config_; }

 private:
  WheelEnergyFrontEndConfig config_;
  features::WheelEnergyFrontEndCore<double> core_;
};

/// Throws std::invalid_argument naming the motor if a value of the frame is not finite.
void CheckWheelEnergyFrame(const WheelEnergyFrame& frame);

/// A known surface: f_s(alpha) and sigma_s.
struct SurfaceEntry {
  std::string name;
  models::HarmonicSurfaceModel model{};
  double sigma = 0.0;
  /// "measured" (fitted on a full sweep) or "identified" (from a few directions on the spot).
  std::string source = "measured";
  std::size_t samples = 0;
  /// The directions (degrees) the samples came from, when identified.
  std::vector<double> directions_deg;

  bool operator==(const SurfaceEntry&) const = default;
};

/// Least squares for A0..A2 (basis orders and phases fixed) and sigma = the residual spread about
/// the model averaged over the 5-degree direction bins that hold samples
/// (models::DirectionalResidualStd). Throws std::invalid_argument naming `name` when the samples
/// cannot determine the model (fewer than 3 distinct directions, non-finite values).
SurfaceEntry FitSurfaceEntry(const std::string& name, std::span<const double> alpha, std::span<const double> ke,
                             const models::HarmonicBasis& basis = {}, const std::string& source = "measured");

struct SurfaceDatabase;

/// An identified surface's spread comes from a few seconds in one session at one speed, so it
/// misses what the measured models' spread holds (speeds, texture over the whole sweep): on the
/// simulator 0.36 identified against 0.78 measured for artificial grass, so that the surface's own
/// later windows fell several "stds" off its model and stayed flagged unknown. The prior: sigma is
/// at least |A0| times the mean relative spread sigma / |A0| of the database's measured surfaces
/// (ours; the method is silent). No measured surface: unchanged.
void ApplySpreadPrior(SurfaceEntry& identified, const SurfaceDatabase& db);

struct SurfaceDatabase {
  std::vector<SurfaceEntry> surfaces;

  [[nodiscard]] std::vector<std::string> Names() const;
  /// Index of `name`, or -1.
  [[nodiscard]] int Find(const std::string& name) const;
  /// Adds or replaces (by name).
  void Upsert(const SurfaceEntry& entry);

  bool operator==(const SurfaceDatabase&) const = default;
};

/// Surfaces a database may hold (the live membership classifier's capacity).
inline constexpr std::size_t kMaxSurfaceDatabaseSurfaces = 16;

/// The one check of a surface database, used by SaveSurfaceDatabase, its loader and the wheel-energy
/// model's validation: at most 16 surfaces; names under io::CheckName, valid UTF-8, no duplicates;
/// finite amplitudes and basis; sigma finite and > 0; source "measured" or "identified"; at most 72
/// directions (one per 5-degree bin), each in [0, 360). Throws io::ModelFileError
/// "name: field 'surfaces[i].F': problem".
void ValidateSurfaceDatabase(const SurfaceDatabase& db, const std::string& name);

nlohmann::json ToJson(const SurfaceDatabase& db);
/// Throws io::ModelFileError "name: field 'surfaces[i].sigma': ..." on a missing, mistyped or
/// invalid field (sigma <= 0, non-finite amplitudes, duplicate or empty names).
SurfaceDatabase SurfaceDatabaseFromJson(const nlohmann::json& j, const std::string& name);
void SaveSurfaceDatabase(const std::filesystem::path& path, const SurfaceDatabase& db);
SurfaceDatabase LoadSurfaceDatabase(const std::filesystem::path& path);

inline constexpr std::size_t kDetectorFeatureCount = 4;
std::vector<std::string> DetectorFeatureNames();
/// The four detector inputs of a window (header comment). alpha and ke of equal, non-zero size.
std::array<double, kDetectorFeatureCount> DetectorFeatures(std::span<const double> alpha, std::span<const double> ke,
                                                           const SurfaceEntry& surface);

/// The detector's label of "this window is not of that surface".
inline constexpr std::int32_t kDetectorDifferent = 1;

struct UnknownDecision {
  bool unknown = false;
  /// P(different) against each surface of the database, in its order.
  std::vector<double> p_different;
};
/// AND over the database: unknown iff the detector predicts kDetectorDifferent against every surface.
UnknownDecision DetectUnknown(const models::train::Classifier& detector, std::span<const double> alpha,
                              std::span<const double> ke, const SurfaceDatabase& db);

}  // namespace underfoot::pipelines
