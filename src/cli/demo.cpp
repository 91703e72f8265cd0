// `underfoot demo`: the main job on the built-in default: simulate a walk on five surfaces,
// evaluate, train the online recognizer, stream the test walks through it, and report.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <iostream>

#include "command.hpp"
#include "foot_force_cli.hpp"
#include "stream_service.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/pipelines/method.hpp"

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
    const auto config = features_.Config();
    std::cout << "== 1. simulate: two walks per surface on five surfaces ==\n";
    const auto rec = pipelines::SimulateFootForceRecording(sim_.Plan(), progress.Fn());
    io::WriteFootForceCsv(dir / "walk.csv", rec);
    std::cout << "recording: " << (dir / "walk.csv").string() << "\n\n== 2. evaluate ==\n";
    const std::string source = fmt::format("simulated walk (seed {}), {}", sim_.seed, (dir / "walk.csv").string());
    const auto report = pipelines::EvaluateFootForceRecording(rec, features_, source, sim_.seed, progress.Fn());
    std::cout << report.tables << std::flush;
    const ResultFiles out{(dir / "evaluation.json").string(), (dir / "report.html").string()};
    out.WriteJson(report.json, report.json_label);
    out.WriteHtml([&](const std::string& path) { report.write_html(path); }, report.html_label);
    std::cout << "\n== 3. train the online recognizer ==\n";
    const auto strides = pipelines::ExtractFootForceStrides(rec, config);
    auto model = pipelines::TrainFootForceModel(
        strides, config, {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()}, 150);
    model.training_source = (dir / "walk.csv").string();
    pipelines::SaveFootForceModel(dir / "foot_force.model", model);
    const auto loaded = pipelines::LoadFootForceModel(dir / "foot_force.model");
    std::cout << "model: " << (dir / "foot_force.model").string()
              << "\n\n== 4. stream the test walks through the recognizer ==\n";
    pipelines::FootForceRecognizer recognizer(loaded);
    std::size_t strides_seen = 0, correct = 0;
    double latency_us_sum = 0.0, latency_us_max = 0.0;
    std::string jsonl;
    for (const auto& trial : rec.trials) {
      if (trial.trial == 0) continue;
      recognizer.Reset();
      std::size_t line = 0;
      for (const auto& row : trial.rows) {
        ++line;
        const auto t0 = std::chrono::steady_clock::now();
        const auto r = recognizer.Step(row.left, row.right);
        if (!r) continue;
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        ++strides_seen;
        correct += loaded.classes[static_cast<std::size_t>(r->label)] == trial.label;
        latency_us_sum += us;
        latency_us_max = std::max(latency_us_max, us);
        jsonl += FormatStrideRecognition(loaded, *r, strides_seen, line, "line", line, 0, us);
      }
    }
    io::WriteFileAtomically(dir / "stream.jsonl", jsonl);
    const double n = static_cast<double>(std::max<std::size_t>(1, strides_seen));
    std::cout << fmt::format(
        "{} strides recognised on the test walks, {:.1f} % correct; latency mean {:.2f} us, max {:.2f} us\n",
        strides_seen, 100.0 * static_cast<double>(correct) / n, latency_us_sum / n, latency_us_max);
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
