// `underfoot evaluate`: honest evaluation. A recipe file over a dataset (--recipe R --data D), a
// built-in method by name (--recipe impact_pad | wheel_energy | skin_vibration, docs/<name>.md),
// or the foot-force setup on a recording or the simulated walk (the default).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <iostream>
#include <stdexcept>
#include <string_view>

#include "command.hpp"
#include "foot_force_cli.hpp"
#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"
#include "underfoot/pipelines/wheel_energy_borealtc.hpp"

namespace underfoot::cli {
namespace {

class EvaluateCommand final : public Command {
 public:
  explicit EvaluateCommand(CLI::App& app)
      : Command(app.add_subcommand("evaluate", "Evaluate in the method's shapes (a)-(d); simulated walk by default")) {
    app_->add_option("--setup", setup_, "Sensing setup")->check(CLI::IsMember({"foot_force"}));
    app_->add_option("-i,--input", input_, "Recording CSV (default: simulate)");
    app_->add_option(
        "--recipe", recipe_,
        "Recipe file (docs/recipes.md): evaluate a dataset it describes; or a built-in method: 'impact_pad', "
        "'wheel_energy', 'skin_vibration' (docs/<name>.md)");
    app_->add_option(
        "--study", studies_,
        "With --recipe impact_pad: comma list of compare,changes,sensors,corruption,pca,trials (default all)");
    app_->add_option("--repetitions", repetitions_,
                     "With --recipe impact_pad: repetitions of the grouped split (default 100; --quick 5)");
    app_->add_option("--export-features", features_out_,
                     "With --recipe impact_pad: write the impact x 81 feature matrix (CSV)");
    app_->add_option("--features", features_in_,
                     "With --recipe impact_pad: rerun the studies on an exported feature matrix instead of simulating "
                     "(no corruption study)");
    app_->add_option("--data", data_, "Dataset folder for --recipe");
    app_->add_option("--export-windows", windows_out_,
                     "With --recipe: write every window, its folds and features (CSV)");
    app_->add_option("--model", model_,
                     fmt::format("With --recipe: replace the recipe's model ({})", fmt::join(ModelNames(), ", ")))
        ->check(CLI::IsMember(ModelNames()));
    app_->add_flag("--quick", quick_, "With --recipe: CI mode, at most 20 trees and one repetition");
    app_->add_option("--threads", threads_, "With --recipe: threads for reading, features and training")
        ->check(CLI::Range(1, 256));
    app_->add_option("--json", out_.json, "JSON result path ('' for none)");
    app_->add_option("--html", out_.html, "HTML report path ('' for none)");
    features_.Add(app_);
    sim_.Add(app_);
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-i", input_);
    if (fs::exists(recipe_)) paths.In("--recipe", recipe_);
    paths.In("--data", data_);
    paths.In("--features", features_in_);
    paths.Out("--json", out_.json);
    paths.Out("--html", out_.html);
    paths.Out("--export-windows", windows_out_);
    paths.Out("--export-features", features_out_);
  }

  int Run(const RunContext& ctx) override {
    Progress& progress = *ctx.progress;
    if (!recipe_.empty() && !fs::exists(recipe_)) {
      const std::array<BuiltIn, 3> built_in = {{{"wheel_energy", &EvaluateCommand::RunWheelEnergy},
                                                {"skin_vibration", &EvaluateCommand::RunSkinVibration},
                                                {"impact_pad", &EvaluateCommand::RunImpactPad}}};
      for (const auto& m : built_in) {
        if (recipe_ == m.name) return (this->*m.run)(progress);
      }
    }
    if (!recipe_.empty()) return RunRecipe(progress);
    std::string source;
    const auto rec = LoadOrSimulate(input_, sim_, progress, source);
    RunFootForceEvaluate(rec, features_.Config(), features_, source, out_, sim_.seed, progress);
    return 0;
  }

 private:
  /// The built-in methods `--recipe NAME` runs when no file of that name exists.
  struct BuiltIn {
    std::string_view name;
    int (EvaluateCommand::*run)(Progress&);
  };

  /// The JSON and HTML paths: the options when given, else out/<name>.json and out/<name>.html.
  [[nodiscard]] ResultFiles OutputsOr(const std::string& name) const {
    return {app_->count("--json") != 0 ? out_.json : "out/" + name + ".json",
            app_->count("--html") != 0 ? out_.html : "out/" + name + ".html"};
  }

