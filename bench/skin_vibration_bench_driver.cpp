// The C++ side of bench/compare_skin_vibration.py (issue 6): the skin-vibration method's SVM grid
// search, single-record SVM prediction, EM Gaussian-mixture fits and descriptor extraction, each
// timed on data the script's scikit-learn / numpy peer reads too.
//
//   underfoot_skin_vibration_bench_driver data --out-dir D [--set mobility+correlation] [--seed 1]
//       [--train-fraction 0.7] [--folds 10] [--cv-repeats 10] [--fold-seed 1] [--raw-records 20]
//       [--threads 2]
//   underfoot_skin_vibration_bench_driver grid --train D/svm_train.csv --folds D/folds.csv
//       --C 0.5,2,... --gamma 0.00048828125,... [--threads 1,2] [--repeats 3]
//   underfoot_skin_vibration_bench_driver predict --train D/svm_train.csv --test D/svm_test.csv
//       --C c --gamma g [--seed 1] [--calls 20000] [--fit-repeats 5] --out D/predict_cpp.csv
//   underfoot_skin_vibration_bench_driver gmm --data D/gmm_data.csv [--seed 1] [--tol 1e-3]
//       [--max-iter 100] [--reg-covar 1e-6] [--n-init 10] [--repeats 200] [--repeats-ninit 50]
//       --out D/gmm_labels_cpp.csv
//   underfoot_skin_vibration_bench_driver descriptors --raw D/raw_records.bin --records N
//       [--samples 250] [--repeats 200] --out D/descriptors_cpp.csv
//
// data: pipelines::BuildSkinDataset(SkinVibrationProtocol(false)) (150 sliding records, 5
// textures x 2 weights x 15 trials, full 24-value descriptor vectors), then, as the texture study
// of RunSkinVibrationStudies: skin::StratifiedSplit of the texture labels (--train-fraction,
// --seed), the --set columns of the training and test records (skin::SelectRows), and
// eval::RepeatedStratifiedFolds of the training labels (--folds x --cv-repeats, --fold-seed).
// Writes into D (numbers as %.17g, which std::from_chars reads back to the same doubles):
//   sliding.csv       record, texture, weight, trial, v0..v23: the full vectors of all records;
//   svm_train.csv, svm_test.csv   record, label, f0..f<dim-1>: the --set columns of each part;
//   folds.csv         rep0..rep<R-1>: per training row, its fold in each repeat;
//   gmm_data.csv      record, texture, weight, z0..z<dim-1>: the --set columns of all records,
//                     z-scored with their own mean and population sd (skin::Standardiser, as
//                     skin::ClusterRecords does);
//   raw_records.bin   --raw-records sliding records simulated again (sim::SkinSlideSimulator::Run),
//                     evenly spaced over the 150: their accelerometers as float64 (host byte
//                     order), record-major, each channel-major 14 cells x 3 axes x samples;
//   raw_records.csv   record, texture, weight, trial of each raw record.
// and prints one JSON object: sizes, the split, the default grid (eval::SvmGrid::Default()), and
// whether every raw record's descriptors equal the dataset's vector bit for bit.
//
// grid: eval::SvmGridSearch over the fold assignments of folds.csv and the (C, gamma) grid given,
// --repeats times per thread count (wall and process CPU time); prints every cell's mean and
// population sd of the fold accuracies, the best index and whether every run gave the same.
//
// predict: models::train::TrainSvm with probabilities (libsvm -b 1, --seed for its Platt CV) on
// svm_train.csv; writes per test row the vote, the probabilities' argmax and the probabilities;
// single-row latency of SvmPredictor::PredictProba and SvmPredictor::Vote (raw row: the model's
// standardisation runs inside the call), --calls calls cycling through the test rows, each timed
// with steady_clock (median, p99; the clock's cost is clock_overhead_ns, included), and a plain
// loop without clocks (loop_mean_us).
//
// gmm: for full and diagonal covariances, (a) the explicit start: the k-means++ seeds
// (models::train::KMeansPlusPlusSeeds with the first start's seed, the first output of
// SplitMix64(--seed)), and the start they give (FitGaussianMixture with
// max_iter = 0: nearest-seed assignment + M step), then FitGaussianMixture from that start
// (GaussianMixtureInit), --repeats times; (b) FitGaussianMixture with its own seeded k-means++
// starts (--n-init), --repeats-ninit times. Prints the starts, lower bounds, iterations, scores
// and median fit times; writes the hard labels of every record for (a) and (b).
//
// descriptors: features::ComputeSkinDescriptors<double> (layout {2 arms, 7 cells}) of each raw
// record, --repeats passes, each record timed on its own in every pass; "best" sums the per-record
// minima, "median" is over whole passes (both per record). Writes the 24 values of each record.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/eval/svm_grid_search.hpp"
#include "underfoot/features/skin_descriptors.hpp"
#include "underfoot/io/numeric_csv.hpp"
#include "underfoot/models/train/gaussian_mixture.hpp"
#include "underfoot/models/train/svm_train.hpp"
#include "underfoot/pipelines/skin_vibration.hpp"
#include "underfoot/pipelines/skin_vibration_common.hpp"
#include "underfoot/sim/skin_slide_sim.hpp"

