#include "underfoot/eval/svm_grid_search.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <stdexcept>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/random.hpp"
#include "underfoot/eval/folds.hpp"
#include "underfoot/eval/parallel.hpp"
#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::eval {

SvmGrid SvmGrid::Default() {
  SvmGrid g;
  for (int e = -1; e <= 11; e += 2) g.C.push_back(std::ldexp(1.0, e));
  for (int e = -11; e <= 1; e += 2) g.gamma.push_back(std::ldexp(1.0, e));
  return g;
}

std::vector<std::vector<std::size_t>> RepeatedStratifiedFolds(std::span<const std::int32_t> y, std::size_t folds,
                                                              std::size_t repeats, std::uint64_t seed) {
  if (folds < 2) throw std::invalid_argument(fmt::format("RepeatedStratifiedFolds: folds = {} must be >= 2", folds));
  if (repeats < 1) throw std::invalid_argument("RepeatedStratifiedFolds: repeats must be >= 1");
  std::vector<std::size_t> count;
  for (std::size_t i = 0; i < y.size(); ++i) {
    if (y[i] < 0) throw std::invalid_argument(fmt::format("RepeatedStratifiedFolds: y[{}] = {} is negative", i, y[i]));
    const auto c = static_cast<std::size_t>(y[i]);
    if (c >= count.size()) count.resize(c + 1, 0);
    ++count[c];
  }
  for (std::size_t c = 0; c < count.size(); ++c) {
    if (count[c] > 0 && count[c] < folds) {
      throw std::invalid_argument(
          fmt::format("RepeatedStratifiedFolds: class {} has {} rows, fewer than folds = {}", c, count[c], folds));
    }
  }
  const std::vector<std::int32_t> labels(y.begin(), y.end());
  std::vector<std::vector<std::size_t>> out;
  out.reserve(repeats);
  // Each repeat's seed is the next output of a generator seeded with `seed` (outputs are mixed, so
  // the repeats' shuffles are unrelated; seeding repeat r with seed + r * step would make each
  // repeat's stream the previous one shifted by one draw).
  core::SplitMix64 seeds(seed);
  for (std::size_t r = 0; r < repeats; ++r) out.push_back(StratifiedGroupFolds(labels, folds, seeds.Next()));
  return out;
}

SvmGridSearchResult SvmGridSearch(std::span<const double> X, std::size_t rows, std::size_t dim,
                                  std::span<const std::int32_t> y, std::size_t num_classes, const SvmGrid& grid,
                                  const std::vector<std::vector<std::size_t>>& assignments,
                                  const models::train::SvmParams& base, std::size_t threads,
                                  const std::function<void(std::size_t, std::size_t)>& progress) {
  constexpr const char* kWhere = "SvmGridSearch";
  if (grid.C.empty() || grid.gamma.empty()) throw std::invalid_argument(fmt::format("{}: the grid is empty", kWhere));
  for (const double c : grid.C) {
    if (!std::isfinite(c) || c <= 0.0)
      throw std::invalid_argument(fmt::format("{}: grid C = {} must be > 0", kWhere, c));
  }
  for (const double g : grid.gamma) {
    if (!std::isfinite(g) || g <= 0.0) {
      throw std::invalid_argument(fmt::format("{}: grid gamma = {} must be > 0", kWhere, g));
    }
  }
  if (assignments.empty()) throw std::invalid_argument(fmt::format("{}: no fold assignment", kWhere));
  models::train::ValidateFitInput(kWhere, X, rows, dim, y, num_classes);
  // Every (repeat, fold) is one split; check them all before any fit.
  struct Split {
    std::vector<std::size_t> train, test;
  };
  std::vector<Split> splits;
  for (std::size_t r = 0; r < assignments.size(); ++r) {
    const auto& a = assignments[r];
    if (a.size() != rows) {
      throw std::invalid_argument(
          fmt::format("{}: assignment {} has {} entries for {} rows", kWhere, r, a.size(), rows));
    }
    const std::size_t folds = *std::max_element(a.begin(), a.end()) + 1;
    if (folds < 2) throw std::invalid_argument(fmt::format("{}: assignment {} has a single fold", kWhere, r));
    for (std::size_t f = 0; f < folds; ++f) {
      Split s;
      for (std::size_t i = 0; i < rows; ++i) (a[i] == f ? s.test : s.train).push_back(i);
      if (s.test.empty())
        throw std::invalid_argument(fmt::format("{}: assignment {} leaves fold {} empty", kWhere, r, f));
      splits.push_back(std::move(s));
    }
  }
  models::train::SvmParams params = base;
  params.probability = false;
  const std::size_t settings = grid.C.size() * grid.gamma.size();
  const std::size_t jobs = settings * splits.size();
  std::vector<double> accuracy(jobs, 0.0);
  eval::ParallelFor(
      jobs, threads,
      [&](std::size_t job) {
        const std::size_t cell = job / splits.size();
        const Split& s = splits[job % splits.size()];
        models::train::SvmParams p = params;
        p.C = grid.C[cell / grid.gamma.size()];
        p.gamma = grid.gamma[cell % grid.gamma.size()];
        std::vector<double> xt(s.train.size() * dim);
        std::vector<std::int32_t> yt(s.train.size());
        for (std::size_t k = 0; k < s.train.size(); ++k) {
          std::copy_n(X.begin() + static_cast<std::ptrdiff_t>(s.train[k] * dim), dim,
                      xt.begin() + static_cast<std::ptrdiff_t>(k * dim));
          yt[k] = y[s.train[k]];
        }
        const models::train::SvmPredictor predictor(
            models::train::TrainSvm(xt, s.train.size(), dim, yt, num_classes, p));
        std::size_t correct = 0;
        for (const std::size_t i : s.test) {
          correct += predictor.Vote(X.subspan(i * dim, dim)) == y[i] ? 1 : 0;
        }
        accuracy[job] = static_cast<double>(correct) / static_cast<double>(s.test.size());
      },
      progress);

  SvmGridSearchResult result;
  result.cells.resize(settings);
  for (std::size_t cell = 0; cell < settings; ++cell) {
    SvmGridCell& c = result.cells[cell];
    c.C = grid.C[cell / grid.gamma.size()];
    c.gamma = grid.gamma[cell % grid.gamma.size()];
    core::CompensatedSum sum;
    for (std::size_t s = 0; s < splits.size(); ++s) sum.Add(accuracy[cell * splits.size() + s]);
    c.mean_accuracy = sum.Value() / static_cast<double>(splits.size());
    core::CompensatedSum sq;
    for (std::size_t s = 0; s < splits.size(); ++s) {
      const double d = accuracy[cell * splits.size() + s] - c.mean_accuracy;
      sq.Add(d * d);
    }
    c.std_accuracy = std::sqrt(sq.Value() / static_cast<double>(splits.size()));
    if (c.mean_accuracy > result.cells[result.best].mean_accuracy) result.best = cell;
  }
  return result;
}

}  // namespace underfoot::eval