  void RefuseRecipeFileOptions(std::string_view method) const {
    if (!model_.empty() || !windows_out_.empty() || !studies_.empty() || !features_out_.empty() ||
        !features_in_.empty())
      throw std::invalid_argument(
          fmt::format("--recipe {} runs the method's studies itself; --model, --export-windows, --study, "
                      "--export-features and --features are for other recipes",
                      method));
  }

  /// `--recipe wheel_energy` (docs/wheel_energy.md); with --data a BorealTC folder, the energy
  /// classifier adapted to a skid-steer robot (docs/wheel_energy_borealtc.md).
  int RunWheelEnergy(Progress& progress) {
    RefuseRecipeFileOptions("wheel_energy");
    if (!data_.empty()) {
      const ResultFiles out = OutputsOr("wheel_energy_borealtc");
      const auto fn = progress.Fn();
      const auto r = pipelines::RunBorealEnergyStudy(data_, {}, [&](std::string_view step) {
        if (fn) fn(std::string(step), 1, 1);
      });
      std::cout << pipelines::FormatBorealEnergyTables(r);
      out.WriteJson(r.ToJson().dump(1) + "\n");
      out.WriteHtml([&](const std::string& path) { pipelines::WriteBorealEnergyHtml(r, path); });
      return 0;
    }
    const ResultFiles out = OutputsOr("wheel_energy");
    auto options = pipelines::WheelEnergyProtocol(quick_);
    options.threads = threads_;
    options.progress = progress.Fn();
    const auto results = pipelines::RunWheelEnergyStudies(options);
    std::cout << pipelines::FormatWheelEnergyTables(results);
    out.WriteJson(pipelines::ToJson(results).dump(1) + "\n");
    out.WriteHtml([&](const std::string& path) { pipelines::WriteWheelEnergyHtml(results, path); });
    return 0;
  }

  /// `--recipe skin_vibration [--data <HapMat folder>]` (docs/skin_vibration.md).
  int RunSkinVibration(Progress& progress) {
    RefuseRecipeFileOptions("skin_vibration");
    const ResultFiles out = OutputsOr(data_.empty() ? "skin_vibration" : "skin_vibration_hapmat");
    if (!data_.empty()) {
      pipelines::HapMatOptions options;
      options.threads = threads_;
      options.progress = progress.Fn();
      const auto r = pipelines::RunHapMatStudy(data_, options);
      std::cout << pipelines::FormatHapMatTables(r);
      out.WriteJson(pipelines::ToJson(r).dump(1) + "\n");
      out.WriteHtml([&](const std::string& path) { pipelines::WriteHapMatHtml(r, path); });
      return 0;
    }
    auto options = pipelines::SkinVibrationProtocol(quick_);
    options.threads = threads_;
    options.progress = progress.Fn();
    const auto r = pipelines::RunSkinVibrationStudies(options);
    std::cout << pipelines::FormatSkinVibrationTables(r);
    out.WriteJson(pipelines::ToJson(r).dump(1) + "\n");
    out.WriteHtml([&](const std::string& path) { pipelines::WriteSkinVibrationHtml(r, path); });
    return 0;
  }

