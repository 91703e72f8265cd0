// The C++ side of bench/compare_recipe_live.py (issue 21): the live cost of a recipe model per
// window and the replay speed of the whole live path, on windows the script's numpy +
// scikit-learn peer reads back and classifies too.
//
//   underfoot_recipe_live_bench_driver --model M --data D --out-dir W [--runs CLASS/ID,...]
//       [--passes 5] [--replay-passes 5]
//
// Runs: every run of the model's recipe under D (pipelines::DiscoverRuns) that has every stream
// (the full view), or the --runs named ones. Per run, as pipelines::PredictRecording does: LoadRun
// on the prediction clock with the model's stream rates, then every window position (one every
// hop from the clock's start) with the view its valid streams allow.
//
// Checks (the driver exits 1 on any failure, so the script never compares wrong windows):
//   - the windows classified here (RecipeWindowClassifier::Classify over spans into the resampled
//     run) equal PredictRecording(model, run, keep_features = true) bit for bit: positions, views,
//     features, probabilities, smoothed probabilities, labels;
//   - replaying the run's files sample by sample (time order, ties in stream order) through
//     RecipeLiveRecognizer::Step gives the same windows with the same bits (positions, views,
//     probabilities, smoothed, labels), in the untimed check pass and in every timed pass;
//   - every timed Classify pass gives the bits of the check pass.
//
// Timing, one thread (std::chrono::steady_clock; the clock's own cost is clock_overhead_ns):
//   classify   per window, --passes passes over every window of every run (the smoother reset at
//              the start of each run, as a new recording): RecipeWindowClassifier::Classify =
//              features (FeaturePlan::Compute) + forest predict_proba + HMM smoothing, each call
//              timed on its own; and the two parts alone (features_only: FeaturePlan::Compute;
//              forest_only: the view's Classifier::PredictProba on the window's features).
//   replay     per run, --replay-passes passes: a fresh RecipeLiveRecognizer, then Step of every
//              sample (pre-parsed, untimed) and Finish, timed as a whole (wall and thread CPU
//              time), records dropped after every Step as a consumer would; the real-time
//              multiple is the recording's duration (its samples' time span) over that time. One
//              more pass times every Step on its own (median, p99; and the Steps that completed
//              a window).
//
// Writes into W (host byte order float64; the layout is in meta.json):
//   channels.f64  per run, per recipe channel (stream channels, then derived), its clock_samples
//                 values on the prediction clock (every run has every stream, so no channel is empty);
//   outputs.f64   per window: the plan's features (NaN for those of streams its view lacks), the
//                 probabilities and the smoothed probabilities (classes each);
//   meta.json     the runs, the windows (run, start sample, view, window number), the layout, the
//                 timings and the checks.
// and prints meta.json's "timing" and "checks" objects as JSON on stdout.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/io/input_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/pipelines/recipe_data.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"

