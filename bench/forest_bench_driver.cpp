// Times train::TrainRandomForest and forest prediction on a data set written by a bench script
// (bench/forest_vs_sklearn.py, bench/compare_impact_pad.py), on the same split as the script's
// scikit-learn run, and prints one JSON object (fit and predict seconds per fold, accuracy, and
// optionally single-sample predict latency).
//
//   underfoot_forest_bench_driver DATA.bin [--folds 5 | --train-rows N] [--trees 100] [--threads 2]
//       [--max-bins 256] [--max-depth 0] [--min-samples-leaf 1] [--seed 1] [--repeats 1] [--latency-calls 0]
//
// DATA.bin: "UFDS" magic, then uint64 rows, dim, num_classes (little endian), then rows x dim
// float64 row-major features and rows int32 labels (written by bench/ufds.py).
//
// Split: fold f tests rows [f n / F, (f + 1) n / F) and trains on the others (sklearn KFold
// without shuffling); --folds 1 trains on the first 80% and tests on the rest; --train-rows N
// (N > 0, overrides --folds) trains on rows [0, N) and tests on [N, n): the script orders the rows
// of its own split that way.
//
// --repeats R fits every fold R times with seeds seed, seed + 1, ..., seed + R - 1. Per fold,
// fit_s and predict_s are the medians over the repeats, accuracy their mean, nodes those of the
// first; "repeats" lists each fit (with a hash of the forest, so the script can check that the
// forest does not depend on the thread count, and the process CPU time of the fit: fit_cpu_s /
// fit_s well under the thread count means the threads did not all get a core). The top-level fit_s / predict_s are the
// sums over the folds, accuracy is over every tested row of every repeat.
//
// --latency-calls C > 0: on the first repeat's forest of the last fold, C calls of the heap-free
// ForestPredictProba, one test row each (cycling through that fold's test rows), each timed on
// its own with steady_clock (median, p99, mean, min; the clock's own cost is given as
// clock_overhead_ns and included in the per-call figures), and once as a plain loop of C calls
// (loop_mean_us, no clock inside); for the double model (ForestView) and its float32 copy
// (ForestViewF32 over NodesF32(), queries rounded to float), and for the same forest in the fast
// layout (FastForestPredictProba, models/fast_forest.hpp, double queries; its labels must equal the
// double model's, "agrees_with_double").
//
// --max-depth D (0 = unlimited) and --min-samples-leaf L set the trees' size (RandomForestParams).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace {

using namespace underfoot::models;
using Clock = std::chrono::steady_clock;

struct Data {
  std::uint64_t rows = 0, dim = 0, num_classes = 0;
  std::vector<double> x;
  std::vector<std::int32_t> y;
};

Data Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  char magic[4];
  in.read(magic, 4);
  if (std::memcmp(magic, "UFDS", 4) != 0) throw std::runtime_error(path + ": not a UFDS file");
  Data d;
  in.read(reinterpret_cast<char*>(&d.rows), 8);
  in.read(reinterpret_cast<char*>(&d.dim), 8);
  in.read(reinterpret_cast<char*>(&d.num_classes), 8);
  d.x.resize(d.rows * d.dim);
  d.y.resize(d.rows);
  in.read(reinterpret_cast<char*>(d.x.data()), static_cast<std::streamsize>(d.x.size() * sizeof(double)));
  in.read(reinterpret_cast<char*>(d.y.data()), static_cast<std::streamsize>(d.y.size() * sizeof(std::int32_t)));
  if (!in) throw std::runtime_error(path + ": truncated");
  return d;
}

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

double Nanoseconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::nano>(b - a).count();
}

