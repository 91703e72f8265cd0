#pragma once
/// The impact-pad method (issue 4, docs/impact_pad.md): pre-processing, joint segmentation of the
/// impacts from all sensors, and the 81 named features of one impact.
///
/// One mechanism for batch and stream: `ImpactPadStream` takes the two clocks' frames in time order
/// and emits one `ImpactPadImpact` (its segment and 81 features) per impact, as soon as the 0.5 s of
/// non-contact data after it has arrived. Batch extraction (`ExtractImpacts`) feeds a whole
/// recording through the same stream, so a feature computed live is computed by the very same code
/// as in training.
///
/// Host-side (allocates its history buffers once, at construction; spectra through KissFFT). The
/// microcontroller receives the precomputed feature vector (issue 7).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/impact_pad_frames.hpp"

namespace underfoot::features {

/// The four sensors of the pad, in feature order.
enum class ImpactSensor : std::uint8_t { kTactile = 0, kAcoustic = 1, kAccelerometer = 2, kCapacitive = 3 };
inline constexpr std::size_t kImpactSensorCount = 4;
inline constexpr std::array<std::string_view, kImpactSensorCount> kImpactSensorNames = {"tactile", "acoustic",
                                                                                        "accelerometer", "capacitive"};

/// Feature layout: tactile [0, 45), acoustic [45, 52), accelerometer [52, 70), capacitive [70, 81).
inline constexpr std::size_t kImpactPadFeatureCount = 81;
inline constexpr std::array<std::size_t, kImpactSensorCount + 1> kImpactSensorFeatureBegin = {0, 45, 52, 70, 81};

/// Names of the 81 features, in order (e.g. "tactile.heel1.max", "acoustic.band_4096_8192",
/// "accel.x.dzcr", "cap.band_0_4096"), the band names carrying the configured band edges in Hz;
/// docs/impact_pad.md defines each. The no-argument form names the default configuration.
struct ImpactPadFeatureConfig;
std::array<std::string, kImpactPadFeatureCount> ImpactPadFeatureNames(const ImpactPadFeatureConfig& config);
const std::array<std::string, kImpactPadFeatureCount>& ImpactPadFeatureNames();
/// The sensor a feature index belongs to.
ImpactSensor ImpactFeatureSensor(std::size_t feature);

struct ImpactPadFeatureConfig {
  /// Nominal clocks (Hz) of the slow and fast frames; the stream checks the frames against them.
  double slow_rate_hz = 38.0;
  double fast_rate_hz = 44100.0;

  // --- Segmentation (joint over all sensors, on the slow clock) ---
  /// Non-contact data kept before and after each contact (s).
  double margin_s = 0.5;
  /// A slow frame is in contact when the largest of the sensors' activity scores exceeds
  /// `on_score`; the contact ends after `off_frames` consecutive frames with every score below
  /// `off_score`. Score = |activity - resting level| / resting noise, per sensor (docs).
  double on_score = 8.0;
  double off_score = 4.0;
  int off_frames = 2;
  /// Contacts shorter than this are discarded (rig start/stop jolts, single glitches) (s).
  double min_contact_s = 0.15;
  /// A contact longer than this is discarded as not an impact (s), and the resting levels are
  /// learned again from the next `rest_frames` frames (a lasting baseline step would otherwise
  /// read as one endless contact).
  double max_contact_s = 4.0;
  /// Slow frames at the start used to learn the resting levels before any contact is detected.
  int rest_frames = 12;
  /// Exponential forgetting of the resting level and noise while out of contact (per frame; the
  /// cells drift by up to ~0.1 kPa/s with temperature).
  double rest_alpha = 0.1;
  /// Lower bounds of the resting noise per sensor (the sensors' resolution: 10 Pa cells summed,
  /// 1 mg accelerometer, microphone and capacitive frame statistics), so a flat sensor scores 0.
  double tactile_noise_floor_kpa = 0.1;
  double accel_noise_floor_g = 0.004;
  double acoustic_noise_floor = 1e-4;
  double capacitive_noise_floor = 1e-3;

