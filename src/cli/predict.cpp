// `underfoot predict -m M -i RUN`: a recipe model on a new recording (docs/recipes.md, Predict).
#include <fmt/format.h>

#include <iostream>
#include <stdexcept>

#include "command.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {
namespace {

class PredictCommand final : public Command {
 public:
  explicit PredictCommand(CLI::App& app)
      : Command(app.add_subcommand(
            "predict",
            "Classify a new recording with a recipe model (docs/recipes.md, Predict): per window its "
            "time, label, probabilities and smoothed probabilities; an accuracy when labels are known")) {
    app_->add_option("-m,--model", model_, "Recipe model file (train --recipe)")->required();
    app_->add_option("-i,--input", inputs_, "A run folder, or STREAM=FILE for each stream (repeat -i)")->required();
    app_->add_option("--run", run_id_, "With a folder of several runs: the run id to classify");
    app_->add_option("--json", json_, "Write every window as JSON here");
    app_->add_option("--csv", csv_, "Write every window as CSV here");
    app_->add_option("--html", html_, "Write the timeline report (HTML) here");
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-m", model_);
    for (const auto& p : inputs_)
      paths.In("-i", p.find('=') != std::string::npos && !fs::exists(p) ? p.substr(p.find('=') + 1) : p);
    paths.Out("--json", json_);
    paths.Out("--csv", csv_);
    paths.Out("--html", html_);
  }

  int Run(const RunContext& /*ctx*/) override {
    const std::string kind = io::ReadModelFileKind(model_);
    if (kind != pipelines::kRecipeModelKind) {
      throw io::ModelFileError(
          fmt::format("{}: a '{}' model; predict takes recipe models (train --recipe); the built-in setups have "
                      "evaluate and stream",
                      model_, io::ShownText(kind)));
    }
    const auto model = pipelines::LoadRecipeModel(model_);
    const pipelines::RunInfo run = pipelines::FindRecording(model, inputs_, run_id_);
    // The run's files, found only now, are inputs too.
    CommandPaths paths;
    paths.In("-m", model_);
    for (const auto& f : run.files) {
      if (f) paths.In("-i", *f);
    }
    paths.Out("--json", json_);
    paths.Out("--csv", csv_);
    paths.Out("--html", html_);
    paths.Refuse();
    const auto p = pipelines::PredictRecording(model, run);
    std::cout << pipelines::FormatPrediction(model, p);
    const ResultFiles out{json_, html_};
    out.WriteJson(pipelines::ToJson(model, p).dump(1) + "\n");
    if (!csv_.empty()) {
      EnsureParent(csv_);
      eval::WriteTextFile(csv_, pipelines::PredictionCsv(model, p));
      std::cout << "CSV: " << csv_ << "\n";
    }
    out.WriteHtml([&](const std::string& path) { pipelines::WritePredictionReport(path, model, p); });
    return 0;
  }

 private:
  std::string model_, run_id_, json_, csv_, html_;
  std::vector<std::string> inputs_;
};

}  // namespace

std::unique_ptr<Command> MakePredictCommand(CLI::App& app) { return std::make_unique<PredictCommand>(app); }

}  // namespace underfoot::cli
