// The skin-vibration method as a recipe (recipes/skin_vibration.toml, docs/skin_vibration.md): the
// skin simulator's records, the descriptor sets and the study blocks; with a recorded dataset
// (HapMat), the texture study on real IMU recordings.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <memory>
#include <stdexcept>

#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"

namespace underfoot::pipelines {
namespace {

constexpr std::array<std::string_view, 6> kStudyBlocks = {"texture",  "weight", "categories",
                                                          "hardness", "pairs",  "open_set"};
constexpr std::array<std::string_view, 2> kCovariances = {"diagonal", "full"};
constexpr auto kDescriptorSets = [] {
  std::array<std::string_view, features::kSkinDescriptorSets.size()> names{};
  for (std::size_t i = 0; i < names.size(); ++i) names[i] = features::kSkinDescriptorSets[i].name;
  return names;
}();

class SkinVibrationMethod final : public Method {
 public:
  SkinVibrationMethod() {
    blocks_.assign(kStudyBlocks.begin(), kStudyBlocks.end());
    covariance_ = study_.mixture.covariance == models::train::CovarianceType::kDiagonal ? "diagonal" : "full";
  }

  [[nodiscard]] const SkinVibrationOptions& Options() const { return study_; }
  [[nodiscard]] std::string_view Name() const override { return "skin_vibration"; }
  [[nodiscard]] std::string_view Doc() const override { return "skin_vibration.md"; }
  [[nodiscard]] std::span<const std::string_view> StudyBlocks() const override { return kStudyBlocks; }

  void Describe(ConfigVisitor& v) override {
    v.Table("simulator", "the source: the seeded artificial-skin simulator (docs/sim_skin_slide.md)");
    v.Seed("seed", study_.sim.seed, "seeds every record of the simulator");
    v.Integer("trials", study_.trials, 5, 100000, "trials per texture, weight and behaviour (the method's 15)");
    v.Real("noise_scale", study_.sim.noise_scale, 0.0, 100.0,
           "the accelerometer and force-sensor noise (1 = nominal, 0 = noise-free but quantised)");

    v.Table("mixture", "the EM Gaussian mixtures of the category and pairwise studies");
    v.Choice("covariance", covariance_, kCovariances, "diagonal (WEKA's EM, the method's tool) or full");
    v.Integer("n_init", study_.mixture.n_init, 1, 1000, "k-means++ starts, the best lower bound kept");
    v.Integer("max_iter", study_.mixture.max_iter, 0, 100000, "EM iterations at most");

    v.Table("study", "the study blocks and their splits (docs/skin_vibration.md)");
    v.Choices("blocks", blocks_, kStudyBlocks, false, "the study blocks to run");
    v.Real("texture_train_fraction", study_.texture_train_fraction, 0.05, 0.95, "training share of the texture study");
    v.Real("weight_train_fraction", study_.weight_train_fraction, 0.05, 0.95, "training share of the weight study");
    v.Count("cv_folds", study_.cv_folds, 2, 100, "folds of the grid search's cross-validation");
    v.Count("cv_repeats", study_.cv_repeats, 1, 1000, "repeats of the grid search's cross-validation");
    v.Count("split_repeats", study_.split_repeats, 1, 1000, "independent splits of the texture and weight studies");
    v.Count("open_set_trees", study_.open_set_trees, 1, 10000, "trees of the open_set block's random forest");
    v.Choice("weight_descriptor", study_.weight_descriptor, kDescriptorSets,
             "the descriptor set of the weight, category and unseen-weight studies");
    v.Reals("unseen_weights_kg", study_.unseen_weights_kg, 0.01, 100.0,
            "weights of fresh trials assigned to the nearest category");
    v.Count("hardness_folds", study_.hardness_folds, 2, 100, "folds of the hardness study");
    v.Count("hardness_repeats", study_.hardness_repeats, 1, 100000, "repeats of the hardness folds");
    v.Count("hardness_inner_folds", study_.hardness_inner_folds, 2, 100, "inner folds of its grid search");
    v.Seed("seed", study_.seed, "seeds the splits, the folds and the mixtures' starts");

    v.Table("recorded", "with --data, a HapMat-layout dataset (docs/skin_vibration.md, \"HapMat\")");
    v.Real("window_s", recorded_.window_s, 0.01, 100.0, "window length");
    v.Count("time_blocks", recorded_.blocks, 2, 100, "contiguous time blocks per recording, one test block per fold");
    v.Count("guard_windows", recorded_.guard_windows, 0, 1000, "windows dropped on each side of the test block");
    v.Seed("seed", recorded_.seed, "seeds the shuffled comparison split");
  }

  MethodReport RunStudies(const MethodEnv& env) override {
    MethodReport report;
    if (!env.data.empty()) {
      auto options = recorded_;
      options.threads = env.threads;
      options.progress = env.progress;
      auto r = std::make_shared<HapMatResults>(RunHapMatStudy(env.data, options));
      report.name = "skin_vibration_hapmat";
      report.tables = FormatHapMatTables(*r);
      report.json = ToJson(*r).dump(1) + "\n";
      report.write_html = [r](const std::filesystem::path& path) { WriteHapMatHtml(*r, path); };
      return report;
    }
    auto options = study_;
    options.mixture.covariance =
        covariance_ == "diagonal" ? models::train::CovarianceType::kDiagonal : models::train::CovarianceType::kFull;
    options.studies = env.studies.empty() ? blocks_ : env.studies;
    options.threads = env.threads;
    options.progress = env.progress;
    auto r = std::make_shared<SkinVibrationResults>(RunSkinVibrationStudies(options));
    report.name = "skin_vibration";
    report.tables = FormatSkinVibrationTables(*r);
    report.json = ToJson(*r).dump(1) + "\n";
    report.write_html = [r](const std::filesystem::path& path) { WriteSkinVibrationHtml(*r, path); };
    return report;
  }

 private:
  SkinVibrationOptions study_;
  HapMatOptions recorded_;
  std::string covariance_;
  std::vector<std::string> blocks_;
};

}  // namespace

std::unique_ptr<Method> MakeSkinVibrationMethod() { return std::make_unique<SkinVibrationMethod>(); }

SkinVibrationOptions SkinVibrationProtocol(bool quick) {
  const auto recipe =
      ParseMethodRecipe(std::string(*BuiltInRecipe("skin_vibration")), "recipes/skin_vibration.toml", quick);
  auto options = static_cast<const SkinVibrationMethod&>(*recipe.method).Options();
  options.studies.clear();  // every block
  return options;
}

}  // namespace underfoot::pipelines
