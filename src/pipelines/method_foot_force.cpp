// The foot-force method as a recipe (recipes/foot_force.toml, docs/foot_force.md): a simulated walk
// or a recording, stride features from the streaming extractor the robot runs, and the kNN
// evaluation in the method's shapes (a)-(d).
#include <fmt/format.h>

#include <array>
#include <memory>
#include <sstream>

#include "underfoot/eval/foot_force_eval.hpp"
#include "underfoot/eval/html_report.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/method.hpp"

namespace underfoot::pipelines {

void Describe(FootForceFeatureConfig& p, ConfigVisitor& v) {
  static constexpr std::array<std::string_view, 3> kFeet = {"left", "right", "both"};
  static constexpr std::array<std::string_view, 2> kSegmentation = {"onset", "fixed"};
  v.Table("features", "the stride features: sliding-window descriptors sampled at d points per stride");
  v.Count("stride_samples", p.stride_samples, 4, 512, "stride length M in samples (190 frames x 20 ms at 20 Hz = 76)");
  v.Count("window", p.window, 0, 512, "sliding window N in samples (0 = M/2)");
  v.Count("points", p.points, 2, 64, "points d sampled per descriptor curve and foot");
  v.Choice("feet", p.feet, kFeet, "the feet in the feature vector");
  v.Choice("segmentation", p.segmentation, kSegmentation, "onset (foot-contact onset) or fixed (every M samples)");
  v.Flag("quantise_8bit", p.quantise_8bit, "quantise descriptor outputs to 8 bits as on the microcontroller");
  v.Count("warmup_strides", p.warmup_strides, 0, 100000, "strides skipped at the start of each walk");
}

MethodReport EvaluateFootForceRecording(const io::FootForceRecording& rec, const FootForceFeatureConfig& params,
                                        const std::string& source, std::uint64_t seed, const MethodProgress& progress) {
  const auto config = params.Config();
  const auto strides = ExtractFootForceStrides(rec, config, progress);
  eval::FootForceProtocol protocol;
  protocol.seed = seed;
  auto e = std::make_shared<eval::FootForceEvaluation>(eval::EvaluateFootForce(strides, protocol, progress));
  MethodReport report;
  report.name = "foot_force";
  report.tables = eval::FormatFootForceTables(*e);
  auto j = eval::FootForceEvaluationToJson(*e);
  j["source"] = source;
  j["strides_extracted"] = strides.rows();
  report.json = j.dump(1) + "\n";
  eval::ReportContext ctx;
  ctx.source = source;
  ctx.settings = params.Settings(config);
  report.write_html = [e, ctx](const std::filesystem::path& path) { eval::WriteFootForceReport(path, *e, ctx); };
  report.json_label = "JSON result";
  report.html_label = "HTML report";
  return report;
}

namespace {

constexpr std::array<std::string_view, 1> kStudyBlocks = {"protocols"};

class FootForceMethod final : public Method {
 public:
  [[nodiscard]] std::string_view Name() const override { return "foot_force"; }
  [[nodiscard]] std::string_view Doc() const override { return "foot_force.md"; }
  [[nodiscard]] std::span<const std::string_view> StudyBlocks() const override { return kStudyBlocks; }

  void Describe(ConfigVisitor& v) override {
    v.Table("simulator", "the source without --data: the seeded walk on five surfaces (docs/sim_foot_force.md)");
    v.Seed("seed", plan_.sim.seed, "seeds the simulated walk");
    v.Integer("train_strides", plan_.train_strides, 1, 100000,
              "steady strides of each surface's training walk (trial 0)");
    v.Integer("test_strides", plan_.test_strides, 1, 100000, "steady strides of each surface's test walk (trial 1)");
    pipelines::Describe(features_, v);
    v.Table("study",
            "the evaluation in the method's shapes (a)-(d): one-vs-one, one-vs-all, fused vote, per descriptor");
    v.Seed("seed", seed_, "seeds the evaluation's folds");
    static constexpr std::array<std::string_view, 6> kDescriptors = {"fused", "rms", "mav", "var", "wl", "var_centred"};
    v.Table("train", "the online recognizer `train -i RECORDING` writes: one reference pattern per surface");
    v.Choice("descriptor", descriptor_, kDescriptors, "fused (the four published descriptors' vote) or one of them");
    v.Count("max_strides", max_strides_, 0, 1000000, "training strides per surface (0 = all of the first trial)");
  }

  std::string Train(const MethodEnv& env, const std::filesystem::path& out) override {
    if (env.data.empty()) throw std::invalid_argument("train --setup foot_force needs -i/--input (a recording CSV)");
    const auto config = features_.Config();
    std::vector<features::Descriptor> descs;
    if (descriptor_ == "fused") {
      descs.assign(features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end());
    } else {
      descs.push_back(*features::DescriptorFromName(descriptor_));
    }
    const auto rec = io::ReadFootForceCsv(env.data);
    const auto strides = ExtractFootForceStrides(rec, config, env.progress);
    auto model = TrainFootForceModel(strides, config, descs, max_strides_);
    model.training_source = env.data.string();
    SaveFootForceModel(out, model);
    return fmt::format("wrote {}: {} surfaces, {} descriptor(s), {} training strides, {} values per pattern\n",
                       out.string(), model.classes.size(), model.descriptors.size(), model.training_strides,
                       model.dim());
  }

  MethodReport RunStudies(const MethodEnv& env) override {
    std::string source;
    io::FootForceRecording rec;
    if (!env.data.empty()) {
      source = env.data.string();
      rec = io::ReadFootForceCsv(env.data);
    } else {
      source = fmt::format("simulated walk (seed {}, {} + {} strides per surface)", plan_.sim.seed, plan_.train_strides,
                           plan_.test_strides);
      rec = SimulateFootForceRecording(plan_, env.progress);
    }
    return EvaluateFootForceRecording(rec, features_, source, seed_, env.progress);
  }

 private:
  SimulatedWalkPlan plan_;
  FootForceFeatureConfig features_;
  std::uint64_t seed_ = 1;
  std::string descriptor_ = "fused";
  std::size_t max_strides_ = 150;
};

}  // namespace

std::unique_ptr<Method> MakeFootForceMethod() { return std::make_unique<FootForceMethod>(); }

}  // namespace underfoot::pipelines