namespace {

namespace fs = std::filesystem;
namespace pl = underfoot::pipelines;
namespace uio = underfoot::io;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double NsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::nano>(b - a).count();
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

/// Keeps the optimiser from dropping a computation whose result is otherwise unused.
template <class T>
void Sink(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

/// Quantile q of v (nearest rank on the sorted values: the value below which a fraction q lies).
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::min(v.size() - 1, rank == 0 ? 0 : rank - 1)];
}

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (const double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

json Summary(const std::vector<double>& ns) {
  return json{{"calls", ns.size()},        {"median_us", Quantile(ns, 0.5) / 1e3}, {"p99_us", Quantile(ns, 0.99) / 1e3},
              {"mean_us", Mean(ns) / 1e3}, {"min_us", Quantile(ns, 0.0) / 1e3},    {"max_us", Quantile(ns, 1.0) / 1e3}};
}

bool SameBits(std::span<const double> a, std::span<const double> b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

/// --key value pairs.
class Options {
 public:
  Options(int argc, char** argv) {
    for (int i = 1; i < argc; i += 2) {
      const std::string key = argv[i];
      if (key.size() < 3 || key.compare(0, 2, "--") != 0 || i + 1 >= argc) {
        throw std::invalid_argument("bad argument '" + key + "': expected --name value pairs");
      }
      pairs_.emplace_back(key.substr(2), argv[i + 1]);
    }
  }
  [[nodiscard]] std::string Text(const std::string& key, const std::string& fallback = "") const {
    for (const auto& [k, v] : pairs_) {
      if (k == key) return v;
    }
    return fallback;
  }
  [[nodiscard]] std::string Required(const std::string& key) const {
    const std::string v = Text(key);
    if (v.empty()) throw std::invalid_argument("--" + key + " is required");
    return v;
  }
  [[nodiscard]] std::size_t Size(const std::string& key, std::size_t fallback) const {
    const std::string v = Text(key);
    if (v.empty()) return fallback;
    std::size_t used = 0;
    const unsigned long long x = std::stoull(v, &used);
    if (used != v.size() || x == 0)
      throw std::invalid_argument("--" + key + ": expected a positive integer, got '" + v + "'");
    return static_cast<std::size_t>(x);
  }
  void CheckKnown(std::initializer_list<std::string_view> known) const {
    for (const auto& [k, v] : pairs_) {
      if (std::find(known.begin(), known.end(), k) == known.end()) throw std::invalid_argument("unknown option --" + k);
    }
  }

 private:
  std::vector<std::pair<std::string, std::string>> pairs_;
};

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

/// One window position of a run, as PredictRecording enumerates them.
struct WindowRef {
  std::size_t run = 0, start = 0, view = 0;
  std::uint64_t number = 0;
};

struct Sample {
  double t = 0.0;
  std::size_t stream = 0;
  std::vector<double> values;
};

struct RunData {
  pl::RunInfo info;
  pl::RunSignals signals;
  std::vector<Sample> samples;                // every stream's samples, time order, ties in stream order
  double duration_s = 0.0;                    // the samples' time span
  std::size_t first_window = 0, windows = 0;  // into the driver's window list
};

/// The run's stream files, parsed by the live path's line parser, merged in time order (ties in
/// stream order), as `stream --input wheel=... --input imu=...` does.
std::vector<Sample> ReadSamples(const pl::RecipeModel& model, const pl::RunInfo& run) {
  std::vector<Sample> samples;
  for (std::size_t s = 0; s < run.files.size(); ++s) {
    if (!run.files[s]) continue;
    pl::RecipeLineParser parser(model.recipe(), s);
    uio::InputLineReader in(*run.files[s], uio::kRecordingCsvLimits);
    std::string line;
    while (in.Next(line)) {
      const auto r = parser.Parse(line);
      if (r.status == pl::RecipeLineParser::Status::kBad) {
        throw std::runtime_error(fmt::format("{}:{}: {}", run.files[s]->string(), in.line_number(), r.error));
      }
      if (r.status == pl::RecipeLineParser::Status::kSample)
        samples.push_back({r.time_s, s, {r.values.begin(), r.values.end()}});
    }
  }
  std::stable_sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) { return a.t < b.t; });
  return samples;
}

/// The window positions of a run with their views (PredictRecording's enumeration).
std::vector<WindowRef> EnumerateWindows(const pl::RecipeModel& model, const pl::RunSignals& sig,
                                        std::size_t run_index) {
  const pl::Recipe& r = model.recipe();
  const std::size_t L = r.window_samples, H = r.hop_samples, n = sig.length;
  std::vector<std::size_t> bad_full(n + 1, 0), bad_required(n + 1, 0);
  for (std::size_t k = 0; k < n; ++k) {
    bad_full[k + 1] = bad_full[k] + (sig.valid[k] == 0 ? 1 : 0);
    bad_required[k + 1] = bad_required[k] + (sig.valid_required[k] == 0 ? 1 : 0);
  }
  const bool all_present = sig.streams_present == r.AllStreams();
  std::vector<WindowRef> out;
  std::uint64_t index = 0;
  for (std::size_t s = 0; s + L <= n; s += H, ++index) {
    std::uint32_t valid = 0;
    if (all_present && bad_full[s + L] == bad_full[s])
      valid = r.AllStreams();
    else if (bad_required[s + L] == bad_required[s])
      valid = r.RequiredStreams();
    const pl::RecipeModelView* view = model.ViewFor(valid);
    if (view == nullptr) continue;
    out.push_back({run_index, s, static_cast<std::size_t>(view - model.views.data()), index});
  }
  return out;
}

