#pragma once
/// The foot-force setup's options and evaluation, shared by simulate, train, evaluate and demo.
#include <CLI/CLI.hpp>
#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "command.hpp"
#include "underfoot/eval/foot_force_eval.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::cli {

/// The stride features' options (--stride-samples, --window, --points, --feet, --segmentation,
/// --quantise-8bit, --warmup-strides).
struct FeatureOptions {
  std::size_t stride_samples = 76;
  std::size_t window = 0;  // 0 = M/2
  std::size_t points = 20;
  std::string feet = "both";
  std::string segmentation = "onset";
  bool quantise = false;
  std::size_t warmup = 2;

  void Add(CLI::App* app);
  [[nodiscard]] features::StrideFeatureConfig Config() const;
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> Describe(const features::StrideFeatureConfig& c) const;
};

/// The simulated walk's options (--seed, --train-strides, --test-strides).
struct SimOptions {
  std::uint64_t seed = 1;
  int train_strides = 160;
  int test_strides = 110;
  void Add(CLI::App* app);
  [[nodiscard]] pipelines::SimulatedWalkPlan Plan() const;
};

/// The recording at `input`, or the simulated walk when it is empty; `source` says which.
io::FootForceRecording LoadOrSimulate(const std::string& input, const SimOptions& sim, Progress& progress,
                                      std::string& source);

/// Strides, the evaluation of docs/foot_force.md, its tables on stdout, the JSON and the report.
eval::FootForceEvaluation RunFootForceEvaluate(const io::FootForceRecording& rec,
                                               const features::StrideFeatureConfig& config, const FeatureOptions& fo,
                                               const std::string& source, const ResultFiles& out, std::uint64_t seed,
                                               Progress& progress);

}  // namespace underfoot::cli