/// Keeps v (and everything written to memory before) from being optimised away or moved past
/// the next clock read.
template <class T>
void KeepAlive(const T& v) {
  asm volatile("" : : "g"(&v) : "memory");
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

/// FNV-1a over the node fields and tree roots: equal forests, equal hashes.
std::string ForestHash(const train::RandomForestModel& m) {
  std::uint64_t h = 1469598103934665603ULL;
  const auto mix = [&h](const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ULL;
  };
  for (const ForestNode& n : m.nodes) {
    mix(&n.threshold, sizeof n.threshold);
    mix(&n.feature, sizeof n.feature);
    mix(&n.left, sizeof n.left);
    mix(&n.right, sizeof n.right);
    mix(&n.value, sizeof n.value);
  }
  mix(m.tree_roots.data(), m.tree_roots.size() * sizeof(std::uint32_t));
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

double ClockOverheadNs() {
  std::vector<double> ns(10000);
  for (double& v : ns) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    v = Nanoseconds(a, b);
  }
  return Median(std::move(ns));
}

/// Single-sample latency of ForestPredictProba over `queries` (rows x dim, row-major), and the
/// labels it predicts for each query row.
template <class View, class T>
nlohmann::json Latency(const View& view, const std::vector<T>& queries, std::size_t calls,
                       std::vector<std::int32_t>& labels) {
  const std::size_t dim = view.dim;
  const std::size_t q = queries.size() / dim;
  std::vector<double> proba(view.num_classes);
  const auto row = [&](std::size_t i) { return std::span<const T>(queries.data() + (i % q) * dim, dim); };
  labels.resize(q);
  const auto predict = [&](std::span<const T> x) {
    if constexpr (std::is_same_v<View, FastForestView>)
      return FastForestPredictProba(view, x, proba);
    else
      return ForestPredictProba(view, x, proba);
  };
  for (std::size_t i = 0; i < q; ++i) labels[i] = predict(row(i));  // warm-up
  std::vector<double> ns(calls);
  for (std::size_t i = 0; i < calls; ++i) {
    const auto t0 = Clock::now();
    const std::int32_t label = predict(row(i));
    KeepAlive(label);
    const auto t1 = Clock::now();
    ns[i] = Nanoseconds(t0, t1);
  }
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < calls; ++i) {
    const std::int32_t label = predict(row(i));
    KeepAlive(label);
  }
  const double loop_ns = Nanoseconds(t0, Clock::now());
  const double mean_ns = std::accumulate(ns.begin(), ns.end(), 0.0) / static_cast<double>(calls);
  std::sort(ns.begin(), ns.end());
  const std::size_t p99 = (calls * 99 + 99) / 100 - 1;  // ceil(0.99 calls) - 1
  return {{"median_us", Median(ns) * 1e-3},
          {"p99_us", ns[p99] * 1e-3},
          {"mean_us", mean_ns * 1e-3},
          {"min_us", ns.front() * 1e-3},
          {"loop_mean_us", loop_ns / static_cast<double>(calls) * 1e-3}};
}

