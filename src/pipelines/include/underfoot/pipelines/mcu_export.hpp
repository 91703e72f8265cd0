#pragma once
/// `underfoot export` (issue 7, docs/mcu.md): a trained model file as a C++ header of `constexpr`
/// data for the heap-free core on a microcontroller, the exact RAM of the state the model needs
/// there, and optionally a test input as a header (the buffer that stands in for the ADC) with the
/// host's outputs on it, in the firmware's output format, for the emulator comparison.
///
/// Kinds:
/// - foot_force: the stride configuration, the reference patterns (float) of each descriptor and
///   the fused vote's seed, for features::CompactStrideFeatureExtractor<float> + kNN (k = 1) +
///   models::FuseDescriptorVotes. Input: a foot-force recording CSV (every row, in file order, as
///   one stream of (left, right) ADC counts). Host output: pipelines::FootForceRecognizer.
/// - impact_pad: the random forest in the compact layout (models/compact_forest.hpp: internal
///   nodes only, one shared leaf per class), float or int16 thresholds, and the memory function.
///   Input: an impact-pad frame recording (`underfoot simulate impact_pad`); the host computes
///   the 81 features of each impact (pipelines::ImpactPadRecognizer), which become the input
///   header's rows. Host output: that recognizer's probabilities and memory.
/// - wheel_energy: the front end (motor Kalman filters, K_e), the live sampler's rules, the
///   surface models with their spreads and the membership memory, for
///   features::WheelEnergyLiveSampler<float> + models::SurfaceMembershipClassifier. Input: a
///   wheel-energy frame recording (`underfoot simulate wheel_energy`; commands are ignored: the
///   firmware recognises the model's surfaces). Host output: the same sampler and classifier in
///   double, per used sample.
/// - classifier (a file of io::SaveClassifier holding an RBF SVM): the support vectors,
///   coefficients, offsets, Platt sigmoids and standardisation, for models::SvmRbfPredictProba.
///   Input: a numeric CSV of feature rows. Host output: libsvm's probabilities (SvmClassifier).
///
/// Output lines, shared by the host file and the firmware (docs/mcu.md):
///   foot_force:   "stride <n> sample <i> label <c> p <hex float> x classes"
///   impact_pad:   "impact <n> label <c> memory <c> p <hex> x classes m <hex> x classes"
///   wheel_energy: "sample <frame> label <c> m <hex> x surfaces"
///   svm, forest:  "row <n> label <c> p <hex> x classes"
/// where <hex> is the IEEE-754 bit pattern of the float value (8 hex digits).
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "underfoot/models/train/compact_forest_build.hpp"

namespace underfoot::pipelines {

enum class McuTarget { kCortexM4, kCortexM0Plus };

/// "cortex-m4" / "cortex-m0plus"; throws std::invalid_argument for another name.
McuTarget McuTargetFromName(const std::string& name);
const char* McuTargetName(McuTarget t);

struct McuExportOptions {
  McuTarget target = McuTarget::kCortexM4;
  /// impact_pad: int16 fixed-point thresholds and features (the loss is reported on the input).
  bool fixed_point = false;
  /// Optional test input (see the kinds above) and how much of it to use (0 = all): samples for
  /// foot_force, impacts for impact_pad, frames for wheel_energy.
  std::filesystem::path input;
  std::size_t max_input = 0;
};

struct McuExport {
  std::string kind;
  std::string header;        ///< the model header
  std::string input_header;  ///< the input buffer header ("" without an input)
  std::string host_output;   ///< the host's output lines on the input ("" without an input)
  /// Exact static RAM of the model's state on the target (sizeof of the state types; the header
  /// static_asserts it), and the bytes of constexpr model data.
  std::size_t state_ram_bytes = 0;
  std::size_t model_data_bytes = 0;
  /// Human-readable lines: what was exported, the sizes, the fixed-point loss.
  std::vector<std::string> report;
};

/// Reads and validates the model file (io::ModelFileError naming the file and field on damage),
/// and the input if given (errors name the file and line).
McuExport ExportModelForMcu(const std::filesystem::path& model_path, const McuExportOptions& options);

/// The header of a bare random forest (kind "forest"): the layout the impact_pad header uses,
/// without the memory function. For the size comparison with emlearn (docs/mcu.md).
std::string CompactForestHeader(const models::train::CompactForest& forest, const std::vector<std::string>& classes,
                                bool fixed_point, const std::string& source, McuTarget target);

/// An input header of feature rows (kImpacts x kDim floats), as the impact_pad export writes it.
std::string FeatureRowsHeader(const std::vector<std::vector<float>>& rows, const std::string& kind,
                              const std::string& source);

/// The 8 hex digits of the float nearest v (the output lines' number format).
std::string McuFloatBits(double v);

}  // namespace underfoot::pipelines
