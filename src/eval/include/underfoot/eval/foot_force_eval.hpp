#pragma once
/// Evaluation of the foot-force method in its published shapes (docs/foot_force.md):
/// (a) binary one-vs-one: a positive surface (hard-smooth wood) against each other surface,
///     150 + 150 training and 100 + 100 test strides; accuracy (TP+TN)/(P+N) and precision
///     TP/(TP+FP) per negative surface x descriptor x k, k in {1,3,5,7,9,11};
/// (b) multi-class one-vs-all: 150 training and 25 test strides per surface; a row-normalised
///     confusion matrix per descriptor; accuracy = mean of the diagonal;
/// (c) fused descriptor: four kNN (k = 3), one per descriptor, combined by FuseDescriptorVotes;
///     confusion matrix, per-class precision and average precision;
/// plus (d) the online recognizer: k = 1 against one reference pattern (class mean) per surface,
///     per descriptor and fused, on the same test strides as (b).
/// Training strides come from each surface's first trial, test strides from its later trials (a
/// different walk); a surface with a single trial is split in time (first strides train).
#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "underfoot/eval/metrics.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"

namespace underfoot::eval {

/// Per-stride feature vectors of a recording, one matrix per descriptor (rows x dim, row-major).
struct FootForceStrides {
  std::vector<std::string> classes;
  std::size_t dim = 0;
  std::size_t points = 0;  ///< d points per foot
  std::vector<std::int32_t> labels;
  std::vector<int> trials;
  std::vector<std::size_t> stride_lengths;
  std::array<std::vector<double>, features::kNumDescriptors> features;

  [[nodiscard]] std::size_t rows() const { return labels.size(); }
  [[nodiscard]] const double* Row(features::Descriptor d, std::size_t r) const {
    return features[static_cast<std::size_t>(d)].data() + r * dim;
  }
};

struct FootForceProtocol {
  std::string positive = "hard_smooth_wood";
  std::size_t binary_train_per_class = 150;
  std::size_t binary_test_per_class = 100;
  std::size_t multi_train_per_class = 150;
  std::size_t multi_test_per_class = 25;
  std::vector<std::size_t> ks = {1, 3, 5, 7, 9, 11};
  /// k of the per-descriptor confusion matrices of (b) and of the fused classifiers of (c).
  std::size_t multi_k = 3;
  std::vector<features::Descriptor> descriptors = {features::kPublishedDescriptors.begin(),
                                                   features::kPublishedDescriptors.end()};
  /// Seed of the random choice among tied classes in the fused vote.
  std::uint64_t seed = 1;
};

struct BinaryResult {
  std::string negative;
  features::Descriptor descriptor;
  std::size_t k;
  BinaryCounts counts;
};

struct MultiClassResult {
  std::string name;  ///< "rms", ..., "fused", "online_rms", ..., "online_fused"
  std::size_t k;
  ConfusionMatrix confusion;
};

struct FootForceEvaluation {
  FootForceProtocol protocol;
  std::vector<std::string> classes;
  std::size_t dim = 0;
  std::size_t points = 0;
  std::vector<BinaryResult> binary;
  /// (b) accuracy per descriptor (outer) and k (inner, protocol.ks order).
  std::vector<std::vector<double>> multi_accuracy_by_k;
  /// (b) per descriptor at multi_k, then (c) "fused", then (d) online per descriptor and fused.
  std::vector<MultiClassResult> multiclass;
  /// Mean training feature vector per descriptor (kNumDescriptors) and class, for the report.
  std::array<std::vector<std::vector<double>>, features::kNumDescriptors> class_mean_curves;
  std::array<std::vector<std::vector<double>>, features::kNumDescriptors> class_std_curves;
  std::vector<std::string> notes;

  [[nodiscard]] const MultiClassResult& Find(const std::string& name) const;
};

/// Progress callback: (stage, done, total).
using ProgressFn = std::function<void(const std::string&, std::size_t, std::size_t)>;

/// Runs (a)-(d). Throws std::invalid_argument naming the surface when it lacks the strides the
/// protocol needs, or the positive surface is missing.
FootForceEvaluation EvaluateFootForce(const FootForceStrides& strides, const FootForceProtocol& protocol,
                                      const ProgressFn& progress = {});

/// The tables of (a)-(d) as fixed-width text.
std::string FormatFootForceTables(const FootForceEvaluation& e);

nlohmann::json FootForceEvaluationToJson(const FootForceEvaluation& e);

}  // namespace underfoot::eval
