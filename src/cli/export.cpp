// `underfoot export -m M -o HEADER`: a trained model as a constexpr C++ header for the
// microcontroller (docs/mcu.md), optionally with a test input and the host's outputs on it.
#include <iostream>
#include <stdexcept>

#include "command.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/pipelines/mcu_export.hpp"

namespace underfoot::cli {
namespace {

class ExportCommand final : public Command {
 public:
  explicit ExportCommand(CLI::App& app)
      : Command(
            app.add_subcommand("export",
                               "A trained model as a constexpr C++ header for the microcontroller (docs/mcu.md), with "
                               "the exact RAM its state needs; optionally a test input and the host's outputs on it")) {
    app_->add_option("-m,--model", model_,
                     "Model file: a recipe model (train --recipe), or a foot_force, impact_pad or wheel_energy model")
        ->required();
    app_->add_option("--target", target_, "cortex-m4 (float FPU) or cortex-m0plus (no FPU)")
        ->check(CLI::IsMember({"cortex-m4", "cortex-m0plus"}));
    app_->add_option("-o,--out", out_, "Model header to write")->required();
    app_->add_flag("--fixed-point", fixed_point_,
                   "impact_pad: int16 thresholds and features (the label loss on --input is printed)");
    app_->add_option(
        "--input", input_,
        "Test input: a recipe model's run (a run folder, or STREAM=FILE pairs separated by commas), a foot-force "
        "recording CSV, an impact-pad or a wheel-energy frame recording");
    app_->add_option("--input-out", input_out_, "With --input: the input buffer header to write");
    app_->add_option("--host-out", host_out_,
                     "With --input: the host's output lines on the input (the firmware prints the same format)");
    app_->add_option("--max-input", max_input_, "With --input: at most this many samples / impacts / frames (0 = all)");
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-m", model_);
    paths.In("--input", input_);
    paths.Out("-o", out_);
    paths.Out("--input-out", input_out_);
    paths.Out("--host-out", host_out_);
  }

  int Run(const RunContext& /*ctx*/) override {
    if (input_.empty() && (!input_out_.empty() || !host_out_.empty() || max_input_ != 0))
      throw std::invalid_argument("--input-out, --host-out and --max-input need --input");
    if (!input_.empty() && input_out_.empty())
      throw std::invalid_argument("--input needs --input-out (the input buffer header to write)");
    pipelines::McuExportOptions o;
    o.target = pipelines::McuTargetFromName(target_);
    o.fixed_point = fixed_point_;
    o.input = input_;
    o.max_input = max_input_;
    const auto e = pipelines::ExportModelForMcu(model_, o);
    const auto write = [](const std::string& path, const std::string& text) {
      if (path.empty()) return;
      EnsureParent(path);
      eval::WriteTextFile(path, text);
      std::cout << "wrote " << path << "\n";
    };
    write(out_, e.header);
    write(input_out_, e.input_header);
    write(host_out_, e.host_output);
    for (const auto& line : e.report) std::cout << line << "\n";
    return 0;
  }

 private:
  std::string model_, target_ = "cortex-m4", out_, input_, input_out_, host_out_;
  bool fixed_point_ = false;
  std::size_t max_input_ = 0;
};

}  // namespace

std::unique_ptr<Command> MakeExportCommand(CLI::App& app) { return std::make_unique<ExportCommand>(app); }

}  // namespace underfoot::cli
