#pragma once
/// Seeded simulator of the impact-pad setup (issue 4): a soft sensorised foot pad struck onto one of
/// ten terrains by a cyclic rig (down at 50 mm/s until a 250 N peak force, hold 0.5 s, up, pause
/// 0.5 s). Sensors: two tactile strips of 6 barometric cells (front, heel) and a 3-axis accelerometer
/// at 38 Hz, a microphone and a capacitive electrode at 44.1 kHz, and a slow temperature sensor.
/// Physics and parameter table: docs/sim_impact_pad.md.
///
/// One run = one (terrain, trial, set) = `impacts_per_run` consecutive impacts recorded as
/// continuous streams. Runs are generated one at a time on demand, each seeded from
/// (seed, terrain, trial, set) alone, so any run can be regenerated independently and in parallel.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "underfoot/core/impact_pad_frames.hpp"

namespace underfoot::sim {

/// The ten terrains of the impact-pad protocol, in this (label index) order.
inline constexpr std::array<std::string_view, 10> kImpactPadTerrains = {
    "wood_board", "foam_mat",        "gravel",         "rug", "metal_plate", "concrete_block", "dry_mulch",
    "wet_mulch",  "dry_poppy_seeds", "wet_poppy_seeds"};

using core::kImpactPadCellsPerStrip;
using core::kImpactPadHeelFirstCell;
using core::kImpactPadTactileCells;

/// Protocol of issue 4: 10 terrains x 5 trials x 4 sets x 25 impacts = 5000 impacts.
inline constexpr int kImpactPadTrials = 5;
inline constexpr int kImpactPadSets = 4;
inline constexpr int kImpactPadImpactsPerRun = 25;

struct ImpactPadSimConfig {
  std::uint64_t seed = 1;
  /// Impacts per run (the protocol's 25).
  int impacts_per_run = kImpactPadImpactsPerRun;
  /// Clock of the tactile cells, accelerometer and temperature frames (Hz).
  double slow_rate_hz = 38.0;
  /// Clock of the microphone and capacitive frames (Hz); the internal contact dynamics run at this
  /// rate with `contact_substeps` sub-steps per sample. 44.1 kHz: the method's acoustic bands
  /// reach 17 kHz and its capacitive bands 22 kHz (the Nyquist frequency), docs/impact_pad.md.
  double fast_rate_hz = 44100.0;
  int contact_substeps = 2;
  /// Rig: approach and lift speed (m/s), peak force that ends the press (N), hold and pause (s).
  double rig_speed_m_s = 0.050;
  double peak_force_n = 250.0;
  double hold_s = 0.5;
  double pause_s = 0.5;
  /// Quiet time at the start (rig paused at its start height) and after the last pause (s).
  double lead_in_s = 0.5;
  double tail_s = 0.0;
  /// Scales the ambient machine noise on the microphone and the capacitive line (1 = nominal).
  double ambient_noise_scale = 1.0;
};

/// The frames (core/impact_pad_frames.hpp). Slow: 38 Hz; temperature in 0.0625 deg C steps,
/// updated once per second. Fast: microphone (ambient machine noise + impact sound, clipped) and
/// the capacitive RC charge/discharge wave sampled asynchronously (the discharge time constant
/// grows with the permittivity near the electrode).
using core::ImpactPadFastFrame;
using core::ImpactPadSlowFrame;

/// Ground truth of one impact: while the terrain carries load (contact force > 1 N). For testing
/// segmentation only; features must not use it.
struct ImpactContactInterval {
  double start_s;
  double end_s;
  double peak_time_s;
  double peak_force_n;  ///< peak of the rig's load-cell force during this impact
};

struct ImpactPadRecording {
  int terrain = 0;  ///< index into kImpactPadTerrains
  int trial = 0;
  int set = 0;
  double slow_rate_hz = 38.0;
  double fast_rate_hz = 44100.0;
  std::vector<ImpactPadSlowFrame> slow;  ///< time_s = phase + n / slow_rate_hz, phase in [0, 1/rate)
  std::vector<ImpactPadFastFrame> fast;  ///< time_s = m / fast_rate_hz
  std::vector<ImpactContactInterval> contacts;
};

/// Generator of impact-pad runs. Cheap to construct; `Run` is const and thread-safe.
class ImpactPadSimulator {
 public:
  /// Throws std::invalid_argument naming the offending field of an invalid config.
  explicit ImpactPadSimulator(const ImpactPadSimConfig& config);

  /// Simulates run (terrain, trial, set): deterministic in (config, terrain, trial, set) only.
  /// terrain in 0..9; trial and set >= 0 (the protocol uses trials 0..4 and sets 0..3; larger
  /// values give further independent trials/sets). Throws std::invalid_argument otherwise.
  ImpactPadRecording Run(int terrain, int trial, int set) const;

  const ImpactPadSimConfig& config() const { return config_; }

 private:
  ImpactPadSimConfig config_;
};

}  // namespace underfoot::sim
