// Times train::TrainRandomForest and forest prediction on a data set written by
// bench/forest_vs_sklearn.py, with the same K-fold split as the script's scikit-learn run, and
// prints one JSON object (fit and predict seconds per fold, accuracy).
//
//   underfoot_forest_bench_driver DATA.bin [--folds 5] [--trees 100] [--threads 2] [--max-bins 256] [--seed 1]
//
// DATA.bin: "UFDS" magic, then uint64 rows, dim, num_classes (little endian), then rows x dim
// float64 row-major features and rows int32 labels. Fold f holds rows [f n / F, (f + 1) n / F)
// (sklearn KFold without shuffling); --folds 1 trains on the first 80% and tests on the rest.
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/random_forest_train.hpp"

namespace {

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

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace underfoot::models;
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s DATA.bin [--folds F] [--trees N] [--threads T] [--max-bins B] [--seed S]\n", argv[0]);
    return 2;
  }
  std::size_t folds = 5;
  train::RandomForestParams params;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const auto v = static_cast<std::size_t>(std::stoull(argv[i + 1]));
    if (flag == "--folds") folds = v;
    else if (flag == "--trees") params.num_trees = v;
    else if (flag == "--threads") params.threads = v;
    else if (flag == "--max-bins") params.max_bins = v;
    else if (flag == "--seed") params.seed = v;
    else {
      std::fprintf(stderr, "unknown flag %s\n", flag.c_str());
      return 2;
    }
  }
  const Data d = Read(argv[1]);
  nlohmann::json out = {{"rows", d.rows}, {"dim", d.dim}, {"num_classes", d.num_classes}, {"folds", folds},
                        {"trees", params.num_trees}, {"threads", params.threads}, {"max_bins", params.max_bins}};
  nlohmann::json per_fold = nlohmann::json::array();
  double fit_total = 0, predict_total = 0;
  std::size_t correct_total = 0, tested_total = 0;
  const std::size_t n = d.rows;
  const std::size_t runs = folds == 1 ? 1 : folds;
  for (std::size_t f = 0; f < runs; ++f) {
    const std::size_t lo = folds == 1 ? n * 8 / 10 : f * n / folds;
    const std::size_t hi = folds == 1 ? n : (f + 1) * n / folds;
    std::vector<double> tx;
    std::vector<std::int32_t> ty;
    tx.reserve((n - (hi - lo)) * d.dim);
    for (std::size_t r = 0; r < n; ++r) {
      if (r >= lo && r < hi) continue;
      tx.insert(tx.end(), d.x.begin() + static_cast<std::ptrdiff_t>(r * d.dim), d.x.begin() + static_cast<std::ptrdiff_t>((r + 1) * d.dim));
      ty.push_back(d.y[r]);
    }
    auto t0 = std::chrono::steady_clock::now();
    const auto model = train::TrainRandomForest(tx, ty.size(), d.dim, ty, d.num_classes, params);
    const double fit_s = Seconds(t0);
    t0 = std::chrono::steady_clock::now();
    std::size_t correct = 0;
    std::vector<double> proba(d.num_classes);
    const ForestView view = model.View();
    for (std::size_t r = lo; r < hi; ++r) {
      const std::span<const double> x(d.x.data() + r * d.dim, d.dim);
      correct += ForestPredictProba(view, x, proba) == d.y[r] ? 1 : 0;
    }
    const double predict_s = Seconds(t0);
    fit_total += fit_s;
    predict_total += predict_s;
    correct_total += correct;
    tested_total += hi - lo;
    per_fold.push_back({{"fit_s", fit_s}, {"predict_s", predict_s}, {"accuracy", static_cast<double>(correct) / static_cast<double>(hi - lo)},
                        {"nodes", model.nodes.size()}});
  }
  out["per_fold"] = per_fold;
  out["fit_s"] = fit_total;
  out["predict_s"] = predict_total;
  out["total_s"] = fit_total + predict_total;
  out["accuracy"] = static_cast<double>(correct_total) / static_cast<double>(tested_total);
  std::printf("%s\n", out.dump().c_str());
  return 0;
}
