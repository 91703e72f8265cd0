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
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"
#include "underfoot/pipelines/recipe_open_set.hpp"

namespace underfoot::cli {
namespace {

class EvaluateCommand final : public Command {
 public:
  explicit EvaluateCommand(CLI::App& app)
      : Command(app.add_subcommand("evaluate", "Evaluate in the method's shapes (a)-(d); simulated walk by default")) {
    app_->add_option("--setup", setup_, "Sensing setup")->check(CLI::IsMember({"foot_force"}));
    app_->add_option("-i,--input", input_, "Recording CSV (default: simulate)");
    app_->add_option("--recipe", recipe_,
                     fmt::format("Recipe file (docs/recipes.md), or the name of a shipped one (recipes/<name>.toml: "
                                 "{}; `underfoot recipes` lists them)",
                                 ShippedRecipeNames()));
    app_->add_option("--set", set_,
                     "With a method recipe: TABLE.KEY=VALUE over the recipe, a TOML value (--set study.trees=50; "
                     "repeat; `underfoot recipes --keys NAME` lists the keys)");
    app_->add_option(
        "--study", studies_,
        "With a method recipe: comma list of its study blocks to run (default: the recipe's study.blocks)");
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
    app_->add_flag("--quick", quick_,
                   "With --recipe: CI mode (a dataset recipe: at most 20 trees and one repetition; a method recipe: "
                   "its [quick] table)");
    app_->add_option("--threads", threads_, "With --recipe: threads for reading, features and training")
        ->check(CLI::Range(1, 256));
    app_->add_flag("--open-set", open_set_,
                   "With a dataset recipe: the open-set study (docs/open_set.md): each class in turn never seen in "
                   "training, the AUROC and false alarms of the calibrated unknown score (outputs "
                   "out/<name>_open_set.json and .html)");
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
    // No recipe: the foot-force method on the simulated walk or on -i (recipes/foot_force.toml).
    const std::string recipe = recipe_.empty() ? "foot_force" : recipe_;
    std::string source;
    const std::string text = pipelines::ResolveRecipeText(recipe, source);
    if (pipelines::IsMethodRecipe(text, source)) {
      return RunMethod(text, source, progress, recipe_.empty() ? out_ : ResultFiles{});
    }
    if (!input_.empty())
      throw std::invalid_argument("--recipe reads its runs from --data; -i is for the foot-force setup");
    return RunRecipe(pipelines::ParseRecipe(text, source), progress);
  }

 private:
  /// The JSON and HTML paths: the options when given, else out/<name>.json and out/<name>.html.
  [[nodiscard]] ResultFiles OutputsOr(const std::string& name) const {
    return {app_->count("--json") != 0 ? out_.json : "out/" + name + ".json",
            app_->count("--html") != 0 ? out_.html : "out/" + name + ".html"};
  }

  /// A method recipe (`--recipe impact_pad | wheel_energy | skin_vibration | foot_force` or a file
  /// with a `method` key): the method's study blocks with the recipe's parameters, then the
  /// command line's own (--set KEY=VALUE, and the foot-force flags), docs/recipes.md. `defaults`,
  /// when not empty, are the outputs without --json / --html.
  int RunMethod(const std::string& text, const std::string& source, Progress& progress, const ResultFiles& defaults) {
    if (!model_.empty() || !windows_out_.empty())
      throw std::invalid_argument(
          fmt::format("--recipe {} is a method recipe: its study blocks choose their models, and --model and "
                      "--export-windows are for dataset recipes",
                      recipe_.empty() ? "foot_force" : recipe_));
    std::string overrides = features_.Overrides(*app_) + sim_.Overrides(*app_);
    const bool foot_force_flags = !overrides.empty();
    overrides += SetOverrides(set_, "study.trees=50");
    // The method first (the recipe alone), so that another method's flag is refused by its name.
    const std::string method_name(pipelines::ParseMethodRecipe(text, source, false).method->Name());
    const std::string_view method = method_name;
    if (foot_force_flags && method != "foot_force")
      throw std::invalid_argument(fmt::format(
          "--stride-samples, --window, --points, --feet, --segmentation, --quantise-8bit, --warmup-strides, --seed, "
          "--train-strides and --test-strides are for the foot_force method, not {} (use --set)",
          method));
    if ((!features_in_.empty() || !features_out_.empty() || repetitions_ > 0) && method != "impact_pad")
      throw std::invalid_argument(
          fmt::format("--features, --export-features and --repetitions are for the impact_pad method, not {}", method));
    if (method == "foot_force" ? !data_.empty() : !input_.empty())
      throw std::invalid_argument(method == "foot_force" ? "the foot_force method reads a recording with -i, not --data"
                                                         : "-i is for the foot-force setup; a method reads --data");
    const auto recipe =
        pipelines::ParseMethodRecipe(text, source, quick_, overrides, foot_force_flags ? "the command line" : "--set");
    pipelines::MethodEnv env;
    env.quick = quick_;
    env.threads = threads_;
    env.progress = progress.Fn();
    env.data = method == "foot_force" ? input_ : data_;
    for (std::size_t b = 0; b < studies_.size();) {
      const std::size_t e = std::min(studies_.find(',', b), studies_.size());
      env.studies.push_back(studies_.substr(b, e - b));
      b = e + 1;
    }
    env.repetitions = repetitions_;
    env.features_in = features_in_;
    env.features_out = features_out_;
    if (!features_out_.empty()) EnsureParent(features_out_);
    const auto report = recipe.method->Evaluate(env);
    std::cout << report.tables << std::flush;
    // The recipe's name names the outputs: "<name>" and, for a recorded dataset, "<name>_<dataset>".
    const ResultFiles out =
        !defaults.json.empty()
            ? ResultFiles{app_->count("--json") != 0 ? out_.json : defaults.json,
                          app_->count("--html") != 0 ? out_.html : defaults.html}
            : OutputsOr(recipe.name + report.name.substr(std::min(method.size(), report.name.size())));
    out.WriteJson(report.json, report.json_label);
    out.WriteHtml([&](const std::string& path) { report.write_html(path); }, report.html_label);
    return 0;
  }