  /// `--recipe impact_pad` (docs/impact_pad.md).
  int RunImpactPad(Progress& progress) {
    if (!data_.empty()) throw std::invalid_argument("--recipe impact_pad simulates its protocol; it takes no --data");
    if (!model_.empty() || !windows_out_.empty())
      throw std::invalid_argument(
          "--recipe impact_pad compares every model itself and exports with --export-features; --model and "
          "--export-windows are for recipe files");
    const ResultFiles out = OutputsOr("impact_pad");
    pipelines::ImpactPadDatasetOptions data_options;
    data_options.threads = threads_;
    if (quick_) data_options.sim.impacts_per_run = 10;
    data_options.progress = progress.Fn();
    pipelines::ImpactPadStudyOptions options;
    options.threads = threads_;
    options.progress = progress.Fn();
    if (quick_) {
      options.repetitions = 5;
      options.study_repetitions = 2;
      options.trees = 20;
    }
    if (repetitions_ > 0)
      options.repetitions = repetitions_, options.study_repetitions = std::min(options.study_repetitions, repetitions_);
    for (std::size_t b = 0; b < studies_.size();) {
      const std::size_t e = std::min(studies_.find(',', b), studies_.size());
      const std::string name = studies_.substr(b, e - b);
      if (name != "compare" && name != "changes" && name != "sensors" && name != "corruption" && name != "pca" &&
          name != "trials")
        throw std::invalid_argument("--study: unknown '" + name +
                                    "' (compare, changes, sensors, corruption, pca, trials)");
      options.studies.push_back(name);
      b = e + 1;
    }
    data_options.corrupted_variants =
        options.studies.empty() ||
        std::find(options.studies.begin(), options.studies.end(), "corruption") != options.studies.end();
    if (!features_in_.empty() && options.studies.empty())
      options.studies = {"compare", "changes", "sensors", "pca", "trials"};
    if (!features_in_.empty() &&
        std::find(options.studies.begin(), options.studies.end(), "corruption") != options.studies.end())
      throw std::invalid_argument("--features: the corruption study needs the signals; simulate instead");
    const auto t0 = std::chrono::steady_clock::now();
    const auto data = features_in_.empty() ? pipelines::BuildImpactPadDataset(data_options)
                                           : pipelines::ReadImpactPadFeaturesCsv(features_in_);
    const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (!features_out_.empty()) {
      EnsureParent(features_out_);
      pipelines::WriteImpactPadFeaturesCsv(features_out_, data);
    }
    const auto results = pipelines::RunImpactPadStudies(data, options);
    std::cout << pipelines::FormatImpactPadTables(results);
    const double per_impact = 1.0 / static_cast<double>(std::max<std::size_t>(1, data.rows()));
    std::cout << fmt::format(
        "\ntime: simulate + extract {:.1f} s (thread time per impact: simulation {:.0f} us, segmentation + 81 "
        "features {:.0f} us, the 8 corrupted variants {:.0f} us), studies {:.1f} s\n",
        build_s, 1e6 * data.simulate_s * per_impact, 1e6 * data.extract_s * per_impact,
        1e6 * data.corrupt_s * per_impact, results.studies_s);
    out.WriteJson(pipelines::ToJson(results).dump(1) + "\n");
    out.WriteHtml([&](const std::string& path) { pipelines::WriteImpactPadReport(path, results); });
    if (!features_out_.empty()) std::cout << "Features: " << features_out_ << "\n";
    return 0;
  }

  /// `--recipe FILE --data FOLDER` (docs/recipes.md).
  int RunRecipe(Progress& progress) {
    if (data_.empty()) throw std::invalid_argument("--recipe needs --data (the dataset folder)");
    if (!input_.empty())
      throw std::invalid_argument("--recipe reads its runs from --data; -i is for the foot-force setup");
    const auto recipe = pipelines::LoadRecipe(recipe_);
    pipelines::RecipeEvalOptions options;
    options.quick = quick_;
    options.threads = threads_;
    if (!model_.empty()) options.model_type = model_;
    if (!windows_out_.empty()) {
      EnsureParent(windows_out_);
      options.export_windows = windows_out_;
    }
    options.progress = progress.Fn();
    const auto e = pipelines::EvaluateRecipe(recipe, data_, options);
    std::cout << pipelines::FormatRecipeTables(e);
    const ResultFiles out = OutputsOr(recipe.name);
    // The run files the recipe finds in --data are inputs too (a listing, nothing read yet).
    CommandPaths paths;
    DeclarePaths(paths);
    for (const auto& run : pipelines::DiscoverRuns(recipe, data_)) {
      for (const auto& file : run.files) {
        if (file) paths.inputs.push_back({"--data (run " + run.name + ")", *file});
      }
    }
    if (recipe.evaluation.mixed.enabled) {
      try {
        for (const auto& file :
             pipelines::FindRun(recipe, data_, recipe.evaluation.mixed.folder, recipe.evaluation.mixed.run).files) {
          if (file) paths.inputs.push_back({"--data (the mixed run)", *file});
        }
      } catch (const std::exception&) {
        // A missing mixed run is reported by the evaluation itself, in its own words.
      }
    }
    paths.outputs.clear();
    paths.Out("--json", out.json);
    paths.Out("--html", out.html);
    paths.Out("--export-windows", windows_out_);
    paths.Refuse();
    out.WriteJson(pipelines::ToJson(e).dump(2) + "\n");
    out.WriteHtml([&](const std::string& path) { pipelines::WriteRecipeReport(path, e); });
    if (!windows_out_.empty()) std::cout << "Windows: " << windows_out_ << "\n";
    return 0;
  }

  std::string setup_ = "foot_force", input_;
  ResultFiles out_{"out/evaluation.json", "out/report.html"};
  FeatureOptions features_;
  SimOptions sim_;
  std::string recipe_, data_, windows_out_, model_;
  bool quick_ = false;
  std::size_t threads_ = 2;
  std::string studies_, features_out_, features_in_;
  std::size_t repetitions_ = 0;
};

}  // namespace

std::unique_ptr<Command> MakeEvaluateCommand(CLI::App& app) { return std::make_unique<EvaluateCommand>(app); }

}  // namespace underfoot::cli
