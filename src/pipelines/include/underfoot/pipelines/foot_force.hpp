#pragma once
/// The foot-force setup end to end (docs/foot_force.md): recording -> stride features (the very
/// streaming code the robot runs) -> kNN evaluation in the method's shapes -> a model of one
/// reference pattern per surface and descriptor -> online recognition of a live stream.
#include <array>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/eval/foot_force_eval.hpp"
#include "underfoot/features/stride_features.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/train/knn_train.hpp"
#include "underfoot/sim/foot_force_sim.hpp"

namespace underfoot::pipelines {

/// Host capacities of the streaming extractor: N <= 512, strides <= 1024 samples, d <= 64.
inline constexpr std::size_t kFootForceMaxWindow = 512, kFootForceMaxStride = 1024, kFootForceMaxPoints = 64;
using FootForceExtractor =
    features::StrideFeatureExtractor<kFootForceMaxWindow, kFootForceMaxStride, kFootForceMaxPoints>;

/// Defaults of the method for a stride of M samples: N = M/2, fixed-count length M, plausible
/// onset-stride range [M/2, 2M].
features::StrideFeatureConfig DefaultFootForceFeatures(std::size_t stride_samples = 76);

/// The stride features' parameters as a recipe ([features] of recipes/foot_force.toml) or the
/// command line (--stride-samples, --window, ...) gives them.
struct FootForceFeatureConfig {
  std::size_t stride_samples = 76;     ///< M
  std::size_t window = 0;              ///< N; 0 = M/2
  std::size_t points = 20;             ///< d per foot
  std::string feet = "both";           ///< left, right or both
  std::string segmentation = "onset";  ///< onset (foot-contact onset) or fixed (every M samples)
  bool quantise_8bit = false;
  std::size_t warmup_strides = 2;

  /// The extractor's configuration. Throws std::invalid_argument when N > M.
  [[nodiscard]] features::StrideFeatureConfig Config() const;
  /// (name, value) rows for a report's settings table.
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> Settings(const features::StrideFeatureConfig& c) const;
};

inline constexpr const char* kFootForceModelKind = "foot_force";

struct SimulatedWalkPlan {
  sim::FootForceSimConfig sim{};
  /// Steady strides of the training walk (trial 0) and of the test walk (trial 1) per surface.
  int train_strides = 160;
  int test_strides = 110;
};

/// Two walks per surface (trial 0 for training, trial 1 for test) as a recording.
io::FootForceRecording SimulateFootForceRecording(const SimulatedWalkPlan& plan, const eval::ProgressFn& progress = {});

/// Runs the streaming extractor over every trial; a trial's accepted strides become rows.
/// Throws std::invalid_argument when the configuration is invalid.
eval::FootForceStrides ExtractFootForceStrides(const io::FootForceRecording& recording,
                                               const features::StrideFeatureConfig& config,
                                               const eval::ProgressFn& progress = {});

/// The online recognizer as plain data: one reference pattern per surface for each descriptor.
struct FootForceModel {
  std::vector<std::string> classes;
  features::StrideFeatureConfig features{};
  std::vector<features::Descriptor> descriptors;
  /// references[i]: num_classes rows of dim values for descriptors[i].
  std::vector<models::train::LabelledSet> references;
  std::uint64_t seed = 1;
  std::size_t training_strides = 0;
  std::string training_source;

  [[nodiscard]] std::size_t dim() const;
};

/// One reference pattern (class mean) per surface and descriptor from the training strides
/// (each surface's first trial, at most `max_per_class` strides of it; 0 = all). Throws
/// std::invalid_argument for fewer than 2 or more than 32 surfaces ("needs at least 2 surfaces,
/// the recording has 1: 'foam'"), and io::ModelFileError for a model ValidateFootForceModel refuses.
FootForceModel TrainFootForceModel(const eval::FootForceStrides& strides, const features::StrideFeatureConfig& config,
                                   const std::vector<features::Descriptor>& descriptors, std::size_t max_per_class = 0);

/// The one check of a foot-force model, used by training, SaveFootForceModel (nothing the loader
/// would refuse is written), the loader (hence `stream`) and `export`. Throws io::ModelFileError
/// "name: field 'F': problem". The rule and its bounds (docs/formats.md, "foot_force model"):
/// - classes: 2..32 (models::kMaxClasses) surface names, each passing io::CheckName, no duplicates;
/// - features: what the host extractor takes (window 2..512, points 2..64, strides of up to 1024
///   samples, min_stride_samples >= points / 2, the segmenter's own rules), adc_max in (0, 65535];
/// - recognizer.descriptors: 1..5 known descriptors, no duplicates, one pattern list each;
/// - references: exactly one row per surface and descriptor, dim = 2 x points (one foot: points),
///   every value finite and within the 32-bit float range.
/// So a model holds at most 5 x 32 x 128 values (160 KB), and its extractor is the host's fixed one.
void ValidateFootForceModel(const FootForceModel& m, const std::string& name);

nlohmann::json FootForceModelToJson(const FootForceModel& m);
/// Parses and validates (ValidateFootForceModel); throws io::ModelFileError naming `name` and the field.
FootForceModel FootForceModelFromJson(const nlohmann::json& j, const std::string& name);
void SaveFootForceModel(const std::filesystem::path& path, const FootForceModel& m);
FootForceModel LoadFootForceModel(const std::filesystem::path& path);

/// A recognised stride.
struct StrideRecognition {
  std::int32_t label = 0;
  /// Fused vote shares over the descriptors (num_classes values, valid until the next Step).
  std::span<const double> probabilities;
  std::size_t stride_samples = 0;
};

/// Streaming recognizer over a loaded model (which must outlive it). Step() never allocates (a test
/// proves it).
class FootForceRecognizer {
 public:
  explicit FootForceRecognizer(const FootForceModel& model);
  /// One sample of both feet (ADC counts); returns a recognition when a steady stride ends.
  std::optional<StrideRecognition> Step(std::int32_t left, std::int32_t right);
  void Reset();
  [[nodiscard]] const FootForceModel& model() const { return model_; }

 private:
  const FootForceModel& model_;
  FootForceExtractor extractor_;
  std::vector<models::KnnModelView> views_;
  std::vector<double> votes_;
  std::vector<double> proba_;
  core::SplitMix64 rng_;
};

}  // namespace underfoot::pipelines
