// The impact-pad method as a recipe (recipes/impact_pad.toml, docs/impact_pad.md): the simulator's
// protocol, the 81-feature front end and the study blocks, every parameter declared once.
#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <stdexcept>

#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/method.hpp"

namespace underfoot::pipelines {
namespace {

constexpr std::array<std::string_view, 7> kStudyBlocks = {"compare", "changes", "sensors", "corruption",
                                                          "pca",     "trials",  "open_set"};
constexpr std::array<std::string_view, 3> kMemoryForms = {"linear", "polynomial", "exponential"};

class ImpactPadMethod final : public Method {
 public:
  ImpactPadMethod() { blocks_.assign(kStudyBlocks.begin(), kStudyBlocks.end()); }

  [[nodiscard]] std::string_view Name() const override { return "impact_pad"; }
  [[nodiscard]] std::string_view Doc() const override { return "impact_pad.md"; }
  [[nodiscard]] std::span<const std::string_view> StudyBlocks() const override { return kStudyBlocks; }

  void Describe(ConfigVisitor& v) override {
    v.Table("simulator", "the source: the seeded impact-pad simulator (docs/sim_impact_pad.md)");
    v.Integer("trials", data_.trials, 1, 1000, "trials per terrain (the protocol's 5)");
    v.Integer("sets", data_.sets, 1, 1000, "sets per trial (the protocol's 4): 20 runs per terrain");
    v.Integer("impacts_per_run", data_.sim.impacts_per_run, 1, 100000, "impacts per run (the protocol's 25)");
    v.Seed("seed", data_.sim.seed, "seeds every run of the simulator");
    v.Real("ambient_noise_scale", data_.sim.ambient_noise_scale, 0.0, 100.0,
           "the ambient machine noise on the microphone and the capacitive line (1 = nominal)");

    v.Table("memory", "the memory function over consecutive impacts (docs/impact_pad.md, Eq. 2)");
    v.Choice("form", memory_form_, kMemoryForms, "f1 linear, f2 polynomial or f3 exponential");
    v.Real("a", study_.memory.a, 1e-9, 1e9, "f1's constant");
    v.Real("b", study_.memory.b, 1e-9, 1e9, "f2's constant");

    v.Table("study", "the study blocks and the grouped evaluation (a run's impacts never straddle train and test)");
    v.Choices("blocks", blocks_, kStudyBlocks, false, "the study blocks to run");
    v.Count("repetitions", study_.repetitions, 1, 100000,
            "repetitions of the grouped split, model comparison and change frequency (published: 100)");
    v.Count("study_repetitions", study_.study_repetitions, 1, 100000,
            "repetitions of the sensor-subset, corruption and PCA studies");
    v.Count("test_groups_per_class", study_.test_groups_per_class, 1, 1000,
            "runs per terrain held out in each repetition (4 of 20)");
    v.Count("trees", study_.trees, 1, 10000, "trees of the random forest");
    v.Seed("seed", study_.seed, "seeds the splits and the models");
    v.Real("svm_c", study_.svm_c, 1e-9, 1e9, "the RBF SVM's C");
    v.Real("svm_gamma", study_.svm_gamma, 0.0, 1e9, "the RBF SVM's gamma (0 = 1 / number of features)");
    v.Integers("changes_per_1000", study_.changes_per_1000, 1, 999,
               "terrain changes per 1000 impacts of the change-frequency study");
    v.Reals("corruption_ratios", study_.corruption_ratios, 0.0, 1.0,
            "shares of the test impacts whose sensor is corrupted");
    v.Count("pca_dims", study_.pca_dims, 1, 81, "principal components kept by the PCA study");
  }

