// underfoot: the command-line tool. Subcommands: simulate, train, evaluate, stream, demo.
#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

#include "underfoot/eval/html_report.hpp"
#include "underfoot/eval/svg.hpp"
#include "underfoot/io/impact_pad_csv.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/mcu_export.hpp"
#include "underfoot/pipelines/impact_pad.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"
#include "underfoot/pipelines/wheel_energy.hpp"
#include "underfoot/pipelines/wheel_energy_borealtc.hpp"
#include "underfoot/pipelines/recipe.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_eval.hpp"
#include "underfoot/pipelines/recipe_model.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"
#include "stream_service.hpp"
#include "wheel_energy_cli.hpp"

namespace {

namespace fs = std::filesystem;
using namespace underfoot;  // NOLINT(google-build-using-namespace)

/// Progress on stderr: a rewritten line on a terminal, one line per stage elsewhere.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(isatty(fileno(stderr)) != 0) {}
  void operator()(const std::string& stage, std::size_t done, std::size_t total) {
    if (quiet_) return;
    if (tty_) {
      // A bar redrawn in place: [#########...........] 12/50 stage
      constexpr std::size_t kWidth = 30;
      const std::size_t filled = total == 0 ? kWidth : done * kWidth / total;
      std::fprintf(stderr, "\r[%s%s] %zu/%zu %s\x1b[K%s", std::string(filled, '#').c_str(), std::string(kWidth - filled, '.').c_str(),
                   done, total, stage.c_str(), done == total ? "\n" : "");
    } else if (done == total) {
      std::fprintf(stderr, "[%s] %zu/%zu done\n", stage.c_str(), done, total);
    }
    std::fflush(stderr);
  }
  eval::ProgressFn Fn() {
    return [this](const std::string& s, std::size_t d, std::size_t t) { (*this)(s, d, t); };
  }

 private:
  bool quiet_;
  bool tty_;
};

struct FeatureOptions {
  std::size_t stride_samples = 76;
  std::size_t window = 0;  // 0 = M/2
  std::size_t points = 20;
  std::string feet = "both";
  std::string segmentation = "onset";
  bool quantise = false;
  std::size_t warmup = 2;

  void Add(CLI::App* app) {
    app->add_option("--stride-samples", stride_samples,
                    "Stride length M in samples (190 frames x 20 ms at 20 Hz = 76; at least --points / 2, as a stride holds d points)")
        ->check(CLI::Range(4, 512));
    app->add_option("--window", window, "Sliding window N in samples (default M/2)")->check(CLI::Range(0, 512));
    app->add_option("--points", points, "Points d sampled per descriptor curve and foot")->check(CLI::Range(2, 64));
    app->add_option("--feet", feet, "Feet in the feature vector")->check(CLI::IsMember({"left", "right", "both"}));
    app->add_option("--segmentation", segmentation, "Stride segmentation: onset (foot-contact onset) or fixed (every M samples)")
        ->check(CLI::IsMember({"onset", "fixed"}));
    app->add_flag("--quantise-8bit", quantise, "Quantise descriptor outputs to 8 bits as on the microcontroller");
    app->add_option("--warmup-strides", warmup, "Strides skipped at the start of each walk")->check(CLI::Range(0, 100000));
  }
  [[nodiscard]] features::StrideFeatureConfig Config() const {
    auto c = pipelines::DefaultFootForceFeatures(stride_samples);
    if (window != 0) c.window_length = window;
    if (window > stride_samples) throw std::invalid_argument(fmt::format("--window {} exceeds the stride length M = {}", window, stride_samples));
    c.points = points;
    c.feet = feet == "left" ? features::FeetMode::kLeft : (feet == "right" ? features::FeetMode::kRight : features::FeetMode::kBoth);
    c.segmenter.mode = segmentation == "onset" ? core::SegmentationMode::kContactOnset : core::SegmentationMode::kFixedCount;
    c.quantise_8bit = quantise;
    c.segmenter.warmup_strides = warmup;
    return c;
  }
  [[nodiscard]] std::vector<std::pair<std::string, std::string>> Describe(const features::StrideFeatureConfig& c) const {
    return {{"stride M", fmt::format("{} samples", stride_samples)},
            {"window N", fmt::format("{} samples", c.window_length)},
            {"points d", fmt::format("{}", c.points)},
            {"feet", feet},
            {"segmentation", segmentation},
            {"8-bit", quantise ? "yes" : "no"}};
  }
};

struct SimOptions {
  std::uint64_t seed = 1;
  int train_strides = 160;
  int test_strides = 110;
  void Add(CLI::App* app) {
    app->add_option("--seed", seed, "Simulator seed");
    app->add_option("--train-strides", train_strides, "Steady strides of each surface's training walk (trial 0)")->check(CLI::Range(1, 100000));
    app->add_option("--test-strides", test_strides, "Steady strides of each surface's test walk (trial 1)")->check(CLI::Range(1, 100000));
  }
  [[nodiscard]] pipelines::SimulatedWalkPlan Plan() const {
    pipelines::SimulatedWalkPlan p;
    p.sim.seed = seed;
    p.train_strides = train_strides;
    p.test_strides = test_strides;
    return p;
  }
};

io::FootForceRecording LoadOrSimulate(const std::string& input, const SimOptions& sim, Progress& progress, std::string& source) {
  if (!input.empty()) {
    source = input;
    return io::ReadFootForceCsv(input);
  }
  source = fmt::format("simulated walk (seed {}, {} + {} strides per surface)", sim.seed, sim.train_strides, sim.test_strides);
  return pipelines::SimulateFootForceRecording(sim.Plan(), progress.Fn());
}

void EnsureParent(const fs::path& p) {
  if (!p.has_parent_path()) return;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot create its folder {}: {}", p.string(), p.parent_path().string(), ec.message()));
}

struct EvaluateOutputs {
  std::string json_path;
  std::string html_path;
};

