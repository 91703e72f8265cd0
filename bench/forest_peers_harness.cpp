// forest_peers_harness: one binary, one timing loop, the same forest in every layout (issue 26).
// Built by bench/compare_forest_peers.py with the C that emlearn generates for that forest (linked in
// from its own translation units, never part of the repository), and run on the test rows:
//
//   forest_peers_harness FOREST.ufrf TEST.ufds CALLS
//   forest_peers_harness FOREST.ufrf TEST.ufds --only VARIANT   (one prediction of every test row by
//       that variant, or by none: for callgrind's instruction counts, the difference per row)
//
// FOREST.ufrf: bench/sklearn_forest.py; TEST.ufds: bench/ufds.py (the test rows; integer-valued
// features, as emlearn's int16 path needs). Prints one JSON object: per variant the labels it gives on
// every test row and single-row latency over CALLS calls (rows in order, cycling), each call timed on
// its own with steady_clock: median, p99, mean and min, the clock's own cost (clock_overhead_ns, part
// of every per-call figure), the median less that cost (median_net_us) and the mean of a plain loop
// without a clock inside (loop_mean_us). Underfoot's variants also print their probabilities.
//
// Variants: underfoot_forest (ForestPredictProba, double), underfoot_fast_forest (FastForest,
// models/fast_forest.hpp), underfoot_compact_forest_wide (the firmware's layout,
// CompactForestPredictProbaWide), and, when compiled with -DUNDERFOOT_WITH_EMLEARN,
// emlearn_inline_float, emlearn_inline_int16 and emlearn_loadable_int16.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "underfoot/models/compact_forest.hpp"
#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"
#include "underfoot/models/train/forest_code.hpp"

#ifdef UNDERFOOT_FOREST_CODE  // the header ForestCode wrote for this forest (--write-code), namespace uf_code
#include UNDERFOOT_FOREST_CODE
#endif

#ifdef UNDERFOOT_WITH_EMLEARN
extern "C" {
std::int32_t eml_inline_float_predict(const float* features, std::int32_t n);
std::int32_t eml_inline_int16_predict(const std::int16_t* features, std::int32_t n);
std::int32_t eml_loadable_predict(const std::int16_t* features, std::int32_t n);
}
#endif

namespace {

using namespace underfoot::models;
using Clock = std::chrono::steady_clock;

template <class T>
void ReadInto(std::ifstream& in, T* p, std::size_t n, const std::string& path) {
  in.read(reinterpret_cast<char*>(p), static_cast<std::streamsize>(n * sizeof(T)));
  if (!in) throw std::runtime_error(path + ": truncated");
}

struct Forest {
  std::uint64_t dim = 0, num_classes = 0;
  std::vector<ForestNode> nodes;
  std::vector<std::uint32_t> roots;
};

Forest ReadForest(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4];
  in.read(magic, 4);
  if (!in || std::memcmp(magic, "UFRF", 4) != 0) throw std::runtime_error(path + ": not a UFRF file");
  Forest f;
  std::uint64_t trees = 0, nodes = 0;
  ReadInto(in, &f.dim, 1, path);
  ReadInto(in, &f.num_classes, 1, path);
  ReadInto(in, &trees, 1, path);
  ReadInto(in, &nodes, 1, path);
  f.roots.resize(trees);
  ReadInto(in, f.roots.data(), trees, path);
  f.nodes.resize(nodes);
  for (ForestNode& n : f.nodes) {
    ReadInto(in, &n.threshold, 1, path);
    ReadInto(in, &n.feature, 1, path);
    ReadInto(in, &n.left, 1, path);
    ReadInto(in, &n.right, 1, path);
    ReadInto(in, &n.value, 1, path);
  }
  return f;
}

struct Rows {
  std::uint64_t rows = 0, dim = 0;
  std::vector<double> x;
};

Rows ReadRows(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[4];
  in.read(magic, 4);
  if (!in || std::memcmp(magic, "UFDS", 4) != 0) throw std::runtime_error(path + ": not a UFDS file");
  Rows r;
  std::uint64_t classes = 0;
  ReadInto(in, &r.rows, 1, path);
  ReadInto(in, &r.dim, 1, path);
  ReadInto(in, &classes, 1, path);
  r.x.resize(r.rows * r.dim);
  ReadInto(in, r.x.data(), r.x.size(), path);
  return r;
}

