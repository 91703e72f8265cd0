#include "foot_force_cli.hpp"

#include <fmt/format.h>

#include <iostream>
#include <stdexcept>

#include "underfoot/eval/html_report.hpp"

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
  app->add_flag("--quantise-8bit", quantise, "Quantise descriptor outputs to 8 bits as on the microcontroller");
  app->add_option("--warmup-strides", warmup, "Strides skipped at the start of each walk")
      ->check(CLI::Range(0, 100000));
}

features::StrideFeatureConfig FeatureOptions::Config() const {
  auto c = pipelines::DefaultFootForceFeatures(stride_samples);
  if (window != 0) c.window_length = window;
  if (window > stride_samples)
    throw std::invalid_argument(fmt::format("--window {} exceeds the stride length M = {}", window, stride_samples));
  c.points = points;
  c.feet = feet == "left" ? features::FeetMode::kLeft
                          : (feet == "right" ? features::FeetMode::kRight : features::FeetMode::kBoth);
  c.segmenter.mode =
      segmentation == "onset" ? core::SegmentationMode::kContactOnset : core::SegmentationMode::kFixedCount;
  c.quantise_8bit = quantise;
  c.segmenter.warmup_strides = warmup;
  return c;
}

std::vector<std::pair<std::string, std::string>> FeatureOptions::Describe(
    const features::StrideFeatureConfig& c) const {
  return {{"stride M", fmt::format("{} samples", stride_samples)},
          {"window N", fmt::format("{} samples", c.window_length)},
          {"points d", fmt::format("{}", c.points)},
          {"feet", feet},
          {"segmentation", segmentation},
          {"8-bit", quantise ? "yes" : "no"}};
}

void SimOptions::Add(CLI::App* app) {
  app->add_option("--seed", seed, "Simulator seed");
  app->add_option("--train-strides", train_strides, "Steady strides of each surface's training walk (trial 0)")
      ->check(CLI::Range(1, 100000));
  app->add_option("--test-strides", test_strides, "Steady strides of each surface's test walk (trial 1)")
      ->check(CLI::Range(1, 100000));
}

pipelines::SimulatedWalkPlan SimOptions::Plan() const {
  pipelines::SimulatedWalkPlan p;
  p.sim.seed = seed;
  p.train_strides = train_strides;
  p.test_strides = test_strides;
  return p;
}

io::FootForceRecording LoadOrSimulate(const std::string& input, const SimOptions& sim, Progress& progress,
                                      std::string& source) {
  if (!input.empty()) {
    source = input;
    return io::ReadFootForceCsv(input);
  }
  source = fmt::format("simulated walk (seed {}, {} + {} strides per surface)", sim.seed, sim.train_strides,
                       sim.test_strides);
  return pipelines::SimulateFootForceRecording(sim.Plan(), progress.Fn());
}

eval::FootForceEvaluation RunFootForceEvaluate(const io::FootForceRecording& rec,
                                               const features::StrideFeatureConfig& config, const FeatureOptions& fo,
                                               const std::string& source, const ResultFiles& out, std::uint64_t seed,
                                               Progress& progress) {
  const auto strides = pipelines::ExtractFootForceStrides(rec, config, progress.Fn());
  eval::FootForceProtocol protocol;
  protocol.seed = seed;
  const auto e = eval::EvaluateFootForce(strides, protocol, progress.Fn());
  std::cout << eval::FormatFootForceTables(e) << std::flush;
  if (!out.json.empty()) {
    auto j = eval::FootForceEvaluationToJson(e);
    j["source"] = source;
    j["strides_extracted"] = strides.rows();
    out.WriteJson(j.dump(1) + "\n", "JSON result");
  }
  out.WriteHtml(
      [&](const std::string& path) {
        eval::ReportContext ctx;
        ctx.source = source;
        ctx.settings = fo.Describe(config);
        eval::WriteFootForceReport(path, e, ctx);
      },
      "HTML report");
  return e;
}

}  // namespace underfoot::cli