eval::FootForceEvaluation RunEvaluate(const io::FootForceRecording& rec, const features::StrideFeatureConfig& config,
                                      const FeatureOptions& fo, const std::string& source, const EvaluateOutputs& out,
                                      std::uint64_t seed, Progress& progress) {
  const auto strides = pipelines::ExtractFootForceStrides(rec, config, progress.Fn());
  eval::FootForceProtocol protocol;
  protocol.seed = seed;
  const auto e = eval::EvaluateFootForce(strides, protocol, progress.Fn());
  std::cout << eval::FormatFootForceTables(e) << std::flush;
  if (!out.json_path.empty()) {
    EnsureParent(out.json_path);
    auto j = eval::FootForceEvaluationToJson(e);
    j["source"] = source;
    j["strides_extracted"] = strides.rows();
    eval::WriteTextFile(out.json_path, j.dump(1) + "\n");
    std::cout << "JSON result: " << out.json_path << "\n";
  }
  if (!out.html_path.empty()) {
    EnsureParent(out.html_path);
    eval::ReportContext ctx;
    ctx.source = source;
    ctx.settings = fo.Describe(config);
    eval::WriteFootForceReport(out.html_path, e, ctx);
    std::cout << "HTML report: " << fs::absolute(out.html_path).string() << "\n";
  }
  return e;
}

// ---- The impact-pad setup: simulate, train and stream (docs/formats.md, "Impact-pad frames")

/// The ground-truth side file of a simulated recording: F.csv -> F.truth.csv.
fs::path ImpactPadTruthPath(const fs::path& frames) {
  fs::path p = frames;
  if (p.extension() == ".csv") p.replace_extension();
  p += ".truth.csv";
  return p;
}

int RunImpactPadSimulate(const std::string& out, const std::string& terrain_list, int impacts, std::uint64_t seed, Progress& progress) {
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
      fmt::format("underfoot simulate impact_pad: seed {}, trial {}, set {}, {} impacts per run, terrains {}", seed, plan.trial, plan.set,
                  impacts, names),
      fmt::format("one run per terrain, {} s of silence between runs; ground truth in {}", plan.gap_s,
                  ImpactPadTruthPath(out).filename().string()),
      "s,time_s,cell0_kpa..cell11_kpa,ax_g,ay_g,az_g,temperature_c  (slow frame, 38 Hz)",
      "f,time_s,acoustic,capacitive  (fast frame, 44100 Hz)"};
  EnsureParent(out);
  io::WriteImpactPadCsv(out, session.frames.slow, session.frames.fast, comments);
  pipelines::WriteImpactPadTruthCsv(ImpactPadTruthPath(out), session);
  std::cout << fmt::format("wrote {} ({} runs, {} slow + {} fast frames, {} impacts); ground truth {}\n", out, plan.terrains.size(),
                           session.frames.slow.size(), session.frames.fast.size(), session.truth.size(), ImpactPadTruthPath(out).string());
  return 0;
}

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
  model.training_source = fmt::format("simulated impact-pad protocol: seed {}, {} terrains x {} trials x {} sets, {} impacts per run",
                                      data_options.sim.seed, data.classes.size(), data_options.trials, data_options.sets,
                                      data_options.sim.impacts_per_run);
  EnsureParent(out);
  pipelines::SaveImpactPadModel(out, model);
  std::cout << fmt::format("wrote {}: {} terrains, {} training impacts from {} runs, random forest of {} trees "
                           "(simulate + extract {:.1f} s, fit {:.1f} s)\n",
                           out, model.classes.size(), data.rows(), data.num_groups, trees,
                           std::chrono::duration<double>(t1 - t0).count(), std::chrono::duration<double>(t2 - t1).count());
  return 0;
}

struct StreamStats {
  std::size_t strides = 0;
  std::size_t correct = 0;
  double latency_us_sum = 0.0;
  double latency_us_max = 0.0;
};

/// `evaluate --recipe wheel_energy --data <BorealTC folder>`: the energy classifier adapted to a
/// skid-steer robot (docs/wheel_energy_borealtc.md).
int RunBorealEnergyEvaluate(const std::string& data, const std::string& json_path, const std::string& html_path, Progress& progress) {
  const auto fn = progress.Fn();
  const auto r = pipelines::RunBorealEnergyStudy(data, {}, [&](std::string_view step) {
    if (fn) fn(std::string(step), 1, 1);
  });
  std::cout << pipelines::FormatBorealEnergyTables(r);
  if (!json_path.empty()) {
    EnsureParent(json_path);
    eval::WriteTextFile(json_path, r.ToJson().dump(1) + "\n");
    std::cout << "JSON: " << json_path << "\n";
  }
  if (!html_path.empty()) {
    EnsureParent(html_path);
    pipelines::WriteBorealEnergyHtml(r, html_path);
    std::cout << "Report: " << fs::absolute(html_path).string() << "\n";
  }
  return 0;
}

int RunWheelEnergyEvaluate(bool quick, std::size_t threads, const std::string& json_path, const std::string& html_path,
                           Progress& progress) {
  auto options = pipelines::WheelEnergyProtocol(quick);
  options.threads = threads;
  options.progress = progress.Fn();
  const auto results = pipelines::RunWheelEnergyStudies(options);
  std::cout << pipelines::FormatWheelEnergyTables(results);
  if (!json_path.empty()) {
    EnsureParent(json_path);
    eval::WriteTextFile(json_path, pipelines::ToJson(results).dump(1) + "\n");
    std::cout << "JSON: " << json_path << "\n";
  }
  if (!html_path.empty()) {
    EnsureParent(html_path);
    pipelines::WriteWheelEnergyHtml(results, html_path);
    std::cout << "Report: " << fs::absolute(html_path).string() << "\n";
  }
  return 0;
}

/// `evaluate --recipe skin_vibration [--data <HapMat folder>]` (docs/skin_vibration.md).
int RunSkinVibrationEvaluate(bool quick, std::size_t threads, const std::string& data, const std::string& json_path,
                             const std::string& html_path, Progress& progress) {
  std::string json_text;
  if (!data.empty()) {
    pipelines::HapMatOptions options;
    options.threads = threads;
    options.progress = progress.Fn();
    const auto r = pipelines::RunHapMatStudy(data, options);
    std::cout << pipelines::FormatHapMatTables(r);
    json_text = pipelines::ToJson(r).dump(1);
    if (!html_path.empty()) {
      EnsureParent(html_path);
      pipelines::WriteHapMatHtml(r, html_path);
    }
  } else {
    auto options = pipelines::SkinVibrationProtocol(quick);
    options.threads = threads;
    options.progress = progress.Fn();
    const auto r = pipelines::RunSkinVibrationStudies(options);
    std::cout << pipelines::FormatSkinVibrationTables(r);
    json_text = pipelines::ToJson(r).dump(1);
    if (!html_path.empty()) {
      EnsureParent(html_path);
      pipelines::WriteSkinVibrationHtml(r, html_path);
    }
  }
  if (!json_path.empty()) {
    EnsureParent(json_path);
    eval::WriteTextFile(json_path, json_text + "\n");
    std::cout << "JSON: " << json_path << "\n";
  }
  if (!html_path.empty()) std::cout << "Report: " << fs::absolute(html_path).string() << "\n";
  return 0;
}

