// `underfoot train`: a model file. From a recipe (--recipe R --data D), or for a built-in setup:
// foot_force (one reference pattern per surface, from -i), impact_pad (random forest on the
// simulated protocol), wheel_energy (the energy classifier on simulated sweeps).
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <chrono>
#include <iostream>
#include <stdexcept>

#include "command.hpp"
#include "foot_force_cli.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {
namespace {

class TrainCommand final : public Command {
 public:
  explicit TrainCommand(CLI::App& app)
      : Command(
            app.add_subcommand("train",
                               "Train the online recognizer: foot_force (one reference pattern per surface, from -i) "
                               "or impact_pad (random forest on the simulated protocol)")) {
    app_->add_option("--setup", setup_, "Sensing setup")
        ->check(CLI::IsMember({"foot_force", "impact_pad", "wheel_energy"}));
    app_->add_option("-i,--input", input_,
                     "foot_force: recording CSV (each surface's first trial is used for training)");
    app_->add_flag(
        "--quick", quick_,
        "CI mode: a method recipe's [quick] table (impact_pad: 10 impacts per run and 20 trees; wheel_energy: 1 + 1 "
        "sessions, 150 windows per class); a dataset recipe: at most 20 trees");
    app_->add_option("--memory-a", memory_a_,
                     "wheel_energy: membership memory coefficient a in (0, 1] (default 0.5, chosen by the evaluation)")
        ->check(CLI::Range(1e-9, 1.0));
    app_->add_option("--seed", seed_, "wheel_energy: simulator seed (default 1)");
    app_->add_option("-o,--out", out_, "Model file to write")->required();
    app_->add_option("--set", set_,
                     "With a method recipe (--setup): TABLE.KEY=VALUE over the recipe, a TOML value (--set "
                     "train.hop=15; `underfoot recipes --keys NAME`)");
    app_->add_option("--recipe", recipe_,
                     "Recipe file (docs/recipes.md): train a recipe model on every window of --data");
    app_->add_option("--data", data_, "With --recipe: the dataset folder");
    app_->add_option("--view", view_,
                     "With --recipe: full, required or both (default: both when the recipe has an optional stream)")
        ->check(CLI::IsMember({"full", "required", "both"}));
    app_->add_option("--model", model_,
                     fmt::format("With --recipe: replace the recipe's model ({})", fmt::join(ModelNames(), ", ")))
        ->check(CLI::IsMember(ModelNames()));
    app_->add_option("--threads", threads_, "With --recipe: threads for reading, features and training")
        ->check(CLI::Range(1, 256));
    app_->add_option("--descriptor", descriptor_, "rms, mav, var, wl, var_centred, or fused (the four published)");
    app_->add_option("--max-strides", max_strides_, "Training strides per surface (0 = all of the first trial)");
    features_.Add(app_);
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-i", input_);
    if (fs::exists(recipe_)) paths.In("--recipe", recipe_);
    paths.In("--data", data_);
    paths.Out("-o", out_);
  }

  int Run(const RunContext& ctx) override {
    if (!recipe_.empty() && app_->count("--setup") != 0)
      throw std::invalid_argument("--setup NAME is --recipe NAME (a shipped method recipe); give one of them");
    // --setup NAME (default foot_force) is the shipped method recipe of that name.
    const std::string recipe = recipe_.empty() ? setup_ : recipe_;
    std::string source;
    const std::string text = pipelines::ResolveRecipeText(recipe, source);
    if (pipelines::IsMethodRecipe(text, source)) return RunMethod(text, source, *ctx.progress);
    return RunRecipe(text, *ctx.progress);
  }