template <class T>
void KeepAlive(const T& v) {
  asm volatile("" : : "g"(&v) : "memory");
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 == 1 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

double Ns(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::nano>(b - a).count(); }

double ClockOverheadNs() {
  std::vector<double> ns(20000);
  for (double& v : ns) {
    const auto a = Clock::now();
    const auto b = Clock::now();
    v = Ns(a, b);
  }
  return Median(std::move(ns));
}

/// predict(i) runs one single-row prediction of test row i and returns its label.
template <class Predict>
nlohmann::json Time(std::size_t rows, std::size_t calls, double overhead_ns, Predict&& predict) {
  std::vector<std::int32_t> labels(rows);
  for (std::size_t i = 0; i < rows; ++i) labels[i] = predict(i);  // warm-up, and the labels
  std::vector<double> ns(calls);
  for (std::size_t i = 0; i < calls; ++i) {
    const auto t0 = Clock::now();
    const std::int32_t label = predict(i % rows);
    KeepAlive(label);
    const auto t1 = Clock::now();
    ns[i] = Ns(t0, t1);
  }
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < calls; ++i) {
    const std::int32_t label = predict(i % rows);
    KeepAlive(label);
  }
  const double loop_ns = Ns(t0, Clock::now());
  const double mean = std::accumulate(ns.begin(), ns.end(), 0.0) / static_cast<double>(calls);
  std::sort(ns.begin(), ns.end());
  const std::size_t p99 = (calls * 99 + 99) / 100 - 1;
  const double median = Median(ns);
  return {{"median_us", median * 1e-3},
          {"median_net_us", std::max(median - overhead_ns, 0.0) * 1e-3},
          {"p99_us", ns[p99] * 1e-3},
          {"mean_us", mean * 1e-3},
          {"min_us", ns.front() * 1e-3},
          {"loop_mean_us", loop_ns / static_cast<double>(calls) * 1e-3},
          {"labels", labels}};
}

}  // namespace

int main(int argc, char** argv) {
  const bool only = argc == 5 && std::string(argv[3]) == "--only";
  if (argc == 4 && std::string(argv[2]) == "--write-code") {  // FOREST.ufrf --write-code OUT.hpp
    try {
      const Forest f = ReadForest(argv[1]);
      const auto view = ValidateForest(ForestView{f.nodes, f.roots, f.dim, f.num_classes});
      if (!view) throw std::runtime_error(view.error().message);
      std::ofstream(argv[3]) << train::ForestCode(*view, "uf_code");
      return 0;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "forest_peers_harness: %s\n", e.what());
      return 2;
    }
  }
  if (argc != 4 && !only) {
    std::fprintf(stderr, "usage: %s FOREST.ufrf TEST.ufds CALLS | --only VARIANT\n", argv[0]);
    return 2;
  }
  try {
    const Forest f = ReadForest(argv[1]);
    const Rows r = ReadRows(argv[2]);
    const std::size_t calls = only ? 1 : std::stoull(argv[3]);
    if (r.dim != f.dim || r.rows == 0 || calls == 0) throw std::runtime_error("test rows do not fit the forest");
    const std::size_t dim = f.dim, rows = r.rows, nc = f.num_classes;
    const auto view = ValidateForest(ForestView{f.nodes, f.roots, dim, nc});
    if (!view) throw std::runtime_error(view.error().message);

    std::vector<float> xf(r.x.begin(), r.x.end());
    std::vector<std::int16_t> xi(r.x.size());
    for (std::size_t i = 0; i < r.x.size(); ++i)
      xi[i] = static_cast<std::int16_t>(std::clamp(r.x[i], -32768.0, 32767.0));

    if (only) {
      const std::string name = argv[4];
      std::vector<double> p(f.num_classes);
      const train::FastForestStorage fs = train::BuildFastForest(*view);
      const FastForestView fv = fs.View();
      std::int64_t sum = 0;
      for (std::size_t i = 0; i < rows; ++i) {
        const std::span<const double> x(r.x.data() + i * dim, dim);
        if (name == "underfoot_forest") sum += ForestPredictProba(*view, x, p);
        if (name == "underfoot_fast_forest") sum += FastForestPredictProba(fv, x, p);
#ifdef UNDERFOOT_FOREST_CODE
        if (name == "underfoot_code") sum += uf_code::Predict(xf.data() + i * dim);
        if (name == "underfoot_code_proba") sum += uf_code::PredictProba(xf.data() + i * dim, p.data());
#endif
#ifdef UNDERFOOT_WITH_EMLEARN
        const auto d32 = static_cast<std::int32_t>(dim);
        if (name == "emlearn_inline_float") sum += eml_inline_float_predict(xf.data() + i * dim, d32);
        if (name == "emlearn_inline_int16") sum += eml_inline_int16_predict(xi.data() + i * dim, d32);
        if (name == "emlearn_loadable_int16") sum += eml_loadable_predict(xi.data() + i * dim, d32);
#endif
      }
      KeepAlive(sum);
      return 0;
    }
    const double overhead = ClockOverheadNs();
    nlohmann::json out = {{"rows", rows},
                          {"dim", dim},
                          {"num_classes", nc},
                          {"trees", f.roots.size()},
                          {"nodes", f.nodes.size()},
                          {"calls", calls},
                          {"clock_overhead_ns", overhead},
                          {"compiler", __VERSION__}};
    std::vector<double> proba(nc);
    const auto row = [&](std::size_t i) { return std::span<const double>(r.x.data() + i * dim, dim); };

    out["variants"]["underfoot_forest"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return ForestPredictProba(*view, row(i), proba); });
    {
      std::vector<double> all(rows * nc);
      for (std::size_t i = 0; i < rows; ++i)
        ForestPredictProba(*view, row(i), std::span<double>(all.data() + i * nc, nc));
      out["variants"]["underfoot_forest"]["proba"] = all;
    }

    const train::FastForestStorage fast = train::BuildFastForest(*view);
    const auto fast_view = ValidateFastForest(fast.View());
    if (!fast_view) throw std::runtime_error(fast_view.error().message);
    out["variants"]["underfoot_fast_forest"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return FastForestPredictProba(*fast_view, row(i), proba); });
    {
      std::vector<double> all(rows * nc);
      FastForestPredictProbaBatch(*fast_view, r.x, rows, all);
      out["variants"]["underfoot_fast_forest"]["proba"] = all;
      out["variants"]["underfoot_fast_forest"]["bytes"] = fast.Bytes();
    }

