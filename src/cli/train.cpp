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
#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_model.hpp"
#include "wheel_energy_cli.hpp"

namespace underfoot::cli {
namespace {

int RunImpactPadTrain(const std::string& out, bool quick, Progress& progress) {
  pipelines::ImpactPadDatasetOptions data_options;
  if (quick) data_options.sim.impacts_per_run = 10;
  data_options.corrupted_variants = false;
  data_options.progress = progress.Fn();
  const auto t0 = std::chrono::steady_clock::now();
  const auto data = pipelines::BuildImpactPadDataset(data_options);
  const auto t1 = std::chrono::steady_clock::now();
  pipelines::ImpactPadTrainOptions options;
  const std::size_t trees = quick ? 20 : 100;
  options.model = models::train::RandomForestParams{.num_trees = trees, .threads = 2};
  options.progress = progress.Fn();
  auto model = pipelines::TrainImpactPadModel(data, data_options.features, options);
  const auto t2 = std::chrono::steady_clock::now();
  model.training_source =
      fmt::format("simulated impact-pad protocol: seed {}, {} terrains x {} trials x {} sets, {} impacts per run",
                  data_options.sim.seed, data.classes.size(), data_options.trials, data_options.sets,
                  data_options.sim.impacts_per_run);
  EnsureParent(out);
  pipelines::SaveImpactPadModel(out, model);
  std::cout << fmt::format(
      "wrote {}: {} terrains, {} training impacts from {} runs, random forest of {} trees "
      "(simulate + extract {:.1f} s, fit {:.1f} s)\n",
      out, model.classes.size(), data.rows(), data.num_groups, trees, std::chrono::duration<double>(t1 - t0).count(),
      std::chrono::duration<double>(t2 - t1).count());
  return 0;
}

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
        "impact_pad: CI mode, 10 impacts per run and 20 trees; wheel_energy: 1 + 1 sessions, 150 windows per class");
    app_->add_option("--memory-a", memory_a_,
                     "wheel_energy: membership memory coefficient a in (0, 1] (default 0.5, chosen by the evaluation)")
        ->check(CLI::Range(1e-9, 1.0));
    app_->add_option("--seed", seed_, "wheel_energy: simulator seed (default 1)");
    app_->add_option("-o,--out", out_, "Model file to write")->required();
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
    paths.In("--recipe", recipe_);
    paths.In("--data", data_);
    paths.Out("-o", out_);
  }

  int Run(const RunContext& ctx) override {
    if (!recipe_.empty()) return RunRecipe(*ctx.progress);
    if (setup_ == "wheel_energy") {
      if (!input_.empty())
        throw std::invalid_argument("train --setup wheel_energy simulates its sweeps; it takes no -i");
      return RunWheelEnergyTrain(out_, quick_, memory_a_, seed_, ctx.progress->Fn());
    }
    if (setup_ == "impact_pad") {
      if (!input_.empty())
        throw std::invalid_argument("train --setup impact_pad simulates its protocol; it takes no -i");
      return RunImpactPadTrain(out_, quick_, *ctx.progress);
    }
    return RunFootForce(*ctx.progress);
  }

 private:
  int RunFootForce(Progress& progress) const {
    if (input_.empty()) throw std::invalid_argument("train --setup foot_force needs -i/--input (a recording CSV)");
    const auto config = features_.Config();
    std::vector<features::Descriptor> descs;
    if (descriptor_ == "fused") {
      descs.assign(features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end());
    } else if (const auto d = features::DescriptorFromName(descriptor_)) {
      descs.push_back(*d);
    } else {
      throw std::invalid_argument("--descriptor: unknown '" + descriptor_ +
                                  "' (rms, mav, var, wl, var_centred, fused)");
    }
    const auto rec = io::ReadFootForceCsv(input_);
    const auto strides = pipelines::ExtractFootForceStrides(rec, config, progress.Fn());
    auto model = pipelines::TrainFootForceModel(strides, config, descs, max_strides_);
    model.training_source = input_;
    EnsureParent(out_);
    pipelines::SaveFootForceModel(out_, model);
    std::cout << fmt::format("wrote {}: {} surfaces, {} descriptor(s), {} training strides, {} values per pattern\n",
                             out_, model.classes.size(), model.descriptors.size(), model.training_strides, model.dim());
    return 0;
  }

  /// `train --recipe R --data D -o M`: a recipe model on every window of the dataset (docs/recipes.md).
  int RunRecipe(Progress& progress) const {
    if (data_.empty()) throw std::invalid_argument("train --recipe needs --data (the dataset folder)");
    for (const char* option : {"-i", "--descriptor", "--max-strides", "--memory-a", "--seed"}) {
      if (app_->count(option) != 0)
        throw std::invalid_argument(fmt::format("train --recipe: {} is for the built-in setups", option));
    }
    const std::string text = io::ReadInputFileAs<pipelines::RecipeError>(recipe_, io::kRecipeLimits);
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
};

}  // namespace

std::unique_ptr<Command> MakeTrainCommand(CLI::App& app) { return std::make_unique<TrainCommand>(app); }

}  // namespace underfoot::cli
