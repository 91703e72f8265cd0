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
/// --quantise-8bit, --warmup-strides): the recipe's [features] keys on the command line.
struct FeatureOptions : pipelines::FootForceFeatureConfig {
  void Add(CLI::App* app);
  /// The options given on `app`'s command line as recipe keys ("features.window = 30\n"), to read
  /// over recipes/foot_force.toml.
  [[nodiscard]] std::string Overrides(const CLI::App& app) const;
};

/// The simulated walk's options (--seed, --train-strides, --test-strides).
struct SimOptions {
  std::uint64_t seed = 1;
  int train_strides = 160;
  int test_strides = 110;
  void Add(CLI::App* app);
  /// The options given as recipe keys (--seed seeds the simulator and the evaluation's folds alike).
  [[nodiscard]] std::string Overrides(const CLI::App& app) const;
  [[nodiscard]] pipelines::SimulatedWalkPlan Plan() const;
};

}  // namespace underfoot::cli