namespace {

namespace fs = std::filesystem;
namespace pl = underfoot::pipelines;
namespace mt = underfoot::models::train;
namespace ft = underfoot::features;
namespace ev = underfoot::eval;
namespace sm = underfoot::sim;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr std::size_t kArms = sm::kSkinArms;

double SecondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
double NsBetween(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::nano>(b - a).count();
}
double CpuSeconds(std::clock_t c0) { return static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC; }

/// Keeps the optimiser from dropping a computation whose result is otherwise unused.
template <class T>
void Sink(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

double MedianOf(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 == 1 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

/// --key value pairs after the subcommand.
class Options {
 public:
  Options(int argc, char** argv) {
    for (int i = 2; i < argc; i += 2) {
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
    if (v.empty()) throw std::invalid_argument("missing --" + key);
    return v;
  }
  [[nodiscard]] std::size_t Count(const std::string& key, std::size_t fallback) const {
    const std::string v = Text(key);
    if (v.empty()) return fallback;
    std::size_t used = 0;
    const unsigned long long n = std::stoull(v, &used);
    if (used != v.size() || v[0] == '-') throw std::invalid_argument("--" + key + " " + v + ": not a count");
    return static_cast<std::size_t>(n);
  }
  [[nodiscard]] double Real(const std::string& key, double fallback) const {
    const std::string v = Text(key);
    if (v.empty()) return fallback;
    std::size_t used = 0;
    const double d = std::stod(v, &used);
    if (used != v.size() || !std::isfinite(d)) throw std::invalid_argument("--" + key + " " + v + ": not a number");
    return d;
  }
  [[nodiscard]] std::vector<double> Reals(const std::string& key) const {
    std::vector<double> out;
    std::stringstream ss(Required(key));
    for (std::string item; std::getline(ss, item, ',');) {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument("--" + key + ": '" + item + "' is not a number");
    }
    return out;
  }
  [[nodiscard]] std::vector<std::size_t> Counts(const std::string& key, const std::string& fallback) const {
    std::vector<std::size_t> out;
    std::stringstream ss(Text(key, fallback));
    for (std::string item; std::getline(ss, item, ',');) out.push_back(static_cast<std::size_t>(std::stoull(item)));
    return out;
  }

 private:
  std::vector<std::pair<std::string, std::string>> pairs_;
};

std::string Num(double v) {
  std::array<char, 40> buf{};
  std::snprintf(buf.data(), buf.size(), "%.17g", v);
  return buf.data();
}

std::ofstream OpenOut(const fs::path& path) {
  std::ofstream out(path);
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
  return out;
}

/// A labelled matrix as written by `data`: columns record, label, f0.. (svm_*.csv).
struct Labelled {
  std::size_t rows = 0, dim = 0;
  std::vector<double> x;
  std::vector<std::int32_t> y;
  [[nodiscard]] std::span<const double> Row(std::size_t r) const {
    return std::span<const double>(x).subspan(r * dim, dim);
  }
};

Labelled ReadLabelled(const fs::path& path) {
  const auto t = underfoot::io::ReadNumericCsv(path);
  if (t.columns.size() < 3 || t.columns[0] != "record" || t.columns[1] != "label") {
    throw std::runtime_error(path.string() + ": expected columns record,label,f0,...");
  }
  Labelled m;
  m.rows = t.rows;
  m.dim = t.columns.size() - 2;
  for (std::size_t r = 0; r < t.rows; ++r) {
    const double label = t.At(r, 1);
    if (label < 0 || label != std::floor(label))
      throw std::runtime_error(path.string() + ": a label is not a class index");
    m.y.push_back(static_cast<std::int32_t>(label));
    for (std::size_t j = 0; j < m.dim; ++j) m.x.push_back(t.At(r, 2 + j));
  }
  return m;
}

std::size_t NumClasses(const std::vector<std::int32_t>& y) {
  return y.empty() ? 0 : static_cast<std::size_t>(*std::max_element(y.begin(), y.end())) + 1;
}

// ---------------------------------------------------------------- data
int Data(const Options& o) {
  const fs::path dir = o.Required("out-dir");
  fs::create_directories(dir);
  const std::string set_name = o.Text("set", "mobility+correlation");
  const std::uint64_t seed = o.Count("seed", 1);
  const double train_fraction = o.Real("train-fraction", 0.7);
  const std::size_t folds = o.Count("folds", 10);
  const std::size_t cv_repeats = o.Count("cv-repeats", 10);
  const std::uint64_t fold_seed = o.Count("fold-seed", seed);
  const std::size_t raw_records = o.Count("raw-records", 20);
  const std::size_t threads = std::max<std::size_t>(1, o.Count("threads", 2));

  pl::SkinVibrationOptions opt = pl::SkinVibrationProtocol(false);
  opt.threads = threads;
  const auto t_build = Clock::now();
  const pl::SkinDataset d = pl::BuildSkinDataset(opt);
  const double build_s = SecondsSince(t_build);
  const std::size_t n = d.sliding.size();
  const auto trials = static_cast<std::size_t>(opt.trials);
  const ft::SkinDescriptorSet& set = pl::skin::FindSet(set_name);
  const std::size_t dim = ft::SkinSelectionLength(set.parts, kArms);
  const std::size_t full_len = ft::SkinDescriptorLength(kArms);

  {
    auto out = OpenOut(dir / "sliding.csv");
    out << "record,texture,weight,trial";
    for (std::size_t j = 0; j < full_len; ++j) out << ",v" << j;
    out << '\n';
    for (std::size_t i = 0; i < n; ++i) {
      out << i << ',' << d.sliding_texture[i] << ',' << d.sliding_weight[i] << ',' << i % trials;
      for (const double v : d.sliding[i]) out << ',' << Num(v);
      out << '\n';
    }
  }

  const pl::skin::Split split = pl::skin::StratifiedSplit(d.sliding_texture, train_fraction, seed);
  const auto write_part = [&](const fs::path& path, const std::vector<std::size_t>& rows) {
    const auto x = pl::skin::SelectRows(d.sliding, rows, kArms, set.parts);
    auto out = OpenOut(path);
    out << "record,label";
    for (std::size_t j = 0; j < dim; ++j) out << ",f" << j;
    out << '\n';
    for (std::size_t k = 0; k < rows.size(); ++k) {
      out << rows[k] << ',' << d.sliding_texture[rows[k]];
      for (std::size_t j = 0; j < dim; ++j) out << ',' << Num(x[k * dim + j]);
      out << '\n';
    }
  };
  write_part(dir / "svm_train.csv", split.train);
  write_part(dir / "svm_test.csv", split.test);
  const auto y_train = pl::skin::GatherLabels(d.sliding_texture, split.train);
  const auto assignments = ev::RepeatedStratifiedFolds(y_train, folds, cv_repeats, fold_seed);
  {
    auto out = OpenOut(dir / "folds.csv");
    for (std::size_t r = 0; r < assignments.size(); ++r) out << (r ? "," : "") << "rep" << r;
    out << '\n';
    for (std::size_t i = 0; i < y_train.size(); ++i) {
      for (std::size_t r = 0; r < assignments.size(); ++r) out << (r ? "," : "") << assignments[r][i];
      out << '\n';
    }
  }

  // All records, z-scored with their own statistics: the mixtures' input.
  std::vector<std::size_t> all(n);
  std::iota(all.begin(), all.end(), std::size_t{0});
  const auto x_all = pl::skin::SelectRows(d.sliding, all, kArms, set.parts);
  const auto scaler = pl::skin::Standardiser::Fit(x_all, n, dim);
  const auto z = scaler.Apply(x_all);
  {
    auto out = OpenOut(dir / "gmm_data.csv");
    out << "record,texture,weight";
    for (std::size_t j = 0; j < dim; ++j) out << ",z" << j;
    out << '\n';
    for (std::size_t i = 0; i < n; ++i) {
      out << i << ',' << d.sliding_texture[i] << ',' << d.sliding_weight[i];
      for (std::size_t j = 0; j < dim; ++j) out << ',' << Num(z[i * dim + j]);
      out << '\n';
    }
  }

  // Raw records: the accelerometers of evenly spaced sliding records, simulated again. Record i of
  // the dataset is (texture, weight, trial) = (i / (2 trials), (i / trials) % 2, i % trials), as
  // BuildSkinDataset numbers them.
  const sm::SkinSlideSimulator simulator(opt.sim);
  const std::size_t raw_n = std::min(raw_records, n);
  std::size_t samples = 0;
  bool raw_match = true;
  json raw_list = json::array();
  {
    std::ofstream bin(dir / "raw_records.bin", std::ios::binary);
    if (!bin) throw std::runtime_error((dir / "raw_records.bin").string() + ": cannot write");
    auto meta = OpenOut(dir / "raw_records.csv");
    meta << "record,texture,weight,trial\n";
    for (std::size_t k = 0; k < raw_n; ++k) {
      const std::size_t i = k * n / raw_n;
      const int texture = d.sliding_texture[i];
      const int weight = d.sliding_weight[i];
      const auto trial = static_cast<int>(i % trials);
      const sm::SkinRecording rec = simulator.Run(texture, sm::kSkinWeightsKg[static_cast<std::size_t>(weight)], trial,
                                                  sm::SkinBehaviour::kSliding);
      if (k == 0) samples = rec.samples;
      if (rec.samples != samples ||
          rec.accel.size() != static_cast<std::size_t>(sm::kSkinCells * sm::kSkinAxes) * samples) {
        throw std::runtime_error("raw record " + std::to_string(i) + ": unexpected size");
      }
      raw_match = raw_match && pl::SkinAccelDescriptors(rec) == d.sliding[i];
      bin.write(reinterpret_cast<const char*>(rec.accel.data()),
                static_cast<std::streamsize>(rec.accel.size() * sizeof(double)));
      meta << i << ',' << texture << ',' << weight << ',' << trial << '\n';
      raw_list.push_back(i);
    }
    if (!bin) throw std::runtime_error("raw_records.bin: write failed");
  }

  const ev::SvmGrid grid = ev::SvmGrid::Default();
  std::vector<std::size_t> per_class(sm::kSkinTextures.size(), 0);
  for (const auto label : y_train) ++per_class[static_cast<std::size_t>(label)];
  const json out = {
      {"compiler", __VERSION__},
      {"build_dataset_s", build_s},
      {"threads", threads},
      {"records", n},
      {"textures", std::vector<std::string>(sm::kSkinTextures.begin(), sm::kSkinTextures.end())},
      {"full_length", full_len},
      {"set", set_name},
      {"dim", dim},
      {"seed", seed},
      {"train_fraction", train_fraction},
      {"train_rows", split.train.size()},
      {"test_rows", split.test.size()},
      {"train_per_class", per_class},
      {"folds", folds},
      {"cv_repeats", cv_repeats},
      {"fold_seed", fold_seed},
      {"default_grid", {{"C", grid.C}, {"gamma", grid.gamma}}},
      {"standardiser", {{"mean", scaler.mean}, {"scale", scaler.scale}}},
      {"raw",
       {{"records", raw_list},
        {"samples", samples},
        {"cells", sm::kSkinCells},
        {"axes", sm::kSkinAxes},
        {"layout", {{"arms", kArms}, {"cells_per_arm", sm::kSkinCellsPerArm}}},
        {"descriptors_equal_dataset", raw_match}}},
  };
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ---------------------------------------------------------------- grid
int Grid(const Options& o) {
  const Labelled train = ReadLabelled(o.Required("train"));
  const auto folds = underfoot::io::ReadNumericCsv(o.Required("folds"));
  if (folds.rows != train.rows)
    throw std::runtime_error("folds.csv has " + std::to_string(folds.rows) + " rows, the training part " +
                             std::to_string(train.rows));
  std::vector<std::vector<std::size_t>> assignments(folds.columns.size(), std::vector<std::size_t>(train.rows));
  for (std::size_t r = 0; r < folds.columns.size(); ++r) {
    for (std::size_t i = 0; i < train.rows; ++i) {
      const double f = folds.At(i, r);
      if (f < 0 || f != std::floor(f)) throw std::runtime_error("folds.csv: a fold is not a non-negative integer");
      assignments[r][i] = static_cast<std::size_t>(f);
    }
  }
  ev::SvmGrid grid;
  grid.C = o.Reals("C");
  grid.gamma = o.Reals("gamma");
  const auto thread_counts = o.Counts("threads", "1,2");
  const std::size_t repeats = std::max<std::size_t>(1, o.Count("repeats", 3));
  const std::size_t classes = NumClasses(train.y);
  std::size_t splits = 0;
  for (const auto& a : assignments) splits += *std::max_element(a.begin(), a.end()) + 1;

  ev::SvmGridSearchResult first;
  bool have_first = false, identical = true;
  json timing = json::object();
  for (const std::size_t t : thread_counts) {
    std::vector<double> wall, cpu;
    for (std::size_t rep = 0; rep < repeats; ++rep) {
      const auto t0 = Clock::now();
      const std::clock_t c0 = std::clock();
      auto r = ev::SvmGridSearch(train.x, train.rows, train.dim, train.y, classes, grid, assignments, {}, t);
      wall.push_back(SecondsSince(t0));
      cpu.push_back(CpuSeconds(c0));
      if (!have_first) {
        first = std::move(r);
        have_first = true;
        continue;
      }
      bool same = r.best == first.best && r.cells.size() == first.cells.size();
      for (std::size_t c = 0; same && c < r.cells.size(); ++c) {
        same = r.cells[c].mean_accuracy == first.cells[c].mean_accuracy &&
               r.cells[c].std_accuracy == first.cells[c].std_accuracy;
      }
      identical = identical && same;
    }
    timing[std::to_string(t)] = {{"wall_s", wall},
                                 {"cpu_s", cpu},
                                 {"median_s", MedianOf(wall)},
                                 {"min_s", *std::min_element(wall.begin(), wall.end())},
                                 {"median_cpu_s", MedianOf(cpu)}};
  }
  json cells = json::array();
  for (const auto& c : first.cells) {
    cells.push_back({{"C", c.C}, {"gamma", c.gamma}, {"mean", c.mean_accuracy}, {"std", c.std_accuracy}});
  }
  const json out = {{"rows", train.rows},
                    {"dim", train.dim},
                    {"classes", classes},
                    {"repeats_of_folds", assignments.size()},
                    {"splits", splits},
                    {"settings", grid.C.size() * grid.gamma.size()},
                    {"fits", grid.C.size() * grid.gamma.size() * splits},
                    {"repeats", repeats},
                    {"cells", cells},
                    {"best", first.best},
                    {"identical_across_runs", identical},
                    {"timing", timing},
                    {"call", "eval::SvmGridSearch(X, rows, dim, y, classes, grid, assignments, {}, threads)"}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ---------------------------------------------------------------- predict
double ClockOverheadNs() {
  std::vector<double> ns(20000);
  for (double& v : ns) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    v = NsBetween(a, b);
  }
  return MedianOf(ns);
}

/// Per-call latency of call(row) over `calls` calls cycling through the rows, plus a clock-free loop.
template <class F>
json Latency(const Labelled& rows, std::size_t calls, F&& call) {
  for (std::size_t i = 0; i < std::min<std::size_t>(200, calls); ++i) call(rows.Row(i % rows.rows));
  std::vector<double> ns(calls);
  for (std::size_t i = 0; i < calls; ++i) {
    const auto x = rows.Row(i % rows.rows);
    const auto a = Clock::now();
    call(x);
    ns[i] = NsBetween(a, Clock::now());
  }
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < calls; ++i) call(rows.Row(i % rows.rows));
  const double loop_ns = NsBetween(t0, Clock::now()) / static_cast<double>(calls);
  std::vector<double> sorted = ns;
  std::sort(sorted.begin(), sorted.end());
  const auto p99 = sorted[static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(calls))) - 1];
  return {{"median_us", MedianOf(ns) * 1e-3},
          {"p99_us", p99 * 1e-3},
          {"min_us", sorted.front() * 1e-3},
          {"loop_mean_us", loop_ns * 1e-3},
          {"calls", calls}};
}

int Predict(const Options& o) {
  const Labelled train = ReadLabelled(o.Required("train"));
  const Labelled test = ReadLabelled(o.Required("test"));
  if (test.dim != train.dim || test.rows == 0)
    throw std::runtime_error("the test part must have the training part's columns");
  mt::SvmParams p;
  if (o.Text("C").empty() || o.Text("gamma").empty()) throw std::invalid_argument("predict needs --C and --gamma");
  p.C = o.Real("C", 0.0);
  p.gamma = o.Real("gamma", 0.0);
  p.probability = true;
  p.seed = o.Count("seed", 1);
  const std::size_t calls = std::max<std::size_t>(1, o.Count("calls", 20000));
  const std::size_t fit_repeats = std::max<std::size_t>(1, o.Count("fit-repeats", 5));
  const std::size_t classes = std::max(NumClasses(train.y), NumClasses(test.y));

  std::vector<double> fit_s;
  mt::SvmModel model;
  for (std::size_t rep = 0; rep < fit_repeats; ++rep) {
    const auto t0 = Clock::now();
    auto m = mt::TrainSvm(train.x, train.rows, train.dim, train.y, classes, p);
    fit_s.push_back(SecondsSince(t0));
    if (rep == 0) model = std::move(m);
  }
  const mt::SvmPredictor predictor(model);
  std::vector<double> proba(classes);
  {
    auto out = OpenOut(o.Required("out"));
    out << "vote,proba_label";
    for (std::size_t c = 0; c < classes; ++c) out << ",p" << c;
    out << '\n';
    for (std::size_t r = 0; r < test.rows; ++r) {
      const std::int32_t vote = predictor.Vote(test.Row(r));
      const std::int32_t label = predictor.PredictProba(test.Row(r), proba);
      out << vote << ',' << label;
      for (const double v : proba) out << ',' << Num(v);
      out << '\n';
    }
  }
  const double overhead = ClockOverheadNs();
  const json proba_latency = Latency(test, calls, [&](std::span<const double> x) {
    const std::int32_t l = predictor.PredictProba(x, proba);
    Sink(l);
    Sink(proba);
  });
  const json vote_latency = Latency(test, calls, [&](std::span<const double> x) {
    const std::int32_t l = predictor.Vote(x);
    Sink(l);
  });
  const json out = {{"train_rows", train.rows},
                    {"test_rows", test.rows},
                    {"dim", train.dim},
                    {"classes", classes},
                    {"C", p.C},
                    {"gamma", p.gamma},
                    {"seed", p.seed},
                    {"support_vectors", model.NumSupportVectors()},
                    {"n_sv", model.n_sv},
                    {"rho", model.rho},
                    {"prob_a", model.prob_a},
                    {"prob_b", model.prob_b},
                    {"fit_s", fit_s},
                    {"median_fit_s", MedianOf(fit_s)},
                    {"clock_overhead_ns", overhead},
                    {"predict_proba", proba_latency},
                    {"vote", vote_latency},
                    {"calls_made",
                     {{"predict_proba", "SvmPredictor::PredictProba(raw row, out) (standardises inside)"},
                      {"vote", "SvmPredictor::Vote(raw row) (standardises inside)"}}}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ---------------------------------------------------------------- gmm
std::vector<std::int32_t> Labels(const mt::GaussianMixtureModel& m, std::span<const double> z, std::size_t rows,
                                 std::size_t dim) {
  std::vector<std::int32_t> out(rows);
  for (std::size_t r = 0; r < rows; ++r) out[r] = m.Predict(z.subspan(r * dim, dim));
  return out;
}

int Gmm(const Options& o) {
  const auto t = underfoot::io::ReadNumericCsv(o.Required("data"));
  if (t.columns.size() < 4 || t.columns[0] != "record")
    throw std::runtime_error("gmm data: expected record,texture,weight,z0,...");
  const std::size_t rows = t.rows, dim = t.columns.size() - 3;
  std::vector<double> z;
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t j = 0; j < dim; ++j) z.push_back(t.At(r, 3 + j));
  }
  mt::GaussianMixtureParams base;
  base.n_components = 2;
  base.seed = o.Count("seed", 1);
  base.tol = o.Real("tol", 1e-3);
  base.max_iter = static_cast<int>(o.Count("max-iter", 100));
  base.reg_covar = o.Real("reg-covar", 1e-6);
  const int n_init = static_cast<int>(std::max<std::size_t>(1, o.Count("n-init", 10)));
  const std::size_t repeats = std::max<std::size_t>(1, o.Count("repeats", 200));
  const std::size_t repeats_ninit = std::max<std::size_t>(1, o.Count("repeats-ninit", 50));

  json cases = json::object();
  std::vector<std::pair<std::string, std::vector<std::int32_t>>> label_columns;
  for (const auto cov : {mt::CovarianceType::kFull, mt::CovarianceType::kDiagonal}) {
    const std::string name = cov == mt::CovarianceType::kFull ? "full" : "diag";
    mt::GaussianMixtureParams p = base;
    p.covariance = cov;
    p.n_init = 1;
    // (a) The explicit start: the seeds, and the start they give (max_iter = 0 returns it).
    // The fit's first start seeds k-means++ with the first output of SplitMix64(params.seed).
    const auto seeds =
        mt::KMeansPlusPlusSeeds(z, rows, dim, p.n_components, underfoot::core::SplitMix64(p.seed).Next());
    mt::GaussianMixtureParams p0 = p;
    p0.max_iter = 0;
    const mt::GaussianMixtureModel start = mt::FitGaussianMixture(z, rows, dim, p0);
    const mt::GaussianMixtureInit init{start.weights, start.means, start.covariances};
    std::vector<double> wall;
    mt::GaussianMixtureModel fitted;
    for (std::size_t rep = 0; rep < repeats; ++rep) {
      const auto t0 = Clock::now();
      auto m = mt::FitGaussianMixture(z, rows, dim, p, &init);
      wall.push_back(SecondsSince(t0));
      if (rep == 0) fitted = std::move(m);
    }
    const auto labels = Labels(fitted, z, rows, dim);
    label_columns.emplace_back(name + "_explicit", labels);
    // (b) Our own seeded k-means++ starts, n_init of them.
    mt::GaussianMixtureParams pn = p;
    pn.n_init = n_init;
    std::vector<double> wall_n;
    mt::GaussianMixtureModel own;
    for (std::size_t rep = 0; rep < repeats_ninit; ++rep) {
      const auto t0 = Clock::now();
      auto m = mt::FitGaussianMixture(z, rows, dim, pn);
      wall_n.push_back(SecondsSince(t0));
      if (rep == 0) own = std::move(m);
    }
    label_columns.emplace_back(name + "_own", Labels(own, z, rows, dim));
    cases[name] = {{"explicit_start",
                    {{"seeds", seeds},
                     {"seed", p.seed},
                     {"start",
                      {{"weights", start.weights},
                       {"means", start.means},
                       {"covariances", start.covariances},
                       {"mean_log_likelihood", start.lower_bound}}},
                     {"lower_bound", fitted.lower_bound},
                     {"n_iter", fitted.n_iter},
                     {"converged", fitted.converged},
                     {"score", fitted.Score(z, rows)},
                     {"weights", fitted.weights},
                     {"means", fitted.means},
                     {"fit_s", wall},
                     {"median_fit_s", MedianOf(wall)},
                     {"min_fit_s", *std::min_element(wall.begin(), wall.end())},
                     {"repeats", repeats},
                     {"call", "FitGaussianMixture(z, rows, dim, params, &init)"}}},
                   {"own_init",
                    {{"n_init", n_init},
                     {"lower_bound", own.lower_bound},
                     {"n_iter", own.n_iter},
                     {"converged", own.converged},
                     {"score", own.Score(z, rows)},
                     {"weights", own.weights},
                     {"fit_s", wall_n},
                     {"median_fit_s", MedianOf(wall_n)},
                     {"min_fit_s", *std::min_element(wall_n.begin(), wall_n.end())},
                     {"repeats", repeats_ninit},
                     {"call", "FitGaussianMixture(z, rows, dim, params{n_init}) (seeds params.seed + s)"}}}};
  }
  {
    auto out = OpenOut(o.Required("out"));
    for (std::size_t c = 0; c < label_columns.size(); ++c) out << (c ? "," : "") << label_columns[c].first;
    out << '\n';
    for (std::size_t r = 0; r < rows; ++r) {
      for (std::size_t c = 0; c < label_columns.size(); ++c) out << (c ? "," : "") << label_columns[c].second[r];
      out << '\n';
    }
  }
  const json out = {{"rows", rows},
                    {"dim", dim},
                    {"n_components", base.n_components},
                    {"tol", base.tol},
                    {"max_iter", base.max_iter},
                    {"reg_covar", base.reg_covar},
                    {"cases", cases}};
  std::printf("%s\n", out.dump().c_str());
  return 0;
}

// ---------------------------------------------------------------- descriptors
int Descriptors(const Options& o) {
  const fs::path raw_path = o.Required("raw");
  const std::size_t records = o.Count("records", 0);
  const std::size_t samples = o.Count("samples", 250);
  const std::size_t repeats = std::max<std::size_t>(1, o.Count("repeats", 200));
  const ft::SkinLayout layout{kArms, static_cast<std::size_t>(sm::kSkinCellsPerArm)};
  const std::size_t per_record = layout.Channels() * samples;
  if (records == 0 || samples < 3) throw std::invalid_argument("descriptors needs --records >= 1 and --samples >= 3");
  std::vector<double> raw(records * per_record);
  {
    std::ifstream in(raw_path, std::ios::binary);
    if (!in) throw std::runtime_error(raw_path.string() + ": cannot open");
    in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size() * sizeof(double)));
    if (in.gcount() != static_cast<std::streamsize>(raw.size() * sizeof(double)) || in.peek() != EOF) {
      throw std::runtime_error(raw_path.string() + ": does not hold records x channels x samples doubles");
    }
  }
  const std::size_t len = ft::SkinDescriptorLength(layout.arms);
  std::vector<double> out(records * len);
  const auto compute = [&](std::size_t r) {
    auto ok = ft::ComputeSkinDescriptors<double>(std::span<const double>(raw).subspan(r * per_record, per_record),
                                                 samples, layout, std::span<double>(out).subspan(r * len, len));
    if (!ok) throw std::runtime_error("record " + std::to_string(r) + ": " + ok.error().message);
  };
  for (std::size_t r = 0; r < records; ++r) compute(r);  // warm-up
  std::vector<double> best(records, 1e300), pass_ns;
  for (std::size_t rep = 0; rep < repeats; ++rep) {
    double total = 0.0;
    for (std::size_t r = 0; r < records; ++r) {
      const auto a = Clock::now();
      compute(r);
      Sink(out);
      const double ns = NsBetween(a, Clock::now());
      best[r] = std::min(best[r], ns);
      total += ns;
    }
    pass_ns.push_back(total / static_cast<double>(records));
  }
  {
    auto f = OpenOut(o.Required("out"));
    for (std::size_t j = 0; j < len; ++j) f << (j ? "," : "") << 'v' << j;
    f << '\n';
    for (std::size_t r = 0; r < records; ++r) {
      for (std::size_t j = 0; j < len; ++j) f << (j ? "," : "") << Num(out[r * len + j]);
      f << '\n';
    }
  }
  const double best_us = std::accumulate(best.begin(), best.end(), 0.0) / static_cast<double>(records) * 1e-3;
  const json j = {{"records", records},
                  {"samples", samples},
                  {"channels", layout.Channels()},
                  {"repeats", repeats},
                  {"best_us_per_record", best_us},
                  {"best_pass_us_per_record", *std::min_element(pass_ns.begin(), pass_ns.end()) * 1e-3},
                  {"median_us_per_record", MedianOf(pass_ns) * 1e-3},
                  {"ns_per_sample", best_us * 1e3 / static_cast<double>(per_record)},
                  {"call", "features::ComputeSkinDescriptors<double>(channel-major block, samples, {2, 7}, out)"}};
  std::printf("%s\n", j.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s data|grid|predict|gmm|descriptors --flag value ... (see the file's header)\n",
                 argv[0]);
    return 2;
  }
  try {
    const std::string_view cmd = argv[1];
    const Options o(argc, argv);
    if (cmd == "data") return Data(o);
    if (cmd == "grid") return Grid(o);
    if (cmd == "predict") return Predict(o);
    if (cmd == "gmm") return Gmm(o);
    if (cmd == "descriptors") return Descriptors(o);
    std::fprintf(stderr, "unknown command %s\n", argv[1]);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
}