int RunImpactPadEvaluate(bool quick, std::size_t threads, std::size_t repetitions, const std::string& studies,
                         const std::string& features_csv, const std::string& features_in, const std::string& json_path,
                         const std::string& html_path, Progress& progress) {
  pipelines::ImpactPadDatasetOptions data_options;
  data_options.threads = threads;
  if (quick) data_options.sim.impacts_per_run = 10;
  data_options.progress = progress.Fn();
  pipelines::ImpactPadStudyOptions options;
  options.threads = threads;
  options.progress = progress.Fn();
  if (quick) {
    options.repetitions = 5;
    options.study_repetitions = 2;
    options.trees = 20;
  }
  if (repetitions > 0) options.repetitions = repetitions, options.study_repetitions = std::min(options.study_repetitions, repetitions);
  for (std::size_t b = 0; b < studies.size();) {
    const std::size_t e = std::min(studies.find(',', b), studies.size());
    const std::string name = studies.substr(b, e - b);
    if (name != "compare" && name != "changes" && name != "sensors" && name != "corruption" && name != "pca" && name != "trials")
      throw std::invalid_argument("--study: unknown '" + name + "' (compare, changes, sensors, corruption, pca, trials)");
    options.studies.push_back(name);
    b = e + 1;
  }
  data_options.corrupted_variants =
      options.studies.empty() || std::find(options.studies.begin(), options.studies.end(), "corruption") != options.studies.end();
  if (!features_in.empty() && options.studies.empty()) options.studies = {"compare", "changes", "sensors", "pca", "trials"};
  if (!features_in.empty() && std::find(options.studies.begin(), options.studies.end(), "corruption") != options.studies.end())
    throw std::invalid_argument("--features: the corruption study needs the signals; simulate instead");
  const auto t0 = std::chrono::steady_clock::now();
  const auto data = features_in.empty() ? pipelines::BuildImpactPadDataset(data_options) : pipelines::ReadImpactPadFeaturesCsv(features_in);
  const double build_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!features_csv.empty()) {
    EnsureParent(features_csv);
    pipelines::WriteImpactPadFeaturesCsv(features_csv, data);
  }
  const auto results = pipelines::RunImpactPadStudies(data, options);
  std::cout << pipelines::FormatImpactPadTables(results);
  const double per_impact = 1.0 / static_cast<double>(std::max<std::size_t>(1, data.rows()));
  std::cout << fmt::format("\ntime: simulate + extract {:.1f} s (thread time per impact: simulation {:.0f} us, segmentation + 81 "
                           "features {:.0f} us, the 8 corrupted variants {:.0f} us), studies {:.1f} s\n",
                           build_s, 1e6 * data.simulate_s * per_impact, 1e6 * data.extract_s * per_impact, 1e6 * data.corrupt_s * per_impact,
                           results.studies_s);
  if (!json_path.empty()) {
    EnsureParent(json_path);
    eval::WriteTextFile(json_path, pipelines::ToJson(results).dump(1) + "\n");
    std::cout << "JSON: " << json_path << "\n";
  }
  if (!html_path.empty()) {
    EnsureParent(html_path);
    pipelines::WriteImpactPadReport(html_path, results);
    std::cout << "Report: " << fs::absolute(html_path).string() << "\n";
  }
  if (!features_csv.empty()) std::cout << "Features: " << features_csv << "\n";
  return 0;
}

/// `underfoot export`: the model header, and with --input the input header and the host's outputs.
int RunExport(const std::string& model, const std::string& target, const std::string& out, bool fixed_point, const std::string& input,
              const std::string& input_out, const std::string& host_out, std::size_t max_input) {
  if (input.empty() && (!input_out.empty() || !host_out.empty() || max_input != 0))
    throw std::invalid_argument("--input-out, --host-out and --max-input need --input");
  if (!input.empty() && input_out.empty()) throw std::invalid_argument("--input needs --input-out (the input buffer header to write)");
  pipelines::McuExportOptions o;
  o.target = pipelines::McuTargetFromName(target);
  o.fixed_point = fixed_point;
  o.input = input;
  o.max_input = max_input;
  const auto e = pipelines::ExportModelForMcu(model, o);
  EnsureParent(out);
  eval::WriteTextFile(out, e.header);
  std::cout << "wrote " << out << "\n";
  if (!input_out.empty()) {
    EnsureParent(input_out);
    eval::WriteTextFile(input_out, e.input_header);
    std::cout << "wrote " << input_out << "\n";
  }
  if (!host_out.empty()) {
    EnsureParent(host_out);
    eval::WriteTextFile(host_out, e.host_output);
    std::cout << "wrote " << host_out << "\n";
  }
  for (const auto& line : e.report) std::cout << line << "\n";
  return 0;
}