 private:
  /// A method recipe's online model (`--setup foot_force | impact_pad | wheel_energy`, or a method
  /// recipe file): its [train] table, then --set and the command line's own flags over it.
  int RunMethod(const std::string& text, const std::string& source, Progress& progress) const {
    if (!data_.empty() || !model_.empty() || !view_.empty())
      throw std::invalid_argument("--data, --model and --view are for dataset recipes (train --recipe FILE --data D)");
    std::string overrides = features_.Overrides(*app_);
    const bool foot_force_flags =
        !overrides.empty() || app_->count("--descriptor") != 0 || app_->count("--max-strides") != 0;
    if (descriptor_ != "fused" && !features::DescriptorFromName(descriptor_))
      throw std::invalid_argument("--descriptor: unknown '" + descriptor_ +
                                  "' (rms, mav, var, wl, var_centred, fused)");
    if (app_->count("--descriptor") != 0) overrides += fmt::format("train.descriptor = \"{}\"\n", descriptor_);
    if (app_->count("--max-strides") != 0) overrides += fmt::format("train.max_strides = {}\n", max_strides_);
    const bool wheel_flags = app_->count("--memory-a") != 0 || app_->count("--seed") != 0;
    if (app_->count("--memory-a") != 0) overrides += fmt::format("train.memory_coefficient = {}\n", memory_a_);
    if (app_->count("--seed") != 0) overrides += fmt::format("simulator.seed = {}\n", seed_);
    overrides += SetOverrides(set_, "train.hop=15");
    // The method first (the recipe alone), so that another method's flag is refused by its name.
    const std::string method_name(pipelines::ParseMethodRecipe(text, source, false).method->Name());
    const std::string_view method = method_name;
    if (foot_force_flags && method != "foot_force")
      throw std::invalid_argument(
          fmt::format("the foot-force options (--descriptor, --max-strides, --window, ...) are "
                      "for the foot_force method, not {}",
                      method));
    if (wheel_flags && method != "wheel_energy")
      throw std::invalid_argument(
          fmt::format("--memory-a and --seed are for the wheel_energy method, not {} (use --set)", method));
    if (!input_.empty() && method != "foot_force")
      throw std::invalid_argument(fmt::format("train --setup {} simulates its {}; it takes no -i", method,
                                              method == "wheel_energy" ? "sweeps" : "protocol"));
    const auto recipe = pipelines::ParseMethodRecipe(text, source, quick_, overrides, "the command line");
    pipelines::MethodEnv env;
    env.quick = quick_;
    env.threads = threads_;
    env.progress = progress.Fn();
    env.data = input_;
    EnsureParent(out_);
    std::cout << recipe.method->Train(env, out_);
    return 0;
  }

  /// `train --recipe R --data D -o M`: a recipe model on every window of the dataset (docs/recipes.md).
  int RunRecipe(const std::string& text, Progress& progress) const {
    if (data_.empty()) throw std::invalid_argument("train --recipe needs --data (the dataset folder)");
    for (const char* option : {"-i", "--descriptor", "--max-strides", "--memory-a", "--seed", "--set"}) {
      if (app_->count(option) != 0)
        throw std::invalid_argument(fmt::format("train --recipe: {} is for the built-in setups", option));
    }
    pipelines::RecipeTrainOptions o;
    o.view = view_;
    if (!model_.empty()) o.model_type = model_;
    o.quick = quick_;
    o.threads = threads_;
    o.progress = progress.Fn();
    // The run files are inputs too: the model must not replace one of them.
    {
      const auto recipe = pipelines::ParseRecipe(text, recipe_);
      std::vector<io::NamedPath> inputs{{"--recipe", recipe_}};
      for (const auto& run : pipelines::DiscoverRuns(recipe, data_)) {
        for (const auto& file : run.files) {
          if (file) inputs.push_back({"--data (run " + run.name + ")", *file});
        }
      }
      const std::vector<io::NamedPath> outputs{{"-o", out_}};
      io::RefuseOutputsThatAreInputs(inputs, outputs);
    }
    const auto model = pipelines::TrainRecipeModel(text, recipe_, data_, o);
    EnsureParent(out_);
    pipelines::SaveRecipeModel(out_, model);
    std::cout << fmt::format("wrote {}: recipe {}, {} classes, {}; {} runs\n", out_, model.recipe().name,
                             model.classes().size(), model.model_description, model.runs);
    for (const auto& v : model.views) {
      std::string streams;
      for (std::size_t s = 0; s < model.recipe().streams.size(); ++s) {
        if ((v.streams & (1U << s)) != 0) streams += (streams.empty() ? "" : " + ") + model.recipe().streams[s].name;
      }
      std::cout << fmt::format("  {} view ({}): {} features, {} training windows from {} runs\n", v.name, streams,
                               v.columns.size(), v.training_windows, v.training_runs);
    }
    return 0;
  }

  std::string setup_ = "foot_force", input_, out_, descriptor_ = "fused";
  FeatureOptions features_;
  std::size_t max_strides_ = 150;
  bool quick_ = false;
  double memory_a_ = 0.0;
  std::uint64_t seed_ = 1;
  std::string recipe_, data_, view_, model_;
  std::size_t threads_ = 2;
  std::vector<std::string> set_;
};

}  // namespace

std::unique_ptr<Command> MakeTrainCommand(CLI::App& app) { return std::make_unique<TrainCommand>(app); }

}  // namespace underfoot::cli