#ifdef UNDERFOOT_FOREST_CODE
    if (uf_code::kDim != dim || uf_code::kClasses != nc)
      throw std::runtime_error("the forest code is another forest's");
    const auto rowf = [&](std::size_t i) { return xf.data() + i * dim; };
    // Float queries, as emlearn's: the label only (as emlearn returns), and the label with probabilities.
    out["variants"]["underfoot_code"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return uf_code::Predict(rowf(i)); });
    out["variants"]["underfoot_code_proba"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return uf_code::PredictProba(rowf(i), proba.data()); });
    out["variants"]["underfoot_code_double"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return uf_code::PredictProba(row(i).data(), proba.data()); });
    {
      // The probabilities of each entry point, to be checked against ForestPredictProba's (double
      // queries) and the float32 forest's (float queries).
      std::vector<double> all(rows * nc), all_f(rows * nc), want_f(rows * nc);
      std::vector<float> proba_f(nc);
      std::vector<ForestNodeF32> nodes_f(f.nodes.size());
      for (std::size_t i = 0; i < f.nodes.size(); ++i) {
        const ForestNode& n = f.nodes[i];
        nodes_f[i] = {static_cast<float>(n.threshold), n.feature, n.left, n.right, n.value};
      }
      const ForestViewF32 view_f{nodes_f, f.roots, dim, nc};
      bool agree = true;
      for (std::size_t i = 0; i < rows; ++i) {
        const std::int32_t a = uf_code::PredictProba(row(i).data(), all.data() + i * nc);
        const std::int32_t b = uf_code::PredictProba(rowf(i), all_f.data() + i * nc);
        const std::int32_t c = ForestPredictProba(view_f, std::span<const float>(rowf(i), dim),
                                                  std::span<double>(want_f.data() + i * nc, nc));
        const std::int32_t d = uf_code::Predict(rowf(i));
        const std::int32_t e = uf_code::PredictProba(rowf(i), proba_f.data());
        for (std::size_t k = 0; k < nc; ++k) agree = agree && proba_f[k] == static_cast<float>(want_f[i * nc + k]);
        agree = agree && b == c && d == c && e == c && a == ForestPredictProba(*view, row(i), proba);
      }
      out["variants"]["underfoot_code_double"]["proba"] = all;
      out["variants"]["underfoot_code"]["proba"] = all_f;
      out["variants"]["underfoot_code"]["proba_float32_forest"] = want_f;
      out["variants"]["underfoot_code"]["entry_points_agree"] = agree;
    }
#endif
#ifdef UNDERFOOT_WITH_EMLEARN
    const auto d32 = static_cast<std::int32_t>(dim);
    out["variants"]["emlearn_inline_float"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return eml_inline_float_predict(xf.data() + i * dim, d32); });
    out["variants"]["emlearn_inline_int16"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return eml_inline_int16_predict(xi.data() + i * dim, d32); });
    out["variants"]["emlearn_loadable_int16"] =
        Time(rows, calls, overhead, [&](std::size_t i) { return eml_loadable_predict(xi.data() + i * dim, d32); });
#endif
    std::printf("%s\n", out.dump().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "forest_peers_harness: %s\n", e.what());
    return 2;
  }
  return 0;
}
