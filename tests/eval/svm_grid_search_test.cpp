// eval::SvmGridSearch against scikit-learn's GridSearchCV over Pipeline(StandardScaler, SVC) on the
// same explicit folds (tools/make_svm_grid_fixture.py); the fold generator's stratification and
// determinism; thread-count independence; errors.
#include "underfoot/eval/svm_grid_search.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "support/fixture.hpp"

namespace underfoot::eval {
namespace {

struct GridFixture {
  std::size_t rows = 0, dim = 0, classes = 0;
  std::vector<double> x;
  std::vector<std::int32_t> y;
  std::vector<std::vector<std::size_t>> assignments;
  SvmGrid grid;
};

GridFixture Load() {
  const auto& fx = testing::LoadFixture("svm_grid_sklearn.json");
  GridFixture f;
  f.rows = fx.at("rows").get<std::size_t>();
  f.dim = fx.at("dim").get<std::size_t>();
  f.classes = fx.at("num_classes").get<std::size_t>();
  f.x = fx.at("x").get<std::vector<double>>();
  f.y = fx.at("y").get<std::vector<std::int32_t>>();
  f.assignments = fx.at("assignments").get<std::vector<std::vector<std::size_t>>>();
  f.grid.C = fx.at("C").get<std::vector<double>>();
  f.grid.gamma = fx.at("gamma").get<std::vector<double>>();
  return f;
}

TEST(SvmGridSearch, MatchesScikitLearnGridSearchCV) {
  const auto f = Load();
  const auto& fx = testing::LoadFixture("svm_grid_sklearn.json");
  const auto mean = fx.at("mean_test_score").get<std::vector<double>>();
  const auto sd = fx.at("std_test_score").get<std::vector<double>>();
  const auto r = SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, f.grid, f.assignments);
  ASSERT_EQ(r.cells.size(), mean.size());
  for (std::size_t i = 0; i < mean.size(); ++i) {
    EXPECT_EQ(r.cells[i].C, f.grid.C[i / f.grid.gamma.size()]);
    EXPECT_EQ(r.cells[i].gamma, f.grid.gamma[i % f.grid.gamma.size()]);
    // Fold accuracies are multiples of 1/12: equal fold results give the same mean to rounding.
    EXPECT_NEAR(r.cells[i].mean_accuracy, mean[i], 1e-12) << "cell " << i;
    EXPECT_NEAR(r.cells[i].std_accuracy, sd[i], 1e-12) << "cell " << i;
  }
  EXPECT_EQ(r.best, fx.at("best_index").get<std::size_t>());
}

TEST(SvmGridSearch, ThreadCountDoesNotChangeTheResult) {
  const auto f = Load();
  std::size_t calls = 0, last_total = 0;
  const auto one = SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, f.grid, f.assignments, {}, 1,
                                 [&](std::size_t, std::size_t total) {
                                   ++calls;
                                   last_total = total;
                                 });
  EXPECT_EQ(calls, f.grid.C.size() * f.grid.gamma.size() * 10);
  EXPECT_EQ(last_total, calls);
  const auto two = SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, f.grid, f.assignments, {}, 2);
  for (std::size_t i = 0; i < one.cells.size(); ++i) EXPECT_EQ(one.cells[i].mean_accuracy, two.cells[i].mean_accuracy);
  EXPECT_EQ(one.best, two.best);
}

TEST(SvmGridSearch, RepeatedFoldsAreStratifiedAndSeeded) {
  std::vector<std::int32_t> y;
  for (int i = 0; i < 53; ++i) y.push_back(i % 4 == 3 ? 2 : i % 2);  // unequal classes
  const auto a = RepeatedStratifiedFolds(y, 10, 3, 7);
  ASSERT_EQ(a.size(), 3U);
  for (const auto& folds : a) {
    ASSERT_EQ(folds.size(), y.size());
    std::vector<std::vector<int>> per(10, std::vector<int>(3, 0));
    for (std::size_t i = 0; i < y.size(); ++i) ++per.at(folds[i]).at(static_cast<std::size_t>(y[i]));
    for (int c = 0; c < 3; ++c) {
      int lo = 1 << 20, hi = 0;
      for (const auto& f : per) {
        lo = std::min(lo, f[static_cast<std::size_t>(c)]);
        hi = std::max(hi, f[static_cast<std::size_t>(c)]);
      }
      EXPECT_LE(hi - lo, 1) << "class " << c << " is not spread evenly over the folds";
    }
  }
  EXPECT_NE(a[0], a[1]);
  EXPECT_EQ(a, RepeatedStratifiedFolds(y, 10, 3, 7));
  EXPECT_NE(a, RepeatedStratifiedFolds(y, 10, 3, 8));
}

TEST(SvmGridSearch, DefaultGridHas49Settings) {
  const auto g = SvmGrid::Default();
  EXPECT_EQ(g.C.size() * g.gamma.size(), 49U);
  EXPECT_EQ(g.C.front(), 0.5);
  EXPECT_EQ(g.C.back(), 2048.0);
  EXPECT_EQ(g.gamma.front(), std::ldexp(1.0, -11));
  EXPECT_EQ(g.gamma.back(), 2.0);
}

TEST(SvmGridSearch, ErrorsNameTheProblem) {
  const auto f = Load();
  const auto expect_error = [](auto&& fn, const std::string& needle) {
    try {
      fn();
      ADD_FAILURE() << "no error, expected one containing '" << needle << "'";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  SvmGrid empty;
  expect_error([&] { (void)SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, empty, f.assignments); }, "grid is empty");
  SvmGrid bad = f.grid;
  bad.gamma[1] = -1.0;
  expect_error([&] { (void)SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, bad, f.assignments); }, "gamma = -1");
  auto short_a = f.assignments;
  short_a[1].pop_back();
  expect_error([&] { (void)SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, f.grid, short_a); }, "assignment 1 has");
  auto gap = f.assignments;
  for (auto& v : gap[0]) v = v == 2 ? 4 : v;  // fold 2 emptied
  expect_error([&] { (void)SvmGridSearch(f.x, f.rows, f.dim, f.y, f.classes, f.grid, gap); }, "leaves fold 2 empty");
  auto nan_x = f.x;
  nan_x[5] = std::nan("");
  expect_error([&] { (void)SvmGridSearch(nan_x, f.rows, f.dim, f.y, f.classes, f.grid, f.assignments); }, "row 1");
  expect_error([&] { (void)RepeatedStratifiedFolds(f.y, 30, 1, 1); }, "fewer than folds");
  expect_error([&] { (void)RepeatedStratifiedFolds(f.y, 1, 1, 1); }, "folds = 1");
}

}  // namespace
}  // namespace underfoot::eval
