#pragma once
/// Seeded simulator of the skin-vibration setup (Kaboli, Walker, Cheng et al., Humanoids 2015): a
/// humanoid holds an object between its two forearms, each covered by a patch of 7 skin cells (a
/// 3-axis accelerometer and 3 normal-force sensors per cell), recorded 1000 ms at 250 Hz.
///
/// Two behaviours: sliding (the arms open slowly until the object slides out between them; the
/// texture's roughness excites the cells at temporal frequency v / wavelength, the weight sets the
/// sliding speed) and grip (the arms squeeze with the least force that holds the object; the normal
/// forces rise with the object's compliance). Physics and parameter table: docs/sim_skin_slide.md.
///
/// Runs are generated one at a time on demand, each deterministic in (config, texture, weight,
/// trial, behaviour) alone; `Run` is const and thread-safe.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace underfoot::sim {

/// The five textures, in this (label index) order.
inline constexpr std::array<std::string_view, 5> kSkinTextures = {"sand_paper", "glass", "sponge", "paper",
                                                                  "bubble_plastic"};
inline constexpr int kSkinArms = 2, kSkinCellsPerArm = 7, kSkinCells = 14, kSkinAxes = 3, kSkinForceSensorsPerCell = 3;
/// The protocol's two weights (kg) and trials per behaviour per object.
inline constexpr std::array<double, 2> kSkinWeightsKg = {0.5, 1.5};
inline constexpr int kSkinTrials = 15;

enum class SkinBehaviour : std::uint8_t { kSliding, kGrip };

struct SkinSlideConfig {
  std::uint64_t seed = 1;
  /// Output rate of every channel (Hz) and record length (s).
  double rate_hz = 250.0;
  double duration_s = 1.0;
  /// Scales the accelerometer and force-sensor noise (1 = nominal, 0 = noise-free but quantised).
  double noise_scale = 1.0;
  /// The contact mechanics run at rate_hz x internal_oversampling (even; 2 kHz by default); the
  /// sensor's digital low-pass (flat to 0.36 rate, >= 60 dB down from 0.5 rate) runs before
  /// decimation, so nothing above the output's Nyquist frequency folds into the band.
  int internal_oversampling = 8;
  /// Arm opening speed of the sliding behaviour (mm/s, position controlled, per arm; 15 % per trial).
  double open_speed_mm_s = 0.5;
  /// Maximum closing speed of the grip behaviour's admittance controller (mm/s, per arm; the trial
  /// draws a value in [0.6, 1.4] x this).
  double close_speed_mm_s = 20.0;
  /// Viscous sliding drag of the skin's elastomer cover (N s/m, both arms together, before the
  /// texture's factor): sets the sliding speed, v ~ m g (1 - mu_k / mu_s) / drag at slip onset.
  double skin_drag_n_s_m = 40.0;
  /// Accelerometer white noise (mg RMS in the output band) and force-sensor noise (N RMS).
  double accel_noise_mg = 3.0;
  double force_noise_n = 0.01;
};

struct SkinRecording {
  int texture = 0;  ///< index into kSkinTextures
  double weight_kg = 0.5;
  int trial = 0;
  SkinBehaviour behaviour = SkinBehaviour::kSliding;
  double rate_hz = 250.0;
  std::size_t samples = 0;  ///< per channel (250 at the defaults)
  /// Channel-major: accel[((cell * kSkinAxes) + axis) * samples + t], cell = arm * 7 + cell_in_arm,
  /// in m/s^2 including the gravity projection (specific force: +9.81 up at rest), quantised to the
  /// 10-bit +-2 g range (3.9 mg steps).
  std::vector<double> accel;
  /// force[((cell * kSkinForceSensorsPerCell) + sensor) * samples + t], newtons, >= 0.
  std::vector<double> force;
  /// One channel, `samples` values. Throw std::out_of_range on a bad cell, axis or sensor.
  std::span<const double> Accel(int cell, int axis) const;
  std::span<const double> Force(int cell, int sensor) const;
  // ---- Ground truth for tests only; features must not use it.
  /// Mean sliding speed over the part of the record after slip onset while the object is still
  /// between the arms (0 for grip).
  double sliding_speed_m_s = 0.0;
  /// Slip onset time in the record (s, >= 0; -1 if the record has none, and for grip).
  double slip_onset_s = -1.0;
  /// Cells touched by the object at some time of the record (the others carry only gravity, the
  /// arm's slow motion and noise).
  std::array<bool, kSkinCells> in_contact{};
};

/// Generator of skin recordings. Cheap to construct; `Run` is const and thread-safe.
class SkinSlideSimulator {
 public:
  /// Throws std::invalid_argument naming the offending field of an invalid config.
  explicit SkinSlideSimulator(const SkinSlideConfig& config);

  /// Simulates one record: deterministic in (config, texture, weight_kg, trial, behaviour) alone.
  /// texture in 0..4; weight_kg in (0, 5] (any weight, e.g. 0.7 kg for an unseen one); trial >= 0
  /// (the protocol uses 0..14; larger values give further independent trials). Throws
  /// std::invalid_argument otherwise.
  SkinRecording Run(int texture, double weight_kg, int trial, SkinBehaviour behaviour) const;

  const SkinSlideConfig& config() const { return config_; }

 private:
  SkinSlideConfig config_;
  /// The sensor's two-stage linear-phase decimator: internal rate -> 2 x rate_hz -> rate_hz.
  std::vector<double> stage1_;
  std::vector<double> stage2_;
};

}  // namespace underfoot::sim
