#include "foot_force_cli.hpp"

#include <fmt/format.h>

#include <iostream>
#include <stdexcept>

namespace underfoot::cli {

void FeatureOptions::Add(CLI::App* app) {
  app->add_option("--stride-samples", stride_samples,
                  "Stride length M in samples (190 frames x 20 ms at 20 Hz = 76; at least --points / 2, as a stride "
                  "holds d points)")
      ->check(CLI::Range(4, 512));
  app->add_option("--window", window, "Sliding window N in samples (default M/2)")->check(CLI::Range(0, 512));
  app->add_option("--points", points, "Points d sampled per descriptor curve and foot")->check(CLI::Range(2, 64));
  app->add_option("--feet", feet, "Feet in the feature vector")->check(CLI::IsMember({"left", "right", "both"}));
  app->add_option("--segmentation", segmentation,
                  "Stride segmentation: onset (foot-contact onset) or fixed (every M samples)")
      ->check(CLI::IsMember({"onset", "fixed"}));
  app->add_flag("--quantise-8bit", quantise_8bit, "Quantise descriptor outputs to 8 bits as on the microcontroller");
  app->add_option("--warmup-strides", warmup_strides, "Strides skipped at the start of each walk")
      ->check(CLI::Range(0, 100000));
}

std::string FeatureOptions::Overrides(const CLI::App& app) const {
  std::string t;
  const auto set = [&](const char* flag, const std::string& line) {
    if (app.count(flag) != 0) t += line + "\n";
  };
  set("--stride-samples", fmt::format("features.stride_samples = {}", stride_samples));
  set("--window", fmt::format("features.window = {}", window));
  set("--points", fmt::format("features.points = {}", points));
  set("--feet", fmt::format("features.feet = \"{}\"", feet));
  set("--segmentation", fmt::format("features.segmentation = \"{}\"", segmentation));
  set("--quantise-8bit", fmt::format("features.quantise_8bit = {}", quantise_8bit));
  set("--warmup-strides", fmt::format("features.warmup_strides = {}", warmup_strides));
  return t;
}

void SimOptions::Add(CLI::App* app) {
  app->add_option("--seed", seed, "Simulator seed");
  app->add_option("--train-strides", train_strides, "Steady strides of each surface's training walk (trial 0)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--test-strides", test_strides, "Steady strides of each surface's test walk (trial 1)")
      ->check(CLI::Range(1, 100000));
}

std::string SimOptions::Overrides(const CLI::App& app) const {
  std::string t;
  if (app.count("--seed") != 0) t += fmt::format("simulator.seed = {}\nstudy.seed = {}\n", seed, seed);
  if (app.count("--train-strides") != 0) t += fmt::format("simulator.train_strides = {}\n", train_strides);
  if (app.count("--test-strides") != 0) t += fmt::format("simulator.test_strides = {}\n", test_strides);
  return t;
}

pipelines::SimulatedWalkPlan SimOptions::Plan() const {
  pipelines::SimulatedWalkPlan p;
  p.sim.seed = seed;
  p.train_strides = train_strides;
  p.test_strides = test_strides;
  return p;
}

}  // namespace underfoot::cli