  // --- Pre-processing and features ---
  /// Acoustic high-pass (2nd-order Butterworth, Hz) before the ZCR and the spectra.
  double acoustic_highpass_hz = 1000.0;
  /// Fixed FFT length of the Welch spectra (Hann window, 50 % overlap) of both fast channels.
  std::size_t nfft = 4096;
  /// Acoustic bands: `acoustic_bands` bands `band_width_hz` wide starting at
  /// `acoustic_first_band_hz`, each `band_hop_hz` after the previous (4096-8192, 6144-10240, ...,
  /// 14336-18432 Hz: 4-17 kHz overlapping by 2048 Hz). Capacitive: `capacitive_bands` bands of the
  /// same width and hop from 0 Hz (0-4096, ..., 16384-20480 Hz: 0-22 kHz).
  double acoustic_first_band_hz = 4096.0;
  double band_width_hz = 4096.0;
  double band_hop_hz = 2048.0;
  /// Band energies are reported as log10(energy + band_floor).
  double band_floor = 1e-12;
  /// Fraction of the maximum of the tactile sum whose first crossing gives "time to 80 %".
  double rise_fraction = 0.8;
};

/// Throws std::invalid_argument naming the field when a setting is impossible (e.g. a band above
/// the Nyquist frequency, nfft not a power of two).
void ValidateImpactPadFeatureConfig(const ImpactPadFeatureConfig& config);

/// One impact: the segment [start_s, end_s] = [onset - margin, offset + margin], the detected
/// contact [onset_s, offset_s], which sensors' scores crossed `on_score` during it, and its
/// features.
struct ImpactPadImpact {
  double start_s = 0, onset_s = 0, offset_s = 0, end_s = 0;
  std::array<bool, kImpactSensorCount> triggered{};
  std::array<double, kImpactPadFeatureCount> features{};
};

/// What a corrupted sensor reads instead of its signal (the robustness study).
enum class SensorCorruption : std::uint8_t { kNone = 0, kWhiteNoise = 1, kZeros = 2 };

/// The raw samples of one segment, for feature computation (slow and fast frames in
/// [start_s, end_s], in time order).
struct ImpactSegmentView {
  std::span<const core::ImpactPadSlowFrame> slow;
  std::span<const core::ImpactPadFastFrame> fast;
  double start_s = 0, onset_s = 0, offset_s = 0, end_s = 0;
};

/// Computes the features of one segment (the pre-processing included). With `corrupt` !=
/// kNone for a sensor, that sensor's samples are first replaced by zeros, or by Gaussian white
/// noise with the standard deviation of its own samples in the segment (drawn from `noise_seed`),
/// and only that sensor's block of `out` is written (the other entries are left untouched).
/// `sensor` = nullopt computes every feature of the clean signals.
class ImpactFeatureComputer {
 public:
  explicit ImpactFeatureComputer(const ImpactPadFeatureConfig& config);
  ~ImpactFeatureComputer();
  ImpactFeatureComputer(const ImpactFeatureComputer&) = delete;
  ImpactFeatureComputer& operator=(const ImpactFeatureComputer&) = delete;

  void Compute(const ImpactSegmentView& segment, std::span<double, kImpactPadFeatureCount> out);
  void ComputeCorrupted(const ImpactSegmentView& segment, ImpactSensor sensor, SensorCorruption corruption,
                        std::uint64_t noise_seed, std::span<double, kImpactPadFeatureCount> out);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Counts of what the stream saw.
struct ImpactPadStreamCounters {
  std::size_t slow_frames = 0, fast_frames = 0;
  std::size_t contacts = 0;   ///< contacts detected
  std::size_t impacts = 0;    ///< impacts emitted
  std::size_t too_short = 0;  ///< contacts discarded as shorter than min_contact_s
  std::size_t too_long = 0;   ///< contacts discarded as longer than max_contact_s
  std::size_t truncated = 0;  ///< contacts without the full margin of data before them
};

/// The causal segmenter + feature extractor. Frames must come in time order per clock, and a
/// slow frame at time t only after every fast frame before t (StepSlow checks both and throws
/// std::invalid_argument naming the frame index and time). Non-finite values throw as well
/// (policy: docs/impact_pad.md).
class ImpactPadStream {
 public:
  /// `history_s`: how much signal the stream keeps (>= max_contact_s + 2 margins + 1 s).
  explicit ImpactPadStream(const ImpactPadFeatureConfig& config, double history_s = 8.0);
  ~ImpactPadStream();
  ImpactPadStream(const ImpactPadStream&) = delete;
  ImpactPadStream& operator=(const ImpactPadStream&) = delete;

  void StepFast(const core::ImpactPadFastFrame& frame);
  /// Returns the impact completed by this frame, if any.
  std::optional<ImpactPadImpact> StepSlow(const core::ImpactPadSlowFrame& frame);
  /// Called at the end of the input: emits nothing (an impact without its trailing margin is
  /// counted as truncated), so batch and stream agree.
  void Finish();
  void Reset();

  [[nodiscard]] const ImpactPadStreamCounters& counters() const;
  /// The segment of the last emitted impact as views into the history (valid until the next Push).
  [[nodiscard]] ImpactSegmentView LastSegment() const;
  /// The feature computer the stream uses (for corrupted variants of the last segment).
  ImpactFeatureComputer& computer();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Feeds a whole recording (both clocks, each in time order) through an ImpactPadStream, merging
/// the clocks by time; `on_impact` sees each impact with its segment (for corrupted variants).
void ExtractImpacts(
    const ImpactPadFeatureConfig& config, std::span<const core::ImpactPadSlowFrame> slow,
    std::span<const core::ImpactPadFastFrame> fast,
    const std::function<void(const ImpactPadImpact&, const ImpactSegmentView&, ImpactFeatureComputer&)>& on_impact,
    ImpactPadStreamCounters* counters = nullptr);

}  // namespace underfoot::features