/// The spans of one window: channel c's L values, or empty for a channel of a stream the view lacks.
void WindowSpans(const pl::RecipeModel& model, const RunData& run, const WindowRef& w,
                 std::vector<std::span<const double>>& spans) {
  const pl::Recipe& r = model.recipe();
  const auto& view = model.views[w.view];
  for (std::size_t c = 0; c < spans.size(); ++c) {
    const bool usable =
        (r.channel_streams[c] & view.streams) == r.channel_streams[c] && !run.signals.channels[c].empty();
    spans[c] = usable ? std::span<const double>(run.signals.channels[c].data() + w.start, r.window_samples)
                      : std::span<const double>{};
  }
}

/// What a window's classification gave: the check pass keeps the features too.
struct Output {
  std::int32_t label = -1, smoothed_label = -1;
  std::vector<double> features, probabilities, smoothed;
};

class Failures {
 public:
  void Add(std::string message) {
    if (list_.size() < 20) list_.push_back(std::move(message));
    ++count_;
  }
  [[nodiscard]] std::size_t count() const { return count_; }
  [[nodiscard]] json ToJson() const { return json{{"count", count_}, {"first", list_}}; }

 private:
  std::vector<std::string> list_;
  std::size_t count_ = 0;
};

void WriteDoubles(const fs::path& path, const std::vector<double>& values) {
  uio::AtomicOutputFile out(path);
  out.Write(std::string_view(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(double)));
  out.Commit();
}