nlohmann::json LatencyReport(const train::RandomForestModel& model, const Data& d, std::size_t lo, std::size_t hi,
                             std::size_t calls) {
  const std::vector<double> q64(d.x.begin() + static_cast<std::ptrdiff_t>(lo * d.dim),
                                d.x.begin() + static_cast<std::ptrdiff_t>(hi * d.dim));
  const std::vector<float> q32(q64.begin(), q64.end());
  const std::vector<ForestNodeF32> nodes32 = model.NodesF32();
  const ForestViewF32 view32{nodes32, model.tree_roots, model.dim, model.num_classes};
  std::vector<std::int32_t> labels64, labels32;
  nlohmann::json out = {{"calls", calls}, {"query_rows", hi - lo}, {"clock_overhead_ns", ClockOverheadNs()}};
  out["double"] = Latency(model.View(), q64, calls, labels64);
  out["float32"] = Latency(view32, q32, calls, labels32);
  std::size_t agree = 0, correct32 = 0;
  for (std::size_t i = 0; i < labels64.size(); ++i) {
    agree += labels32[i] == labels64[i] ? 1 : 0;
    correct32 += labels32[i] == d.y[lo + i] ? 1 : 0;
  }
  const auto nq = static_cast<double>(hi - lo);
  out["float32"]["agrees_with_double"] = static_cast<double>(agree) / nq;
  out["float32"]["accuracy"] = static_cast<double>(correct32) / nq;
  const train::FastForestStorage fast = train::BuildFastForest(model.View());
  std::vector<std::int32_t> labels_fast;
  out["fast_forest"] = Latency(fast.View(), q64, calls, labels_fast);
  out["fast_forest"]["agrees_with_double"] = labels_fast == labels64;
  out["fast_forest"]["bytes"] = fast.Bytes();
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: %s DATA.bin [--folds F | --train-rows N] [--trees N] [--threads T] [--max-bins B] [--seed S] "
                 "[--max-depth D] [--min-samples-leaf L] [--repeats R] [--latency-calls C]\n",
                 argv[0]);
    return 2;
  }
  std::size_t folds = 5, train_rows = 0, repeats = 1, latency_calls = 0;
  train::RandomForestParams params;
  for (int i = 2; i < argc; i += 2) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) {
      std::fprintf(stderr, "%s needs a value\n", flag.c_str());
      return 2;
    }
    const auto v = static_cast<std::size_t>(std::stoull(argv[i + 1]));
    if (flag == "--folds")
      folds = v;
    else if (flag == "--train-rows")
      train_rows = v;
    else if (flag == "--repeats")
      repeats = v;
    else if (flag == "--latency-calls")
      latency_calls = v;
    else if (flag == "--trees")
      params.num_trees = v;
    else if (flag == "--threads")
      params.threads = v;
    else if (flag == "--max-bins")
      params.max_bins = v;
    else if (flag == "--max-depth")
      params.max_depth = v;
    else if (flag == "--min-samples-leaf")
      params.min_samples_leaf = v;
    else if (flag == "--seed")
      params.seed = v;
    else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  const Data d = Read(argv[1]);
  const std::size_t n = d.rows;
  if (folds == 0 || repeats == 0 || train_rows >= n) {
    std::fprintf(stderr, "need --folds >= 1, --repeats >= 1 and --train-rows < rows (%zu)\n", n);
    return 2;
  }
  // Test ranges [lo, hi); a fold trains on every other row.
  std::vector<std::pair<std::size_t, std::size_t>> tests;
  if (train_rows > 0)
    tests.emplace_back(train_rows, n);
  else if (folds == 1)
    tests.emplace_back(n * 8 / 10, n);
  else
    for (std::size_t f = 0; f < folds; ++f) tests.emplace_back(f * n / folds, (f + 1) * n / folds);

  nlohmann::json out = {{"rows", d.rows},
                        {"dim", d.dim},
                        {"num_classes", d.num_classes},
                        {"folds", tests.size()},
                        {"train_rows", train_rows},
                        {"trees", params.num_trees},
                        {"threads", params.threads},
                        {"max_bins", params.max_bins},
                        {"max_depth", params.max_depth},
                        {"min_samples_leaf", params.min_samples_leaf},
                        {"seed", params.seed},
                        {"repeats", repeats},
                        {"compiler", __VERSION__}};
  nlohmann::json per_fold = nlohmann::json::array();
  double fit_total = 0, predict_total = 0;
  std::size_t correct_total = 0, tested_total = 0;
  const std::uint64_t seed0 = params.seed;
  std::vector<double> proba(d.num_classes);
  for (std::size_t f = 0; f < tests.size(); ++f) {
    const auto [lo, hi] = tests[f];
    std::vector<double> tx;
    std::vector<std::int32_t> ty;
    tx.reserve((n - (hi - lo)) * d.dim);
    for (std::size_t r = 0; r < n; ++r) {
      if (r >= lo && r < hi) continue;
      tx.insert(tx.end(), d.x.begin() + static_cast<std::ptrdiff_t>(r * d.dim),
                d.x.begin() + static_cast<std::ptrdiff_t>((r + 1) * d.dim));
      ty.push_back(d.y[r]);
    }
    nlohmann::json fits = nlohmann::json::array();
    std::vector<double> fit_s, predict_s;
    double accuracy_sum = 0;
    train::RandomForestModel first;
    for (std::size_t rep = 0; rep < repeats; ++rep) {
      params.seed = seed0 + rep;
      auto t0 = Clock::now();
      const std::clock_t cpu0 = std::clock();  // process CPU time, all threads
      auto model = train::TrainRandomForest(tx, ty.size(), d.dim, ty, d.num_classes, params);
      fit_s.push_back(Seconds(t0));
      const double fit_cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
      t0 = Clock::now();
      std::size_t correct = 0;
      const ForestView view = model.View();
      for (std::size_t r = lo; r < hi; ++r) {
        const std::span<const double> x(d.x.data() + r * d.dim, d.dim);
        correct += ForestPredictProba(view, x, proba) == d.y[r] ? 1 : 0;
      }
      predict_s.push_back(Seconds(t0));
      const double accuracy = static_cast<double>(correct) / static_cast<double>(hi - lo);
      accuracy_sum += accuracy;
      correct_total += correct;
      tested_total += hi - lo;
      fits.push_back({{"seed", params.seed},
                      {"fit_s", fit_s.back()},
                      {"fit_cpu_s", fit_cpu_s},
                      {"predict_s", predict_s.back()},
                      {"accuracy", accuracy},
                      {"nodes", model.nodes.size()},
                      {"forest_hash", ForestHash(model)}});
      if (rep == 0) first = std::move(model);
    }
    const double fit_med = Median(fit_s), predict_med = Median(predict_s);
    fit_total += fit_med;
    predict_total += predict_med;
    per_fold.push_back({{"fit_s", fit_med},
                        {"predict_s", predict_med},
                        {"accuracy", accuracy_sum / static_cast<double>(repeats)},
                        {"nodes", first.nodes.size()},
                        {"repeats", fits}});
    if (latency_calls > 0 && f + 1 == tests.size()) out["latency"] = LatencyReport(first, d, lo, hi, latency_calls);
  }
  out["per_fold"] = per_fold;
  out["fit_s"] = fit_total;
  out["predict_s"] = predict_total;
  out["total_s"] = fit_total + predict_total;
  out["accuracy"] = static_cast<double>(correct_total) / static_cast<double>(tested_total);
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
