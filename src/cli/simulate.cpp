// `underfoot simulate SETUP -o FILE`: a simulated recording of one sensing setup.
#include <fmt/format.h>

#include <algorithm>
#include <iostream>
#include <stdexcept>

#include "command.hpp"
#include "foot_force_cli.hpp"
#include "underfoot/io/impact_pad_csv.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "wheel_energy_cli.hpp"

namespace underfoot::cli {
namespace {

/// The ground-truth side file of a simulated impact-pad recording: F.csv -> F.truth.csv.
fs::path ImpactPadTruthPath(const fs::path& frames) {
  fs::path p = frames;
  if (p.extension() == ".csv") p.replace_extension();
  p += ".truth.csv";
  return p;
}

/// docs/formats.md, "Impact-pad frames".
int RunImpactPadSimulate(const std::string& out, const std::string& terrain_list, int impacts, std::uint64_t seed,
                         Progress& progress) {
  pipelines::ImpactPadSessionPlan plan;
  plan.sim.seed = seed;
  plan.sim.impacts_per_run = impacts;
  std::string names;
  for (std::size_t b = 0; b < terrain_list.size();) {
    const std::size_t e = std::min(terrain_list.find(',', b), terrain_list.size());
    const std::string name = terrain_list.substr(b, e - b);
    const auto it = std::find(sim::kImpactPadTerrains.begin(), sim::kImpactPadTerrains.end(), name);
    if (it == sim::kImpactPadTerrains.end()) {
      std::string known;
      for (const auto t : sim::kImpactPadTerrains) known += (known.empty() ? "" : ", ") + std::string(t);
      throw std::invalid_argument(fmt::format("--terrains: unknown terrain '{}' (known: {})", name, known));
    }
    plan.terrains.push_back(static_cast<int>(it - sim::kImpactPadTerrains.begin()));
    names += (names.empty() ? "" : ",") + name;
    b = e + 1;
  }
  if (plan.terrains.empty()) throw std::invalid_argument("--terrains: empty list");
  const auto session = pipelines::SimulateImpactPadSession(plan, progress.Fn());
  const std::vector<std::string> comments = {
      fmt::format("underfoot simulate impact_pad: seed {}, trial {}, set {}, {} impacts per run, terrains {}", seed,
                  plan.trial, plan.set, impacts, names),
      fmt::format("one run per terrain, {} s of silence between runs; ground truth in {}", plan.gap_s,
                  ImpactPadTruthPath(out).filename().string()),
      "s,time_s,cell0_kpa..cell11_kpa,ax_g,ay_g,az_g,temperature_c  (slow frame, 38 Hz)",
      "f,time_s,acoustic,capacitive  (fast frame, 44100 Hz)"};
  EnsureParent(out);
  io::WriteImpactPadCsv(out, session.frames.slow, session.frames.fast, comments);
  pipelines::WriteImpactPadTruthCsv(ImpactPadTruthPath(out), session);
  std::cout << fmt::format("wrote {} ({} runs, {} slow + {} fast frames, {} impacts); ground truth {}\n", out,
                           plan.terrains.size(), session.frames.slow.size(), session.frames.fast.size(),
                           session.truth.size(), ImpactPadTruthPath(out).string());
  return 0;
}

int RunFootForceSimulate(const std::string& out, const std::string& dataset, const SimOptions& sim,
                         Progress& progress) {
  const auto rec = pipelines::SimulateFootForceRecording(sim.Plan(), progress.Fn());
  std::size_t rows = 0;
  for (const auto& t : rec.trials) rows += t.rows.size();
  if (!dataset.empty()) {
    // The recipe layout: a folder per surface, a file per walk (the simulator as a data source).
    const auto files = io::WriteFootForceDataset(dataset, rec);
    std::cout << fmt::format(
        "wrote {} walks ({} samples) in {}, a folder per surface; evaluate them with\n"
        "  underfoot evaluate --recipe foot_force_strides --data {}\n",
        files.size(), rows, dataset, dataset);
    return 0;
  }
  EnsureParent(out);
  io::WriteFootForceCsv(out, rec);
  std::cout << fmt::format("wrote {} ({} walks, {} samples)\n", out, rec.trials.size(), rows);
  return 0;
}

class SimulateCommand final : public Command {
 public:
  explicit SimulateCommand(CLI::App& app)
      : Command(app.add_subcommand("simulate", "Simulate a recording of one sensing setup")) {
    app_->add_option("setup", setup_, "Sensing setup")
        ->check(CLI::IsMember({"foot_force", "impact_pad", "wheel_energy"}));
    auto* out = app_->add_option("-o,--out", out_, "Output CSV (one file)");
    auto* dataset = app_->add_option(
        "--dataset", dataset_,
        "foot_force: write the walks as a dataset instead, a folder per surface and a file per walk under this "
        "folder (the layout recipes read, recipes/foot_force_strides.toml)");
    out->excludes(dataset);
    dataset->excludes(out);
    sim_.Add(app_);
    app_->add_option("--terrains", terrains_,
                     "impact_pad: comma list of terrains, one run each, in this order (default all ten)");
    app_->add_option("--impacts", impacts_, "impact_pad: impacts per run (default 25, the protocol's)")
        ->check(CLI::Range(1, 1000));
    app_->add_option("--trial", trial_, "wheel_energy: sim trial of the session (default 8; training uses 0..4)")
        ->check(CLI::Range(0, 1000000));
  }

  void DeclarePaths(CommandPaths& paths) const override {
    if (out_.empty() && dataset_.empty()) throw std::invalid_argument("simulate: give -o FILE or --dataset DIR");
    if (!dataset_.empty() && setup_ != "foot_force") {
      throw std::invalid_argument(fmt::format(
          "simulate --dataset: only foot_force writes a dataset layout; {} writes one recording (-o)", setup_));
    }
    if (!out_.empty()) paths.Out("-o", out_);
    if (setup_ == "impact_pad" && !out_.empty())
      paths.Out("(ground truth beside -o)", ImpactPadTruthPath(out_).string());
  }

  int Run(const RunContext& ctx) override {
    if (setup_ == "wheel_energy") return RunWheelEnergySimulate(out_, trial_, sim_.seed);
    if (setup_ == "impact_pad") return RunImpactPadSimulate(out_, terrains_, impacts_, sim_.seed, *ctx.progress);
    return RunFootForceSimulate(out_, dataset_, sim_, *ctx.progress);
  }

 private:
  std::string setup_ = "foot_force";
  std::string out_, dataset_;
  SimOptions sim_;
  std::string terrains_ =
      "wood_board,foam_mat,gravel,rug,metal_plate,concrete_block,dry_mulch,wet_mulch,dry_poppy_seeds,wet_poppy_seeds";
  int impacts_ = 25;
  int trial_ = 8;
};

}  // namespace

std::unique_ptr<Command> MakeSimulateCommand(CLI::App& app) { return std::make_unique<SimulateCommand>(app); }

}  // namespace underfoot::cli