/// `train --recipe R --data D -o M`: a recipe model on every window of the dataset (docs/recipes.md).
int RunRecipeTrain(const std::string& recipe_path, const std::string& data, const std::string& out, const std::string& view,
                   const std::string& model_type, bool quick, std::size_t threads, const CLI::App* train, Progress& progress) {
  if (data.empty()) throw std::invalid_argument("train --recipe needs --data (the dataset folder)");
  for (const char* option : {"-i", "--descriptor", "--max-strides", "--memory-a", "--seed"}) {
    if (train->count(option) != 0) throw std::invalid_argument(fmt::format("train --recipe: {} is for the built-in setups", option));
  }
  const std::string text = io::ReadInputFileAs<pipelines::RecipeError>(recipe_path, io::kRecipeLimits);
  pipelines::RecipeTrainOptions o;
  o.view = view;
  if (!model_type.empty()) o.model_type = model_type;
  o.quick = quick;
  o.threads = threads;
  o.progress = progress.Fn();
  // The run files are inputs too: the model must not replace one of them.
  {
    const auto recipe = pipelines::ParseRecipe(text, recipe_path);
    std::vector<io::NamedPath> inputs{{"--recipe", recipe_path}};
    for (const auto& run : pipelines::DiscoverRuns(recipe, data)) {
      for (const auto& file : run.files) {
        if (file) inputs.push_back({"--data (run " + run.name + ")", *file});
      }
    }
    const std::vector<io::NamedPath> outputs{{"-o", out}};
    io::RefuseOutputsThatAreInputs(inputs, outputs);
  }
  const auto model = pipelines::TrainRecipeModel(text, recipe_path, data, o);
  EnsureParent(out);
  pipelines::SaveRecipeModel(out, model);
  std::cout << fmt::format("wrote {}: recipe {}, {} classes, {}; {} runs\n", out, model.recipe().name, model.classes().size(),
                           model.model_description, model.runs);
  for (const auto& v : model.views) {
    std::string streams;
    for (std::size_t s = 0; s < model.recipe().streams.size(); ++s) {
      if ((v.streams & (1U << s)) != 0) streams += (streams.empty() ? "" : " + ") + model.recipe().streams[s].name;
    }
    std::cout << fmt::format("  {} view ({}): {} features, {} training windows from {} runs\n", v.name, streams, v.columns.size(),
                             v.training_windows, v.training_runs);
  }
  return 0;
}