  /// `--recipe FILE --data FOLDER` (docs/recipes.md).
  int RunRecipe(const pipelines::Recipe& recipe, Progress& progress) {
    if (data_.empty()) throw std::invalid_argument("--recipe needs --data (the dataset folder)");
    if (!set_.empty()) throw std::invalid_argument("--set is for method recipes; edit a dataset recipe's file");
    if (!studies_.empty() || !features_in_.empty() || !features_out_.empty() || repetitions_ > 0)
      throw std::invalid_argument("--study, --features, --export-features and --repetitions are for method recipes");
    pipelines::RecipeEvalOptions options;
    options.quick = quick_;
    options.threads = threads_;
    if (!model_.empty()) options.model_type = model_;
    if (!windows_out_.empty()) {
      EnsureParent(windows_out_);
      options.export_windows = windows_out_;
    }
    options.progress = progress.Fn();
    if (open_set_) return RunOpenSet(recipe, progress);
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

  /// `--recipe FILE --data FOLDER --open-set` (docs/open_set.md).
  int RunOpenSet(const pipelines::Recipe& recipe, Progress& progress) {
    if (!windows_out_.empty()) throw std::invalid_argument("--export-windows is for the evaluation, not --open-set");
    pipelines::OpenSetOptions options;
    options.quick = quick_;
    options.threads = threads_;
    if (!model_.empty()) options.model_type = model_;
    options.progress = progress.Fn();
    const ResultFiles out = OutputsOr(recipe.name + "_open_set");
    CommandPaths paths;
    DeclarePaths(paths);
    for (const auto& run : pipelines::DiscoverRuns(recipe, data_)) {
      for (const auto& file : run.files) {
        if (file) paths.inputs.push_back({"--data (run " + run.name + ")", *file});
      }
    }
    paths.outputs.clear();
    paths.Out("--json", out.json);
    paths.Out("--html", out.html);
    paths.Refuse();
    const auto study = pipelines::RunOpenSetStudy(recipe, data_, options);
    std::cout << pipelines::FormatOpenSet(study);
    out.WriteJson(pipelines::ToJson(study).dump(2) + "\n");
    out.WriteHtml([&](const std::string& path) { pipelines::WriteOpenSetReport(path, study); });
    return 0;
  }

  bool open_set_ = false;
  std::string setup_ = "foot_force", input_;
  ResultFiles out_{"out/evaluation.json", "out/report.html"};
  FeatureOptions features_;
  SimOptions sim_;
  std::string recipe_, data_, windows_out_, model_;
  bool quick_ = false;
  std::size_t threads_ = 2;
  std::string studies_, features_out_, features_in_;
  std::size_t repetitions_ = 0;
  std::vector<std::string> set_;
};

}  // namespace

std::unique_ptr<Command> MakeEvaluateCommand(CLI::App& app) { return std::make_unique<EvaluateCommand>(app); }

}  // namespace underfoot::cli
