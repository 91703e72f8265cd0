// `underfoot demo`: the main job on the built-in default: simulate walks on five surfaces, evaluate
// the method, then the user's flow on the walks as recordings: train the preset recipe
// foot_force_strides on the training walks and stream the test walks through the live recognizer.
#include <fmt/format.h>

#include <algorithm>
#include <iostream>

#include "command.hpp"
#include "foot_force_cli.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/pipelines/method.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {
namespace {

class DemoCommand final : public Command {
 public:
  explicit DemoCommand(CLI::App& app)
      : Command(app.add_subcommand("demo", "Main job: simulate, train, evaluate, stream, report")) {
    app_->add_option("--out-dir", dir_, "Output directory");
    sim_.Add(app_);
    features_.Add(app_);
  }

  void DeclarePaths(CommandPaths& /*paths*/) const override {}  // its own files in --out-dir

  int Run(const RunContext& ctx) override {
    Progress& progress = *ctx.progress;
    const fs::path dir(dir_);
    EnsureParent(dir / "walk.csv");
    std::cout << "== 1. simulate: two walks per surface on five surfaces ==\n";
    const auto rec = pipelines::SimulateFootForceRecording(sim_.Plan(), progress.Fn());
    io::WriteFootForceCsv(dir / "walk.csv", rec);
    // The walks as a robot's recordings (a folder per surface, a file per walk): the first walk of
    // each surface to train on, the second to stream; the model never sees a test walk.
    io::FootForceRecording train_walks, test_walks;
    for (const auto& trial : rec.trials) (trial.trial == 0 ? train_walks : test_walks).trials.push_back(trial);
    const fs::path train_dir = dir / "walks" / "train", test_dir = dir / "walks" / "test";
    io::WriteFootForceDataset(train_dir, train_walks);
    auto test_files = io::WriteFootForceDataset(test_dir, test_walks);
    std::sort(test_files.begin(), test_files.end());  // the surfaces in name order, as a listing shows them
    std::cout << fmt::format("recording: {} (the method's study); walks as recordings: {}, {}\n\n== 2. evaluate ==\n",
                             (dir / "walk.csv").string(), train_dir.string(), test_dir.string());
    const std::string source = fmt::format("simulated walk (seed {}), {}", sim_.seed, (dir / "walk.csv").string());
    const auto report = pipelines::EvaluateFootForceRecording(rec, features_, source, sim_.seed, progress.Fn());
    std::cout << report.tables << std::flush;
    const ResultFiles out{(dir / "evaluation.json").string(), (dir / "report.html").string()};
    out.WriteJson(report.json, report.json_label);
    out.WriteHtml([&](const std::string& path) { report.write_html(path); }, report.html_label);

    // 3 and 4 are what a user runs on their own recordings, through the same recipe runtime:
    // `train --recipe foot_force_strides --data walks/train` and `stream -m feet.model -i FILE`.
    const fs::path model_path = dir / "feet.model";
    std::cout << fmt::format(
        "\n== 3. train the preset recipe foot_force_strides on the training walks ==\n"
        "(as: underfoot train --recipe foot_force_strides --data {} -o {})\n",
        train_dir.string(), model_path.string());
    std::string recipe_source;
    const std::string recipe_text = pipelines::ResolveRecipeText("foot_force_strides", recipe_source);
    pipelines::RecipeTrainOptions train_options;
    train_options.progress = progress.Fn();
    const auto trained = pipelines::TrainRecipeModel(recipe_text, recipe_source, train_dir, train_options);
    pipelines::SaveRecipeModel(model_path, trained);
    const auto model = pipelines::LoadRecipeModel(model_path);
    std::cout << fmt::format("model: {} ({}, {} classes, {} training strides)\n", model_path.string(),
                             model.model_description, model.classes().size(), model.views.front().training_windows);
    std::cout << fmt::format(
        "\n== 4. stream the test walks through the live recognizer ==\n(as: underfoot stream -m {} -i {})\n",
        model_path.string(), (test_dir / "<surface>" / "walk_01.csv").string());
    const auto& stream = model.recipe().streams.front();
    std::size_t strides_seen = 0, correct = 0;
    double latency_us_sum = 0.0, latency_us_max = 0.0;
    std::string jsonl;
    std::vector<pipelines::LiveRecord> records;
    std::vector<double> values(stream.channels.size());
    for (const auto& file : test_files) {
      const std::string truth = file.parent_path().filename().string();
      bool has_label = false;
      const auto table = pipelines::ReadStreamTable(file, stream, nullptr, has_label);
      pipelines::RecipeLiveRecognizer recognizer(model, {});
      const auto take = [&] {
        for (const auto& r : records) {
          jsonl += pipelines::FormatRecipeRecord(model, r);
          if (r.kind != pipelines::LiveRecord::Kind::kWindow || r.window.label < 0) continue;
          ++strides_seen;
          correct += model.classes()[static_cast<std::size_t>(r.window.label)] == truth;
          latency_us_sum += r.window.latency_us;
          latency_us_max = std::max(latency_us_max, r.window.latency_us);
        }
        records.clear();
      };
      for (std::size_t row = 0; row < table.time.size(); ++row) {
        for (std::size_t c = 0; c < values.size(); ++c) values[c] = table.columns[c][row];
        recognizer.Step(0, table.time[row], values, records);
        take();
      }
      recognizer.Finish(records);
      take();
    }
    io::WriteFileAtomically(dir / "stream.jsonl", jsonl);
    const double n = static_cast<double>(std::max<std::size_t>(1, strides_seen));
    std::cout << fmt::format(
        "{} strides recognised on the {} test walks, {:.1f} % correct; latency mean {:.2f} us, max {:.2f} us\n",
        strides_seen, test_files.size(), 100.0 * static_cast<double>(correct) / n, latency_us_sum / n, latency_us_max);
    std::cout << "stream output (one JSON line per stride): " << (dir / "stream.jsonl").string() << "\n";
    std::cout << "\nReport: " << fs::absolute(dir / "report.html").string() << "\n";
    return 0;
  }

 private:
  std::string dir_ = "out";
  SimOptions sim_;
  FeatureOptions features_;
};

}  // namespace

std::unique_ptr<Command> MakeDemoCommand(CLI::App& app) { return std::make_unique<DemoCommand>(app); }

}  // namespace underfoot::cli
