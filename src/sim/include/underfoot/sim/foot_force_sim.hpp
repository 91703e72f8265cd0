#pragma once
/// Seeded simulator of the foot-force setup: a small humanoid walking on one of five flat surfaces
/// with a piezo-resistive membrane force sensor under each foot, read by a 10-bit ADC at 20 Hz.
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

namespace underfoot::sim {

/// The five surfaces of the foot-force method, in this (label index) order.
inline constexpr std::array<std::string_view, 5> kFootForceSurfaces = {
    "soft_smooth_foam", "soft_rough_foam", "hard_smooth_wood", "soft_rough_carpet", "soft_smooth_thin_carpet"};

struct FootForceSimConfig {
  std::uint64_t seed = 1;
  /// ADC sampling rate (Hz). The method reads both sensors every 50 ms.
  double sample_rate_hz = 20.0;
  /// Walking speed as motor frames per stride, each frame `frame_period_s` long
  /// (190 x 20 ms = 3.8 s = 76 samples at 20 Hz).
  int motor_frames_per_stride = 190;
  double frame_period_s = 0.020;
  /// Relative stride-to-stride variability of the stride period (the servo timing is not exact).
  double stride_period_jitter = 0.02;
  /// Strides at the start of each walk before the gait settles (larger variability, ramping load).
  int warmup_strides = 3;
  /// Sensor noise (ADC counts, standard deviation) before quantisation.
  double sensor_noise_counts = 4.0;
};

struct FootForceSample {
  double time_s;
  std::uint16_t left;   ///< ADC counts 0..1023
  std::uint16_t right;  ///< ADC counts 0..1023
};

struct FootForceWalk {
  int surface = 0;  ///< index into kFootForceSurfaces
  int trial = 0;    ///< walk id
  std::vector<FootForceSample> samples;
};

/// Simulates one walk of `strides` steady strides (plus the configured warm-up strides before them)
/// on `surface` (0..4). Deterministic for a given (config.seed, surface, trial).
/// Throws std::invalid_argument on an out-of-range surface, strides <= 0 or an invalid config.
FootForceWalk SimulateFootForceWalk(const FootForceSimConfig& config, int surface, int trial, int strides);

}  // namespace underfoot::sim