int Main(int argc, char** argv) {
  const Options opt(argc, argv);
  opt.CheckKnown({"model", "data", "out-dir", "runs", "passes", "replay-passes"});
  const fs::path model_path = opt.Required("model"), data = opt.Required("data"), out_dir = opt.Required("out-dir");
  const std::size_t passes = opt.Size("passes", 5), replay_passes = opt.Size("replay-passes", 5);
  const std::vector<std::string> only = SplitComma(opt.Text("runs"));
  fs::create_directories(out_dir);

  const pl::RecipeModel model = pl::LoadRecipeModel(model_path);
  const pl::Recipe& recipe = model.recipe();
  const std::size_t C = model.classes().size(), F = model.plan().size(), channels = recipe.channel_names.size();
  const std::size_t L = recipe.window_samples;

  // ---- Runs and windows.
  std::vector<pl::RunInfo> chosen;
  for (const auto& run : pl::DiscoverRuns(recipe, data)) {
    const bool named = only.empty() || std::find(only.begin(), only.end(), run.name) != only.end();
    if (named && run.StreamsPresent() == recipe.AllStreams()) chosen.push_back(run);
  }
  for (const auto& name : only) {
    if (std::none_of(chosen.begin(), chosen.end(), [&](const pl::RunInfo& r) { return r.name == name; })) {
      throw std::invalid_argument(fmt::format("--runs: {} is not a run of {} with every stream", name, data.string()));
    }
  }
  if (chosen.empty())
    throw std::invalid_argument(fmt::format("{}: no run with every stream of the recipe", data.string()));

  pl::LoadOptions lo;
  lo.required_clock = true;  // PredictRecording's clock: the live one
  lo.rate_hz = model.stream_rate_hz;
  std::vector<RunData> runs;
  std::vector<WindowRef> windows;
  for (const auto& info : chosen) {
    RunData rd;
    rd.info = info;
    rd.signals = pl::LoadRun(recipe, info, lo);
    rd.samples = ReadSamples(model, info);
    double first = std::numeric_limits<double>::infinity(), last = -first;
    for (const auto& s : rd.samples) {
      first = std::min(first, s.t);
      last = std::max(last, s.t);
    }
    rd.duration_s = last - first;
    const auto w = EnumerateWindows(model, rd.signals, runs.size());
    rd.first_window = windows.size();
    rd.windows = w.size();
    windows.insert(windows.end(), w.begin(), w.end());
    runs.push_back(std::move(rd));
  }
  const std::size_t N = windows.size();
  Failures failures;

  // ---- Check pass: Classify every window, keeping the features; compare with PredictRecording.
  pl::RecipeWindowClassifier classifier(model);
  std::vector<std::span<const double>> spans(channels);
  std::vector<Output> reference(N);
  {
    pl::WindowPrediction w;
    for (const auto& run : runs) {
      classifier.Reset();
      for (std::size_t i = run.first_window; i < run.first_window + run.windows; ++i) {
        WindowSpans(model, run, windows[i], spans);
        classifier.Classify(spans, windows[i].view, w, true);
        reference[i] = {w.label, w.smoothed_label, w.features, w.probabilities, w.smoothed};
      }
      const pl::RecordingPrediction batch = pl::PredictRecording(model, run.info, true);
      if (batch.windows.size() != run.windows) {
        failures.Add(fmt::format("{}: PredictRecording has {} windows, the driver {}", run.info.name,
                                 batch.windows.size(), run.windows));
        continue;
      }
      for (std::size_t j = 0; j < run.windows; ++j) {
        const auto& b = batch.windows[j];
        const auto& ref = windows[run.first_window + j];
        const auto& o = reference[run.first_window + j];
        if (b.window != ref.number || b.end_sample != ref.start + L - 1 || b.view != ref.view || b.label != o.label ||
            b.smoothed_label != o.smoothed_label || !SameBits(b.features, o.features) ||
            !SameBits(b.probabilities, o.probabilities) || !SameBits(b.smoothed, o.smoothed)) {
          failures.Add(fmt::format("{}: window {} differs from PredictRecording's", run.info.name, b.window));
        }
      }
    }
  }

  // The live path's windows, compared with the reference.
  const auto check_live = [&](const RunData& run, const std::vector<pl::WindowPrediction>& live, const char* what) {
    if (live.size() != run.windows) {
      failures.Add(fmt::format("{}: {}: the live path gave {} windows, batch {}", run.info.name, what, live.size(),
                               run.windows));
      return;
    }
    for (std::size_t j = 0; j < run.windows; ++j) {
      const auto& ref = windows[run.first_window + j];
      const auto& o = reference[run.first_window + j];
      const auto& w = live[j];
      if (w.window != ref.number || w.end_sample != ref.start + L - 1 || w.view != ref.view || w.label != o.label ||
          w.smoothed_label != o.smoothed_label || !SameBits(w.probabilities, o.probabilities) ||
          !SameBits(w.smoothed, o.smoothed)) {
        failures.Add(fmt::format("{}: {}: live window {} differs from batch", run.info.name, what, w.window));
        return;
      }
    }
  };

  // ---- Timing (a): Classify per window, and its two parts.
  const double clock_overhead_ns = [] {
    constexpr int kCalls = 100000;
    double best = std::numeric_limits<double>::infinity();
    for (int rep = 0; rep < 5; ++rep) {
      const auto t0 = Clock::now();
      Clock::time_point t{};
      for (int i = 0; i < kCalls; ++i) {
        t = Clock::now();
        Sink(t);
      }
      best = std::min(best, NsBetween(t0, Clock::now()) / kCalls);
    }
    return best;
  }();
  std::vector<double> classify_ns, classify_full_ns, classify_required_ns, features_ns, forest_ns;
  std::vector<double> window_min_ns(N, std::numeric_limits<double>::infinity());
  classify_ns.reserve(N * passes);
  std::size_t pass_mismatch = 0;
  {
    pl::WindowPrediction w;
    for (std::size_t p = 0; p < passes; ++p) {
      for (const auto& run : runs) {
        classifier.Reset();
        for (std::size_t i = run.first_window; i < run.first_window + run.windows; ++i) {
          WindowSpans(model, run, windows[i], spans);
          const auto t0 = Clock::now();
          classifier.Classify(spans, windows[i].view, w, false);
          const auto t1 = Clock::now();
          const double ns = NsBetween(t0, t1);
          classify_ns.push_back(ns);
          (windows[i].view == 0 ? classify_full_ns : classify_required_ns).push_back(ns);
          window_min_ns[i] = std::min(window_min_ns[i], ns);
          if (w.label != reference[i].label || !SameBits(w.probabilities, reference[i].probabilities) ||
              !SameBits(w.smoothed, reference[i].smoothed)) {
            ++pass_mismatch;
          }
        }
      }
    }
    if (pass_mismatch != 0)
      failures.Add(fmt::format("{} timed Classify calls differ from the check pass", pass_mismatch));
    // The parts alone: the feature plan, then the view's forest on the (check pass's) features.
    auto scratch = model.plan().MakeScratch();
    std::vector<double> feats(F), query(F), proba(C);
    double sink = 0.0;
    for (std::size_t p = 0; p < passes; ++p) {
      for (const auto& run : runs) {
        for (std::size_t i = run.first_window; i < run.first_window + run.windows; ++i) {
          if (windows[i].view != 0) continue;
          WindowSpans(model, run, windows[i], spans);
          const auto t0 = Clock::now();
          model.plan().Compute(spans, feats, scratch);
          const auto t1 = Clock::now();
          features_ns.push_back(NsBetween(t0, t1));
          sink += feats[p % F];
          const auto& view = model.views[0];
          for (std::size_t j = 0; j < view.columns.size(); ++j) query[j] = reference[i].features[view.columns[j]];
          const auto t2 = Clock::now();
          const std::int32_t label =
              view.classifier->PredictProba(std::span<const double>(query.data(), view.columns.size()), proba);
          const auto t3 = Clock::now();
          forest_ns.push_back(NsBetween(t2, t3));
          sink += proba[0];
          if (label != reference[i].label || !SameBits(proba, reference[i].probabilities)) ++pass_mismatch;
        }
      }
    }
    Sink(sink);
    if (pass_mismatch != 0) failures.Add(fmt::format("{} forest-only calls differ from the check pass", pass_mismatch));
  }

  // ---- Timing (b): the whole live path, Step by Step, per run.
  json replay_runs = json::array();
  double total_duration = 0.0, total_best_wall = 0.0, total_best_cpu = 0.0, total_median_wall = 0.0;
  std::uint64_t total_pushes = 0, total_clock_samples = 0, total_live_windows = 0;
  std::vector<double> push_ns, push_window_ns, push_plain_ns;
  for (const auto& run : runs) {
    std::vector<pl::LiveRecord> records;
    // Untimed check pass: every window equal to the batch reference.
    {
      pl::RecipeLiveRecognizer live(model);
      std::vector<pl::WindowPrediction> got;
      for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
        if (!run.info.files[s]) live.EndStream(s, records);
      }
      for (const auto& s : run.samples) live.Step(s.stream, s.t, s.values, records);
      live.Finish(records);
      for (auto& r : records) {
        if (r.kind == pl::LiveRecord::Kind::kWindow) got.push_back(std::move(r.window));
      }
      records.clear();
      check_live(run, got, "check pass");
    }
    std::vector<double> wall, cpu;
    std::uint64_t clock_samples = 0, live_windows = 0;
    for (std::size_t p = 0; p < replay_passes; ++p) {
      std::vector<pl::WindowPrediction> got;
      got.reserve(run.windows);
      const double c0 = ThreadCpuSeconds();
      const auto t0 = Clock::now();
      pl::RecipeLiveRecognizer live(model);
      for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
        if (!run.info.files[s]) live.EndStream(s, records);
      }
      for (const auto& s : run.samples) {
        live.Step(s.stream, s.t, s.values, records);
        if (!records.empty()) {
          // What a consumer does with a window: take it (here: keep it for the check after the timing).
          for (auto& r : records) {
            if (r.kind == pl::LiveRecord::Kind::kWindow) got.push_back(std::move(r.window));
          }
          records.clear();
        }
      }
      live.Finish(records);
      const auto t1 = Clock::now();
      const double c1 = ThreadCpuSeconds();
      for (auto& r : records) {
        if (r.kind == pl::LiveRecord::Kind::kWindow) got.push_back(std::move(r.window));
      }
      records.clear();
      wall.push_back(std::chrono::duration<double>(t1 - t0).count());
      cpu.push_back(c1 - c0);
      clock_samples = live.counters().clock_samples;
      live_windows = live.counters().windows;
      check_live(run, got, "timed pass");
    }
    // One more pass timing every Step on its own.
    {
      pl::RecipeLiveRecognizer live(model);
      for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
        if (!run.info.files[s]) live.EndStream(s, records);
      }
      for (const auto& s : run.samples) {
        const auto t0 = Clock::now();
        live.Step(s.stream, s.t, s.values, records);
        const auto t1 = Clock::now();
        const double ns = NsBetween(t0, t1);
        push_ns.push_back(ns);
        bool window = false;
        for (const auto& r : records) window = window || r.kind == pl::LiveRecord::Kind::kWindow;
        (window ? push_window_ns : push_plain_ns).push_back(ns);
        records.clear();
      }
      live.Finish(records);
      records.clear();
    }
    const double best_wall = *std::min_element(wall.begin(), wall.end());
    const double best_cpu = *std::min_element(cpu.begin(), cpu.end());
    std::vector<double> sorted_wall = wall;
    std::sort(sorted_wall.begin(), sorted_wall.end());
    const double median_wall = sorted_wall[sorted_wall.size() / 2];
    total_duration += run.duration_s;
    total_best_wall += best_wall;
    total_best_cpu += best_cpu;
    total_median_wall += median_wall;
    total_pushes += run.samples.size();
    total_clock_samples += clock_samples;
    total_live_windows += live_windows;
    replay_runs.push_back(json{{"run", run.info.name},
                               {"duration_s", run.duration_s},
                               {"samples", run.samples.size()},
                               {"clock_samples", clock_samples},
                               {"windows", live_windows},
                               {"wall_s", wall},
                               {"thread_cpu_s", cpu},
                               {"realtime_multiple_best", run.duration_s / best_wall},
                               {"realtime_multiple_median", run.duration_s / median_wall}});
  }

  // ---- Files for the peer.
  std::vector<double> chan_values, outputs;
  json runs_json = json::array();
  for (const auto& run : runs) {
    const std::size_t offset = chan_values.size();
    for (std::size_t c = 0; c < channels; ++c) {
      const auto& x = run.signals.channels[c];
      if (x.size() != run.signals.length)
        throw std::logic_error(run.info.name + ": a channel is empty although every stream is there");
      chan_values.insert(chan_values.end(), x.begin(), x.end());
    }
    runs_json.push_back(json{{"name", run.info.name},
                             {"label", run.info.label},
                             {"clock_samples", run.signals.length},
                             {"t0", run.signals.t0},
                             {"rate_hz", run.signals.rate_hz},
                             {"channel_offset", offset},
                             {"samples", run.samples.size()},
                             {"duration_s", run.duration_s},
                             {"first_window", run.first_window},
                             {"windows", run.windows}});
  }
  json win = {{"run", json::array()},    {"start", json::array()}, {"view", json::array()},
              {"number", json::array()}, {"label", json::array()}, {"cpp_min_ns", json::array()}};
  outputs.reserve(N * (F + 2 * C));
  for (std::size_t i = 0; i < N; ++i) {
    win["run"].push_back(windows[i].run);
    win["start"].push_back(windows[i].start);
    win["view"].push_back(windows[i].view);
    win["number"].push_back(windows[i].number);
    win["label"].push_back(reference[i].label);
    win["cpp_min_ns"].push_back(window_min_ns[i]);
    const auto& o = reference[i];
    outputs.insert(outputs.end(), o.features.begin(), o.features.end());
    outputs.insert(outputs.end(), o.probabilities.begin(), o.probabilities.end());
    outputs.insert(outputs.end(), o.smoothed.begin(), o.smoothed.end());
  }
  WriteDoubles(out_dir / "channels.f64", chan_values);
  WriteDoubles(out_dir / "outputs.f64", outputs);

  json views = json::array();
  for (const auto& v : model.views)
    views.push_back(json{{"name", v.name}, {"streams", v.streams}, {"columns", v.columns}});
  const double realtime_best = total_duration / total_best_wall;
  const json timing = {{"clock_overhead_ns", clock_overhead_ns},
                       {"passes", passes},
                       {"classify", Summary(classify_ns)},
                       {"classify_full_view", Summary(classify_full_ns)},
                       {"classify_required_view", Summary(classify_required_ns)},
                       {"classify_full_view_per_window_min", Summary([&] {
                          std::vector<double> v;
                          for (std::size_t i = 0; i < N; ++i) {
                            if (windows[i].view == 0) v.push_back(window_min_ns[i]);
                          }
                          return v;
                        }())},
                       {"features_only_full_view", Summary(features_ns)},
                       {"forest_only_full_view", Summary(forest_ns)},
                       {"replay",
                        {{"passes", replay_passes},
                         {"runs", replay_runs},
                         {"duration_s", total_duration},
                         {"pushes", total_pushes},
                         {"clock_samples", total_clock_samples},
                         {"windows", total_live_windows},
                         {"best_wall_s", total_best_wall},
                         {"median_wall_s", total_median_wall},
                         {"best_thread_cpu_s", total_best_cpu},
                         {"realtime_multiple", realtime_best},
                         {"realtime_multiple_median_passes", total_duration / total_median_wall},
                         {"realtime_multiple_cpu", total_duration / total_best_cpu},
                         {"ns_per_push", 1e9 * total_best_wall / static_cast<double>(total_pushes)},
                         {"ns_per_clock_sample", 1e9 * total_best_wall / static_cast<double>(total_clock_samples)},
                         {"us_per_window", 1e6 * total_best_wall / static_cast<double>(total_live_windows)},
                         {"push", Summary(push_ns)},
                         {"push_completing_a_window", Summary(push_window_ns)},
                         {"push_other", Summary(push_plain_ns)}}}};
  const json checks = {{"windows", N},
                       {"full_view_windows", classify_full_ns.size() / passes},
                       {"required_view_windows", classify_required_ns.size() / passes},
                       {"batch_equal_predict_recording", failures.count() == 0},
                       {"failures", failures.ToJson()},
                       {"passed", failures.count() == 0}};
  json meta = {
      {"generator", "bench/recipe_live_bench_driver.cpp"},
      {"model", model_path.string()},
      {"data", data.string()},
      {"compiler", __VERSION__},
      {"classes", model.classes()},
      {"channel_names", recipe.channel_names},
      {"feature_names", model.plan().names()},
      {"window_samples", L},
      {"hop_samples", recipe.hop_samples},
      {"clock_rate_hz", recipe.clock_rate_hz},
      {"views", views},
      {"layout",
       {{"channels.f64", "per run (runs[].channel_offset, in doubles): channel_names x clock_samples float64"},
        {"outputs.f64", "per window: features (feature_names), probabilities (classes), smoothed (classes) float64"}}},
      {"runs", runs_json},
      {"windows", win},
      {"timing", timing},
      {"checks", checks}};
  uio::WriteFileAtomically(out_dir / "meta.json", meta.dump(1) + "\n");
  fmt::print("{}\n", json{{"timing", timing}, {"checks", checks}}.dump(1));
  return failures.count() == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Main(argc, argv);
  } catch (const std::exception& e) {
    fmt::print(stderr, "underfoot_recipe_live_bench_driver: {}\n", e.what());
    return 2;
  }
}