  MethodReport RunStudies(const MethodEnv& env) override {
    if (!env.data.empty())
      throw std::invalid_argument("the impact_pad recipe simulates its protocol; it takes no --data");
    ImpactPadDatasetOptions data_options = data_;
    data_options.threads = env.threads;
    data_options.progress = env.progress;
    ImpactPadStudyOptions options = study_;
    options.memory = Memory();
    options.threads = env.threads;
    options.progress = env.progress;
    if (env.repetitions > 0) {
      options.repetitions = env.repetitions;
      options.study_repetitions = std::min(options.study_repetitions, env.repetitions);
    }
    const std::vector<std::string>& selected = env.studies.empty() ? blocks_ : env.studies;
    // Every block, in their order, is "every study" (the study code's empty list).
    const bool all = selected.size() == kStudyBlocks.size();
    if (!all) options.studies = selected;
    const bool corruption = std::find(selected.begin(), selected.end(), "corruption") != selected.end();
    data_options.corrupted_variants = corruption;
    if (!env.features_in.empty()) {
      if (corruption && !env.studies.empty())
        throw std::invalid_argument("--features: the corruption study needs the signals; simulate instead");
      if (corruption) {  // the recipe's blocks without the one that needs the signals
        options.studies.clear();
        for (const auto& s : selected)
          if (s != "corruption") options.studies.push_back(s);
      }
    }
    const auto t0 = std::chrono::steady_clock::now();
    const auto data =
        env.features_in.empty() ? BuildImpactPadDataset(data_options) : ReadImpactPadFeaturesCsv(env.features_in);
    const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!env.features_out.empty()) WriteImpactPadFeaturesCsv(env.features_out, data);
    auto results = std::make_shared<ImpactPadResults>(RunImpactPadStudies(data, options));
    MethodReport report;
    report.name = "impact_pad";
    const double per_impact = 1.0 / static_cast<double>(std::max<std::size_t>(1, data.rows()));
    report.tables = FormatImpactPadTables(*results) +
                    fmt::format(
                        "\ntime: simulate + extract {:.1f} s (thread time per impact: simulation {:.0f} us, "
                        "segmentation + 81 features {:.0f} us, the 8 corrupted variants {:.0f} us), studies {:.1f} s\n",
                        build_s, 1e6 * data.simulate_s * per_impact, 1e6 * data.extract_s * per_impact,
                        1e6 * data.corrupt_s * per_impact, results->studies_s);
    if (!env.features_out.empty()) report.tables += fmt::format("Features: {}\n", env.features_out.string());
    report.json = ToJson(*results).dump(1) + "\n";
    report.write_html = [results](const std::filesystem::path& path) { WriteImpactPadReport(path, *results); };
    return report;
  }

  /// The online model: the random forest of study.trees trees and the memory function, on every
  /// impact of the simulated protocol (docs/impact_pad.md, "From the protocol to the robot").
  std::string Train(const MethodEnv& env, const std::filesystem::path& out) override {
    if (!env.data.empty())
      throw std::invalid_argument("the impact_pad recipe trains on its simulated protocol; it takes no -i or --data");
    ImpactPadDatasetOptions data_options = data_;
    data_options.corrupted_variants = false;
    data_options.threads = env.threads;
    data_options.progress = env.progress;
    const auto t0 = std::chrono::steady_clock::now();
    const auto data = BuildImpactPadDataset(data_options);
    const auto t1 = std::chrono::steady_clock::now();
    // Built whole: assigning the variant afterwards trips GCC 12's -Wmaybe-uninitialized at -O2
    // (the ASan preset) over the xgboost alternative's string, which is never constructed here.
    const ImpactPadTrainOptions options{
        .model = models::train::RandomForestParams{.num_trees = study_.trees, .threads = 2},
        .memory = Memory(),
        .unknown_seed = study_.seed,
        .progress = env.progress};
    auto model = TrainImpactPadModel(data, data_options.features, options);
    const auto t2 = std::chrono::steady_clock::now();
    model.training_source =
        fmt::format("simulated impact-pad protocol: seed {}, {} terrains x {} trials x {} sets, {} impacts per run",
                    data_options.sim.seed, data.classes.size(), data_options.trials, data_options.sets,
                    data_options.sim.impacts_per_run);
    SaveImpactPadModel(out, model);
    return fmt::format(
        "wrote {}: {} terrains, {} training impacts from {} runs, random forest of {} trees, {} "
        "(simulate + extract {:.1f} s, fit {:.1f} s)\n",
        out.string(), model.classes.size(), data.rows(), data.num_groups, study_.trees,
        model.unknown ? fmt::format("unknown score at alpha {:g} calibrated on its runs, {} folds",
                                    model.unknown->params().alpha, ImpactPadTrainOptions{}.unknown_folds)
                      : "no unknown score (" + model.unknown_note + ")",
        std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count());
  }

 private:
  [[nodiscard]] models::MemoryFunctionConfig Memory() const {
    models::MemoryFunctionConfig m = study_.memory;
    m.form = memory_form_ == "linear"       ? models::MemoryForm::kLinear
             : memory_form_ == "polynomial" ? models::MemoryForm::kPolynomial
                                            : models::MemoryForm::kExponential;
    return m;
  }

  ImpactPadDatasetOptions data_;
  ImpactPadStudyOptions study_;
  std::string memory_form_ = "exponential";
  std::vector<std::string> blocks_;
};

}  // namespace

std::unique_ptr<Method> MakeImpactPadMethod() { return std::make_unique<ImpactPadMethod>(); }

}  // namespace underfoot::pipelines
