// Fold assignment: a property test that grouped folds never put one group (run) in two folds, and
// that the stratified folds spread every class.
#include "underfoot/eval/folds.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "underfoot/core/random.hpp"

namespace underfoot::eval {
namespace {

TEST(Folds, GroupedByRunNeverSplitsARunAcrossTrainAndTest) {
  core::SplitMix64 rng(99);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t runs = 5 + rng.UniformIndex(80), classes = 2 + rng.UniformIndex(6),
                      folds = 2 + rng.UniformIndex(9);
    // Windows of random runs; each window carries its run's id and class.
    std::vector<std::int32_t> run_label(runs);
    std::vector<std::size_t> run_size(runs, 0);
    for (auto& l : run_label) l = static_cast<std::int32_t>(rng.UniformIndex(classes));
    std::vector<std::size_t> window_run(500 + rng.UniformIndex(3000));
    for (auto& r : window_run) {
      r = rng.UniformIndex(runs);
      ++run_size[r];
    }
    const auto run_fold = BalancedGroupFolds(run_label, run_size, folds, 1000 + static_cast<std::uint64_t>(trial));
    ASSERT_EQ(run_fold.size(), runs);
    for (std::size_t k = 0; k < folds; ++k) {
      std::set<std::size_t> train, test;
      for (const auto r : window_run) (run_fold[r] == k ? test : train).insert(r);
      for (const auto r : test) ASSERT_EQ(train.count(r), 0U) << "run " << r << " in train and test of fold " << k;
    }
    for (const auto f : run_fold) ASSERT_LT(f, folds);
  }
}

TEST(Folds, BalancedGroupFoldsSpreadEachClassOverTheFolds) {
  // 10 runs of class 0 with equal sizes over 5 folds: two per fold.
  std::vector<std::int32_t> label(10, 0);
  std::vector<std::size_t> size(10, 7);
  const auto f = BalancedGroupFolds(label, size, 5, 3);
  std::map<std::size_t, int> per_fold;
  for (const auto x : f) ++per_fold[x];
  for (std::size_t k = 0; k < 5; ++k) EXPECT_EQ(per_fold[k], 2) << k;
  // Largest first: one run as big as all others goes alone to its fold.
  std::vector<std::size_t> sizes = {100, 10, 10, 10, 10, 10, 10, 10, 10, 10};
  std::vector<std::int32_t> l2(10, 0);
  const auto g = BalancedGroupFolds(l2, sizes, 2, 5);
  for (std::size_t r = 1; r < 10; ++r) EXPECT_NE(g[r], g[0]);
}

TEST(Folds, StratifiedGroupFoldsDealEveryClassEvenly) {
  std::vector<std::int32_t> label;
  for (int c = 0; c < 3; ++c) label.insert(label.end(), 10 + static_cast<std::size_t>(c), c);
  const auto f = StratifiedGroupFolds(label, 5, 11);
  for (int c = 0; c < 3; ++c) {
    std::map<std::size_t, int> n;
    for (std::size_t g = 0; g < label.size(); ++g) {
      if (label[g] == c) ++n[f[g]];
    }
    int lo = 1 << 20, hi = 0;
    for (std::size_t k = 0; k < 5; ++k) lo = std::min(lo, n[k]), hi = std::max(hi, n[k]);
    EXPECT_LE(hi - lo, 1) << "class " << c;
  }
  // Seeded: same seed, same folds; another seed, other folds.
  EXPECT_EQ(f, StratifiedGroupFolds(label, 5, 11));
  EXPECT_NE(f, StratifiedGroupFolds(label, 5, 12));
  EXPECT_THROW(StratifiedGroupFolds(label, 1, 1), std::invalid_argument);
  EXPECT_THROW(StratifiedGroupFolds({0, -1}, 2, 1), std::invalid_argument);
}

}  // namespace
}  // namespace underfoot::eval