/// `predict -m M -i RUN`: a recipe model on a new recording.
int RunPredict(const std::string& model_path, std::vector<std::string> inputs, const std::string& run_id, const std::string& json,
               const std::string& csv, const std::string& html) {
  const std::string kind = io::ReadModelFileKind(model_path);
  if (kind != pipelines::kRecipeModelKind) {
    throw io::ModelFileError(fmt::format("{}: a '{}' model; predict takes recipe models (train --recipe); the built-in setups have "
                                         "evaluate and stream", model_path, io::ShownText(kind)));
  }
  const auto model = pipelines::LoadRecipeModel(model_path);
  pipelines::RunInfo run;
  if (!run_id.empty()) {
    if (inputs.size() != 1 || inputs[0].find('=') != std::string::npos) throw std::invalid_argument("--run goes with one run folder (-i FOLDER)");
    bool found = false;
    for (const auto& r : pipelines::FindRunsIn(model.recipe(), inputs[0])) {
      if (r.id == run_id) {
        run = r;
        found = true;
      }
    }
    if (!found) throw pipelines::DataError(fmt::format("{}: no run {} of the recipe's streams here", inputs[0], io::ShownText(run_id)));
  } else {
    run = pipelines::FindRecording(model, inputs);
  }
  std::vector<io::NamedPath> in_files{{"-m", model_path}};
  for (const auto& f : run.files) {
    if (f) in_files.push_back({"-i", *f});
  }
  std::vector<io::NamedPath> outs;
  for (const auto& [o, p] : {std::pair<const char*, std::string>{"--json", json}, {"--csv", csv}, {"--html", html}}) {
    if (!p.empty()) outs.push_back({o, p});
  }
  io::RefuseOutputsThatAreInputs(in_files, outs);
  const auto p = pipelines::PredictRecording(model, run);
  std::cout << pipelines::FormatPrediction(model, p);
  if (!json.empty()) {
    EnsureParent(json);
    eval::WriteTextFile(json, pipelines::ToJson(model, p).dump(1) + "\n");
    std::cout << "JSON: " << json << "\n";
  }
  if (!csv.empty()) {
    EnsureParent(csv);
    eval::WriteTextFile(csv, pipelines::PredictionCsv(model, p));
    std::cout << "CSV: " << csv << "\n";
  }
  if (!html.empty()) {
    EnsureParent(html);
    pipelines::WritePredictionReport(html, model, p);
    std::cout << "Report: " << fs::absolute(html).string() << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"underfoot: surface recognition from a robot's own body signals"};
  app.set_version_flag("--version", std::string("underfoot ") + UNDERFOOT_VERSION);
  app.require_subcommand(1);
  app.fallthrough(true);  // global options (-q) also after the subcommand
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress output on stderr");

  // simulate
  auto* simulate = app.add_subcommand("simulate", "Simulate a recording of one sensing setup");
  std::string sim_setup = "foot_force", sim_out;
  SimOptions sim_opts;
  simulate->add_option("setup", sim_setup, "Sensing setup")->check(CLI::IsMember({"foot_force", "impact_pad", "wheel_energy"}));
  simulate->add_option("-o,--out", sim_out, "Output CSV")->required();
  sim_opts.Add(simulate);
  std::string sim_terrains = "wood_board,foam_mat,gravel,rug,metal_plate,concrete_block,dry_mulch,wet_mulch,dry_poppy_seeds,wet_poppy_seeds";
  int sim_impacts = 25;
  simulate->add_option("--terrains", sim_terrains, "impact_pad: comma list of terrains, one run each, in this order (default all ten)");
  simulate->add_option("--impacts", sim_impacts, "impact_pad: impacts per run (default 25, the protocol's)")->check(CLI::Range(1, 1000));
  int sim_trial = 8;
  simulate->add_option("--trial", sim_trial, "wheel_energy: sim trial of the session (default 8; training uses 0..4)")->check(CLI::Range(0, 1000000));

  // train
  auto* train = app.add_subcommand("train", "Train the online recognizer: foot_force (one reference pattern per surface, from -i) "
                                            "or impact_pad (random forest on the simulated protocol)");
  std::string train_setup = "foot_force", train_in, train_out, train_desc = "fused";
  FeatureOptions train_fo;
  std::size_t train_max = 150;
  train->add_option("--setup", train_setup, "Sensing setup")->check(CLI::IsMember({"foot_force", "impact_pad", "wheel_energy"}));
  train->add_option("-i,--input", train_in, "foot_force: recording CSV (each surface's first trial is used for training)");
  bool train_quick = false;
  train->add_flag("--quick", train_quick, "impact_pad: CI mode, 10 impacts per run and 20 trees; wheel_energy: 1 + 1 sessions, 150 windows per class");
  double train_memory_a = 0.0;
  std::uint64_t train_seed = 1;
  train->add_option("--memory-a", train_memory_a, "wheel_energy: membership memory coefficient a in (0, 1] (default 0.5, chosen by the evaluation)")
      ->check(CLI::Range(1e-9, 1.0));
  train->add_option("--seed", train_seed, "wheel_energy: simulator seed (default 1)");
  train->add_option("-o,--out", train_out, "Model file to write")->required();
  std::string train_recipe, train_data, train_view, train_model;
  std::size_t train_threads = 2;
  train->add_option("--recipe", train_recipe, "Recipe file (docs/recipes.md): train a recipe model on every window of --data");
  train->add_option("--data", train_data, "With --recipe: the dataset folder");
  train->add_option("--view", train_view, "With --recipe: full, required or both (default: both when the recipe has an optional stream)")
      ->check(CLI::IsMember({"full", "required", "both"}));
  train->add_option("--model", train_model,
                    "With --recipe: replace the recipe's model (random_forest, gaussian_nb, knn, svm, mlp, logistic_regression, decision_tree, "
                    "xgboost)")
      ->check(CLI::IsMember({"random_forest", "gaussian_nb", "knn", "svm", "mlp", "logistic_regression", "decision_tree", "xgboost"}));
  train->add_option("--threads", train_threads, "With --recipe: threads for reading, features and training")->check(CLI::Range(1, 256));
  train->add_option("--descriptor", train_desc, "rms, mav, var, wl, var_centred, or fused (the four published)");
  train->add_option("--max-strides", train_max, "Training strides per surface (0 = all of the first trial)");
  train_fo.Add(train);

  // evaluate
  auto* evaluate = app.add_subcommand("evaluate", "Evaluate in the method's shapes (a)-(d); simulated walk by default");
  std::string eval_setup = "foot_force", eval_in;
  EvaluateOutputs eval_out{"out/evaluation.json", "out/report.html"};
  FeatureOptions eval_fo;
  SimOptions eval_sim;
  evaluate->add_option("--setup", eval_setup, "Sensing setup")->check(CLI::IsMember({"foot_force"}));
  evaluate->add_option("-i,--input", eval_in, "Recording CSV (default: simulate)");
  std::string eval_recipe, eval_data, eval_export, eval_model;
  bool eval_quick = false;
  std::size_t eval_threads = 2;
  evaluate->add_option("--recipe", eval_recipe,
                       "Recipe file (docs/recipes.md): evaluate a dataset it describes; or a built-in method: 'impact_pad', "
                       "'wheel_energy', 'skin_vibration' (docs/<name>.md)");
  std::string eval_studies, eval_features_csv;
  std::size_t eval_repetitions = 0;
  evaluate->add_option("--study", eval_studies, "With --recipe impact_pad: comma list of compare,changes,sensors,corruption,pca,trials (default all)");
  evaluate->add_option("--repetitions", eval_repetitions, "With --recipe impact_pad: repetitions of the grouped split (default 100; --quick 5)");
  evaluate->add_option("--export-features", eval_features_csv, "With --recipe impact_pad: write the impact x 81 feature matrix (CSV)");
  std::string eval_features_in;
  evaluate->add_option("--features", eval_features_in,
                       "With --recipe impact_pad: rerun the studies on an exported feature matrix instead of simulating (no corruption study)");
  evaluate->add_option("--data", eval_data, "Dataset folder for --recipe");
  evaluate->add_option("--export-windows", eval_export, "With --recipe: write every window, its folds and features (CSV)");
  evaluate->add_option("--model", eval_model,
                       "With --recipe: replace the recipe's model (random_forest, gaussian_nb, knn, svm, mlp, logistic_regression, "
                       "decision_tree, xgboost)")
      ->check(CLI::IsMember({"random_forest", "gaussian_nb", "knn", "svm", "mlp", "logistic_regression", "decision_tree", "xgboost"}));
  evaluate->add_flag("--quick", eval_quick, "With --recipe: CI mode, at most 20 trees and one repetition");
  evaluate->add_option("--threads", eval_threads, "With --recipe: threads for reading, features and training")->check(CLI::Range(1, 256));
  evaluate->add_option("--json", eval_out.json_path, "JSON result path ('' for none)");
  evaluate->add_option("--html", eval_out.html_path, "HTML report path ('' for none)");
  eval_fo.Add(evaluate);
  eval_sim.Add(evaluate);

  // predict
  auto* predict = app.add_subcommand("predict", "Classify a new recording with a recipe model (docs/recipes.md, Predict): per window its "
                                                "time, label, probabilities and smoothed probabilities; an accuracy when labels are known");
  std::string pred_model, pred_run, pred_json, pred_csv, pred_html;
  std::vector<std::string> pred_inputs;
  predict->add_option("-m,--model", pred_model, "Recipe model file (train --recipe)")->required();
  predict->add_option("-i,--input", pred_inputs, "A run folder, or STREAM=FILE for each stream (repeat -i)")->required();
  predict->add_option("--run", pred_run, "With a folder of several runs: the run id to classify");
  predict->add_option("--json", pred_json, "Write every window as JSON here");
  predict->add_option("--csv", pred_csv, "Write every window as CSV here");
  predict->add_option("--html", pred_html, "Write the timeline report (HTML) here");

  // stream
  auto* stream = app.add_subcommand("stream", "Recognise live, as a service (docs/stream.md): strides (foot_force model), impacts "
                                              "(impact_pad) or surfaces (wheel_energy) from a file, stdin, a serial device or a UDP port");
  cli::StreamServiceOptions so;
  stream->add_option("-m,--model", so.model, "Model file")->required();
  stream->add_option("-i,--input,--in", so.inputs,
                     "Input: '-' for stdin, a file, a serial/pseudo-terminal device (reopened when it comes back), or udp:PORT / "
                     "udp:ADDRESS:PORT. Recipe models: STREAM=SPEC once per stream (repeat --input), or one SPEC whose lines "
                     "start with the stream name");
  stream->add_option("--optional-timeout", so.optional_timeout_s,
                     "Recipe models: seconds (on the required streams' clock) after which a silent optional stream is not waited "
                     "for and windows use the required-stream model (default max(1 s, 3 sample periods))")
      ->check(CLI::Range(0.0, 3600.0));
  stream->add_option("--clock-jump", so.clock_jump_s,
                     "Recipe models: a time jump (s) that restarts the clock (default max(10 s, 10 windows))")
      ->check(CLI::Range(0.0, 1e9));
  stream->add_option("--framing", so.framing, "text (lines) or binary (checksummed frames with sequence numbers; foot_force)")
      ->check(CLI::IsMember({"text", "binary"}));
  stream->add_option("--baud", so.baud, "Serial line speed for a terminal device (default 115200)");
  stream->add_option("--reconnect-ms", so.reconnect_ms, "Interval between attempts to reopen a device that went away (default 200)")
      ->check(CLI::Range(1, 600000));
  stream->add_option("--unix-socket", so.unix_socket, "Also write the JSON lines to every client of a Unix socket at this path");
  bool stream_no_stdout = false;
  stream->add_flag("--no-stdout", stream_no_stdout, "Do not write the JSON lines to stdout (with --unix-socket)");
  stream->add_option("--max-fill", so.max_fill,
                     "foot_force: bridge at most this many missing samples by interpolation; a longer gap restarts the stride (default 8)")
      ->check(CLI::Range(0, 1000));
  stream->add_option("--health", so.health_path, "Write the health counters (JSON) here at exit; SIGUSR1 prints them on stderr any time");
  stream->add_option("--surface-db", so.surface_db,
                     "wheel_energy: surface database file, loaded if it exists (else the model's) and saved after every identification");
  stream->add_option("--max-strides,--max-impacts,--max-recognitions", so.max_events,
                     "Stop after this many recognitions (0 = until end of input, or SIGINT/SIGTERM)");

  // seal
  auto* seal = app.add_subcommand("seal", "Seal a recipe file: a first line with its CRC-32 and size, so that a damaged, truncated or "
                                          "edited copy is refused (docs/recipes.md, Sealing)");
  std::string seal_path;
  seal->add_option("recipe", seal_path, "Recipe file, rewritten in place")->required();

  // export
  auto* exp = app.add_subcommand("export", "A trained model as a constexpr C++ header for the microcontroller (docs/mcu.md), with "
                                            "the exact RAM its state needs; optionally a test input and the host's outputs on it");
  std::string exp_model, exp_target = "cortex-m4", exp_out, exp_input, exp_input_out, exp_host_out;
  bool exp_fixed = false;
  std::size_t exp_max = 0;
  exp->add_option("-m,--model", exp_model, "Model file (foot_force, impact_pad or wheel_energy)")->required();
  exp->add_option("--target", exp_target, "cortex-m4 (float FPU) or cortex-m0plus (no FPU)")->check(CLI::IsMember({"cortex-m4", "cortex-m0plus"}));
  exp->add_option("-o,--out", exp_out, "Model header to write")->required();
  exp->add_flag("--fixed-point", exp_fixed, "impact_pad: int16 thresholds and features (the label loss on --input is printed)");
  exp->add_option("--input", exp_input, "Test input: a foot-force recording CSV, an impact-pad or a wheel-energy frame recording");
  exp->add_option("--input-out", exp_input_out, "With --input: the input buffer header to write");
  exp->add_option("--host-out", exp_host_out, "With --input: the host's output lines on the input (the firmware prints the same format)");
  exp->add_option("--max-input", exp_max, "With --input: at most this many samples / impacts / frames (0 = all)");

  // demo
  auto* demo = app.add_subcommand("demo", "Main job: simulate, train, evaluate, stream, report");
  std::string demo_dir = "out";
  SimOptions demo_sim;
  FeatureOptions demo_fo;
  demo->add_option("--out-dir", demo_dir, "Output directory");
  demo_sim.Add(demo);
  demo_fo.Add(demo);

  CLI11_PARSE(app, argc, argv);
  Progress progress(quiet);
  // A write past a file-size limit (ulimit -f) fails with EFBIG and is reported, instead of
  // killing the process with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  int rc = 0;
  try {
   rc = [&]() -> int {
    // Every output that names the same file as an input (or as another output) is refused here,
    // before anything is read or written: `train -i same.csv -o same.csv` must not replace the
    // recording with the model. Defaults that depend on what is read are checked again there.
    std::vector<io::NamedPath> inputs;
    std::vector<io::NamedPath> outputs;
    const auto in = [&](const char* option, const std::string& path) {
      if (!path.empty()) inputs.push_back({option, path});
    };
    const auto out = [&](const char* option, const std::string& path) {
      if (!path.empty()) outputs.push_back({option, path});
    };
    if (*simulate) {
      out("-o", sim_out);
      if (sim_setup == "impact_pad" && !sim_out.empty()) out("(ground truth beside -o)", ImpactPadTruthPath(sim_out).string());
    } else if (*train) {
      in("-i", train_in);
      in("--recipe", train_recipe);
      in("--data", train_data);
      out("-o", train_out);
    } else if (*predict) {
      in("-m", pred_model);
      for (const auto& p : pred_inputs) in("-i", p.find('=') != std::string::npos && !fs::exists(p) ? p.substr(p.find('=') + 1) : p);
      out("--json", pred_json);
      out("--csv", pred_csv);
      out("--html", pred_html);
    } else if (*evaluate) {
      in("-i", eval_in);
      if (fs::exists(eval_recipe)) in("--recipe", eval_recipe);
      in("--data", eval_data);
      in("--features", eval_features_in);
      out("--json", eval_out.json_path);
      out("--html", eval_out.html_path);
      out("--export-windows", eval_export);
      out("--export-features", eval_features_csv);
    } else if (*stream) {
      in("-m", so.model);
      for (const auto& spec : so.inputs) {
        const auto eq = spec.find('=');
        const std::string path = eq != std::string::npos && !fs::exists(spec) ? spec.substr(eq + 1) : spec;
        if (path != "-" && path.rfind("udp:", 0) != 0) in("-i", path);
      }
      out("--health", so.health_path);
      out("--surface-db", so.surface_db);  // written after identifications: never the model or the input
    } else if (*exp) {
      in("-m", exp_model);
      in("--input", exp_input);
      out("-o", exp_out);
      out("--input-out", exp_input_out);
      out("--host-out", exp_host_out);
    }
    io::RefuseOutputsThatAreInputs(inputs, outputs);
    if (*train && !train_recipe.empty()) {
      return RunRecipeTrain(train_recipe, train_data, train_out, train_view, train_model, train_quick, train_threads, train, progress);
    } else if (*predict) {
      return RunPredict(pred_model, pred_inputs, pred_run, pred_json, pred_csv, pred_html);
    }
    if (*simulate && sim_setup == "wheel_energy") {
      return cli::RunWheelEnergySimulate(sim_out, sim_trial, sim_opts.seed);
    } else if (*train && train_setup == "wheel_energy") {
      if (!train_in.empty()) throw std::invalid_argument("train --setup wheel_energy simulates its sweeps; it takes no -i");
      return cli::RunWheelEnergyTrain(train_out, train_quick, train_memory_a, train_seed, progress.Fn());
    } else if (*simulate && sim_setup == "impact_pad") {
      return RunImpactPadSimulate(sim_out, sim_terrains, sim_impacts, sim_opts.seed, progress);
    } else if (*simulate) {
      EnsureParent(sim_out);
      const auto rec = pipelines::SimulateFootForceRecording(sim_opts.Plan(), progress.Fn());
      io::WriteFootForceCsv(sim_out, rec);
      std::size_t rows = 0;
      for (const auto& t : rec.trials) rows += t.rows.size();
      std::cout << fmt::format("wrote {} ({} walks, {} samples)\n", sim_out, rec.trials.size(), rows);
    } else if (*train && train_setup == "impact_pad") {
      if (!train_in.empty()) throw std::invalid_argument("train --setup impact_pad simulates its protocol; it takes no -i");
      return RunImpactPadTrain(train_out, train_quick, progress);
    } else if (*train) {
      if (train_in.empty()) throw std::invalid_argument("train --setup foot_force needs -i/--input (a recording CSV)");
      const auto config = train_fo.Config();
      std::vector<features::Descriptor> descs;
      if (train_desc == "fused") {
        descs.assign(features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end());
      } else if (const auto d = features::DescriptorFromName(train_desc)) {
        descs.push_back(*d);
      } else {
        throw std::invalid_argument("--descriptor: unknown '" + train_desc + "' (rms, mav, var, wl, var_centred, fused)");
      }
      const auto rec = io::ReadFootForceCsv(train_in);
      const auto strides = pipelines::ExtractFootForceStrides(rec, config, progress.Fn());
      auto model = pipelines::TrainFootForceModel(strides, config, descs, train_max);
      model.training_source = train_in;
      EnsureParent(train_out);
      pipelines::SaveFootForceModel(train_out, model);
      std::cout << fmt::format("wrote {}: {} surfaces, {} descriptor(s), {} training strides, {} values per pattern\n",
                               train_out, model.classes.size(), model.descriptors.size(), model.training_strides, model.dim());
    } else if (*evaluate && eval_recipe == "wheel_energy" && !fs::exists(eval_recipe)) {
      if (!eval_model.empty() || !eval_export.empty() || !eval_studies.empty() || !eval_features_csv.empty() || !eval_features_in.empty())
        throw std::invalid_argument("--recipe wheel_energy runs the method's studies itself; --model, --export-windows, --study, "
                                    "--export-features and --features are for other recipes");
      if (!eval_data.empty())
        return RunBorealEnergyEvaluate(eval_data, evaluate->count("--json") ? eval_out.json_path : "out/wheel_energy_borealtc.json",
                                       evaluate->count("--html") ? eval_out.html_path : "out/wheel_energy_borealtc.html", progress);
      return RunWheelEnergyEvaluate(eval_quick, eval_threads, evaluate->count("--json") ? eval_out.json_path : "out/wheel_energy.json",
                                    evaluate->count("--html") ? eval_out.html_path : "out/wheel_energy.html", progress);
    } else if (*evaluate && eval_recipe == "skin_vibration" && !fs::exists(eval_recipe)) {
      if (!eval_model.empty() || !eval_export.empty() || !eval_studies.empty() || !eval_features_csv.empty() || !eval_features_in.empty())
        throw std::invalid_argument("--recipe skin_vibration runs the method's studies itself; --model, --export-windows, --study, "
                                    "--export-features and --features are for other recipes");
      const bool real = !eval_data.empty();
      return RunSkinVibrationEvaluate(eval_quick, eval_threads, eval_data,
                                      evaluate->count("--json") ? eval_out.json_path : real ? "out/skin_vibration_hapmat.json" : "out/skin_vibration.json",
                                      evaluate->count("--html") ? eval_out.html_path : real ? "out/skin_vibration_hapmat.html" : "out/skin_vibration.html",
                                      progress);
    } else if (*evaluate && eval_recipe == "impact_pad" && !fs::exists(eval_recipe)) {
      if (!eval_data.empty()) throw std::invalid_argument("--recipe impact_pad simulates its protocol; it takes no --data");
      if (!eval_model.empty() || !eval_export.empty())
        throw std::invalid_argument("--recipe impact_pad compares every model itself and exports with --export-features; --model and "
                                    "--export-windows are for recipe files");
      return RunImpactPadEvaluate(eval_quick, eval_threads, eval_repetitions, eval_studies, eval_features_csv, eval_features_in,
                                  evaluate->count("--json") ? eval_out.json_path : "out/impact_pad.json",
                                  evaluate->count("--html") ? eval_out.html_path : "out/impact_pad.html", progress);
    } else if (*evaluate && !eval_recipe.empty()) {
      if (eval_data.empty()) throw std::invalid_argument("--recipe needs --data (the dataset folder)");
      if (!eval_in.empty()) throw std::invalid_argument("--recipe reads its runs from --data; -i is for the foot-force setup");
      const auto recipe = pipelines::LoadRecipe(eval_recipe);
      pipelines::RecipeEvalOptions options;
      options.quick = eval_quick;
      options.threads = eval_threads;
      if (!eval_model.empty()) options.model_type = eval_model;
      if (!eval_export.empty()) {
        EnsureParent(eval_export);
        options.export_windows = eval_export;
      }
      options.progress = progress.Fn();
      const auto e = pipelines::EvaluateRecipe(recipe, eval_data, options);
      std::cout << pipelines::FormatRecipeTables(e);
      if (evaluate->count("--json") == 0) eval_out.json_path = "out/" + recipe.name + ".json";
      if (evaluate->count("--html") == 0) eval_out.html_path = "out/" + recipe.name + ".html";
      // The run files the recipe finds in --data are inputs too (a listing, nothing read yet).
      for (const auto& run : pipelines::DiscoverRuns(recipe, eval_data)) {
        for (const auto& file : run.files) {
          if (file) inputs.push_back({"--data (run " + run.name + ")", *file});
        }
      }
      if (recipe.evaluation.mixed.enabled) {
        try {
          for (const auto& file : pipelines::FindRun(recipe, eval_data, recipe.evaluation.mixed.folder, recipe.evaluation.mixed.run).files) {
            if (file) inputs.push_back({"--data (the mixed run)", *file});
          }
        } catch (const std::exception&) {
          // A missing mixed run is reported by the evaluation itself, in its own words.
        }
      }
      outputs = {{"--json", eval_out.json_path}, {"--html", eval_out.html_path}, {"--export-windows", eval_export}};
      std::erase_if(outputs, [](const io::NamedPath& p) { return p.path.empty(); });
      io::RefuseOutputsThatAreInputs(inputs, outputs);
      if (!eval_out.json_path.empty()) {
        EnsureParent(eval_out.json_path);
        eval::WriteTextFile(eval_out.json_path, pipelines::ToJson(e).dump(2) + "\n");
        std::cout << "JSON: " << eval_out.json_path << "\n";
      }
      if (!eval_out.html_path.empty()) {
        EnsureParent(eval_out.html_path);
        pipelines::WriteRecipeReport(eval_out.html_path, e);
        std::cout << "Report: " << fs::absolute(eval_out.html_path).string() << "\n";
      }
      if (!eval_export.empty()) std::cout << "Windows: " << eval_export << "\n";
    } else if (*evaluate) {
      std::string source;
      const auto rec = LoadOrSimulate(eval_in, eval_sim, progress, source);
      RunEvaluate(rec, eval_fo.Config(), eval_fo, source, eval_out, eval_sim.seed, progress);
    } else if (*exp) {
      return RunExport(exp_model, exp_target, exp_out, exp_fixed, exp_input, exp_input_out, exp_host_out, exp_max);
    } else if (*seal) {
      const std::string sealed = pipelines::SealRecipe(io::ReadInputFile(seal_path, io::kRecipeLimits));
      (void)pipelines::ParseRecipe(sealed, seal_path);  // a recipe that does not load is not sealed
      // A fresh exclusive temporary file, fsynced and renamed (a planted RECIPE.tmp is never written through).
      io::WriteFileAtomically(seal_path, sealed);
      if (!quiet) std::cout << fmt::format("sealed {}: {}\n", seal_path, sealed.substr(0, sealed.find('\n')));
      return 0;
    } else if (*stream) {
      if (so.inputs.empty()) so.inputs.push_back("-");
      so.input = so.inputs.front();
      so.quiet = quiet;
      so.to_stdout = !stream_no_stdout;
      if (!so.to_stdout && so.unix_socket.empty()) throw std::invalid_argument("--no-stdout needs --unix-socket (else nothing is written)");
      return cli::RunStreamService(so);
    } else if (*demo) {
      const fs::path dir(demo_dir);
      EnsureParent(dir / "walk.csv");
      const auto config = demo_fo.Config();
      std::cout << "== 1. simulate: two walks per surface on five surfaces ==\n";
      const auto rec = pipelines::SimulateFootForceRecording(demo_sim.Plan(), progress.Fn());
      io::WriteFootForceCsv(dir / "walk.csv", rec);
      std::cout << "recording: " << (dir / "walk.csv").string() << "\n\n== 2. evaluate ==\n";
      std::string source = fmt::format("simulated walk (seed {}), {}", demo_sim.seed, (dir / "walk.csv").string());
      RunEvaluate(rec, config, demo_fo, source,
                                 {(dir / "evaluation.json").string(), (dir / "report.html").string()}, demo_sim.seed, progress);
      std::cout << "\n== 3. train the online recognizer ==\n";
      const auto strides = pipelines::ExtractFootForceStrides(rec, config);
      auto model = pipelines::TrainFootForceModel(strides, config,
                                                  {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()}, 150);
      model.training_source = (dir / "walk.csv").string();
      pipelines::SaveFootForceModel(dir / "foot_force.model", model);
      const auto loaded = pipelines::LoadFootForceModel(dir / "foot_force.model");
      std::cout << "model: " << (dir / "foot_force.model").string() << "\n\n== 4. stream the test walks through the recognizer ==\n";
      pipelines::FootForceRecognizer recognizer(loaded);
      StreamStats stats;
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
          ++stats.strides;
          stats.correct += loaded.classes[static_cast<std::size_t>(r->label)] == trial.label;
          stats.latency_us_sum += us;
          stats.latency_us_max = std::max(stats.latency_us_max, us);
          jsonl += cli::FormatStrideRecognition(loaded, *r, stats.strides, line, "line", line, 0, us);
        }
      }
      io::WriteFileAtomically(dir / "stream.jsonl", jsonl);
      std::cout << fmt::format("{} strides recognised on the test walks, {:.1f} % correct; latency mean {:.2f} us, max {:.2f} us\n",
                               stats.strides, 100.0 * static_cast<double>(stats.correct) / static_cast<double>(std::max<std::size_t>(1, stats.strides)),
                               stats.latency_us_sum / static_cast<double>(std::max<std::size_t>(1, stats.strides)), stats.latency_us_max);
      std::cout << "stream output (one JSON line per stride): " << (dir / "stream.jsonl").string() << "\n";
      std::cout << "\nReport: " << fs::absolute(dir / "report.html").string() << "\n";
    }
    return 0;
   }();
  } catch (const std::bad_alloc&) {
    // Every size an input can ask for is bounded before it is allocated (docs/formats.md, "Bounds");
    // this is the last resort when the machine itself runs out.
    std::fprintf(stderr, "underfoot: error: out of memory: the machine has not enough memory for this input "
                         "(the bounds of docs/formats.md were not reached); nothing more was written\n");
    return 1;
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "underfoot: error: %s\n", ex.what());
    return 1;
  }
  // What was printed must have reached standard output (`underfoot evaluate > /dev/full`).
  if (rc != 0) return rc;
  std::cout.flush();
  if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
    std::fprintf(stderr, "underfoot: error: writing to standard output failed: %s\n", std::strerror(errno != 0 ? errno : EIO));
    return 1;
  }
  return 0;
}
