#pragma once
/// The impact pad's two sample clocks as plain frames (shared by the simulator, the feature
/// extractor, the stream reader and the CSV files): a slow frame (tactile cells, accelerometer,
/// temperature; 38 Hz on the published pad) and a fast frame (microphone, capacitive electrode;
/// 44.1 kHz). Heap-free aggregates.
#include <array>
#include <cstddef>

namespace underfoot::core {

/// Tactile cells per strip; frame layout: cells [0, 6) front strip, [6, 12) heel strip (the heel
/// strip is the one the method classifies with), each strip ordered back to front.
inline constexpr std::size_t kImpactPadCellsPerStrip = 6;
inline constexpr std::size_t kImpactPadTactileCells = 2 * kImpactPadCellsPerStrip;
inline constexpr std::size_t kImpactPadHeelFirstCell = kImpactPadCellsPerStrip;

/// One slow frame.
struct ImpactPadSlowFrame {
  double time_s;
  /// Barometric cell readings (kPa, absolute: ambient pressure + cell offset + drift + load).
  std::array<float, kImpactPadTactileCells> tactile_kpa;
  /// Accelerometer (g, proper acceleration): x along the pad (back to front), y across, z along
  /// the pad normal pointing away from the terrain, so about +1 g at rest; a deceleration of the
  /// descending pad reads positive. Includes a per-set mounting tilt and offset.
  std::array<float, 3> accel_g;
  /// Temperature sensor (deg C).
  float temperature_c;
};

/// One fast frame.
struct ImpactPadFastFrame {
  double time_s;
  /// Microphone, full scale +-1.
  float acoustic;
  /// Capacitive electrode voltage, 0..1 of the supply.
  float capacitive;
};

}  // namespace underfoot::core
