// `underfoot learn -m M --label NAME -i RUN` and `learn -m M --forget NAME`: a recipe model takes a
// terrain it was never trained on, or drops one it learned (docs/open_set.md, "Learning a new terrain").
#include <fmt/format.h>

#include <iostream>
#include <optional>
#include <stdexcept>

#include "command.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_learn.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace underfoot::cli {
namespace {

class LearnCommand final : public Command {
 public:
  explicit LearnCommand(CLI::App& app)
      : Command(app.add_subcommand(
            "learn",
            "Teach a recipe model a new terrain from a recording (--label NAME -i RUN), or make it forget one it "
            "learned (--forget NAME); the model file is rewritten atomically (docs/open_set.md)")) {
    app_->add_option("-m,--model", model_, "Recipe model file (train --recipe)")->required();
    app_->add_option("--label", label_, "The new terrain's name (letters, digits, '_', '-', '.')");
    app_->add_option("-i,--input", inputs_, "A run folder, or STREAM=FILE for each stream (repeat -i)");
    app_->add_option("--run", run_id_, "With a folder of several runs: the run id to learn from");
    app_->add_option("--seconds", seconds_, "Learn from the recording's first this many seconds only")
        ->check(CLI::PositiveNumber);
    app_->add_option("--forget", forget_, "Drop a class learned in the field");
    app_->add_option("-o,--out", out_, "Write the new model here (default: rewrite -m in place)");
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-m", model_);
    for (const auto& p : inputs_)
      paths.In("-i", p.find('=') != std::string::npos && !fs::exists(p) ? p.substr(p.find('=') + 1) : p);
    if (!out_.empty() && out_ != model_) paths.Out("-o", out_);
  }

  int Run(const RunContext& /*ctx*/) override {
    if (label_.empty() == forget_.empty())
      throw std::invalid_argument("learn: give either --label NAME with -i RUN, or --forget NAME");
    if (!forget_.empty() && (!inputs_.empty() || seconds_ || !run_id_.empty()))
      throw std::invalid_argument("learn --forget takes no recording (-i, --run, --seconds)");
    if (!label_.empty() && inputs_.empty()) throw std::invalid_argument("learn --label needs the recording (-i RUN)");
    const std::string kind = io::ReadModelFileKind(model_);
    if (kind == pipelines::kImpactPadModelKind) return RunImpactPad();
    if (kind != pipelines::kRecipeModelKind) {
      throw io::ModelFileError(fmt::format(
          "{}: a '{}' model; learn takes recipe models (train --recipe) and impact-pad models (train --recipe "
          "impact_pad)",
          model_, io::ShownText(kind)));
    }
    auto model = pipelines::LoadRecipeModel(model_);
    pipelines::LearnReport report;
    if (!forget_.empty()) {
      report = pipelines::ForgetClass(model, forget_);
    } else {
      const pipelines::RunInfo run = pipelines::FindRecording(model, inputs_, run_id_);
      CommandPaths paths;
      paths.In("-m", model_);
      for (const auto& f : run.files) {
        if (f) paths.In("-i", *f);
      }
      if (!out_.empty() && out_ != model_) paths.Out("-o", out_);
      paths.Refuse();
      report = pipelines::LearnClass(model, label_, run, seconds_);
    }
    const std::string target = out_.empty() ? model_ : out_;
    EnsureParent(target);
    pipelines::SaveRecipeModel(target, model);
    std::cout << pipelines::FormatLearn(model, report) << "wrote " << target << "\n";
    return 0;
  }

 private:
  /// An impact-pad model: the recording is a frame file (`simulate impact_pad`'s format).
  int RunImpactPad() {
    auto model = pipelines::LoadImpactPadModel(model_);
    std::string what;
    if (!forget_.empty()) {
      const std::string how = pipelines::ForgetImpactPadClass(model, forget_);
      what = fmt::format("forgot {}: {}", forget_, how);
    } else {
      if (inputs_.size() != 1 || !run_id_.empty())
        throw std::invalid_argument("learn: an impact-pad model learns from one frame recording (-i FILE), no --run");
      std::size_t n = 0;
      const auto rows = pipelines::ImpactPadRecordingFeatures(model, inputs_[0], seconds_, n);
      if (n == 0)
        throw std::invalid_argument(fmt::format("learn: no impact to learn {} from in {}{}", label_, inputs_[0],
                                                seconds_ ? fmt::format(" (its first {} s)", *seconds_) : ""));
      const std::string how = pipelines::LearnImpactPadClass(model, label_, rows, n);
      what = fmt::format("learned {} from {} impacts of {}: {}", label_, n, inputs_[0], how);
    }
    const std::string target = out_.empty() ? model_ : out_;
    EnsureParent(target);
    pipelines::SaveImpactPadModel(target, model);
    std::cout << what << "; the model has " << model.classes.size() << " terrains\nwrote " << target << "\n";
    return 0;
  }

  std::string model_, label_, run_id_, forget_, out_;
  std::vector<std::string> inputs_;
  std::optional<double> seconds_;
};

}  // namespace

std::unique_ptr<Command> MakeLearnCommand(CLI::App& app) { return std::make_unique<LearnCommand>(app); }

}  // namespace underfoot::cli
