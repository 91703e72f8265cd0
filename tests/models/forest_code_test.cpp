// A forest as code (train::ForestCode, models/train/forest_code.hpp): the code of the forests of
// forest_code_fixture.hpp, written by forest_code_gen at build time and compiled into this test, gives
// ForestPredictProba's labels and probabilities bit for bit: on double queries the double forest's,
// on float queries the float32 forest's, over the training rows, every threshold and the doubles and
// floats just above and below it, -0.0, NaN of either sign, infinities and huge values; the label-only
// entry points give the same labels. And the generator's refusals.
#include "underfoot/models/train/forest_code.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "forest_code_fixture_generated.hpp"
#include "models/forest_code_fixture.hpp"
#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"

namespace underfoot::models {
namespace {

struct Entry {
  std::string name;
  std::size_t dim, classes, trees;
  int (*proba_double)(const double*, double*);
  int (*proba_float)(const float*, double*);
  int (*proba_float_f32)(const float*, float*);
  int (*label_double)(const double*);
  int (*label_float)(const float*);
};

#define UF_ENTRY(ns)                                                                                                  \
  Entry {                                                                                                             \
#ns, ns::kDim, ns::kClasses, ns::kTrees, &ns::PredictProba < double, double>, &ns::PredictProba < double, float>, \
        &ns::PredictProba < float, float>, &ns::Predict < double>, &ns::Predict < float>                              \
  }

const std::vector<Entry>& Entries() {
  static const std::vector<Entry> e = {UF_ENTRY(uf_code_trained0), UF_ENTRY(uf_code_trained1),
                                       UF_ENTRY(uf_code_trained2), UF_ENTRY(uf_code_trained3),
                                       UF_ENTRY(uf_code_one_leaf), UF_ENTRY(uf_code_hand_built)};
  return e;
}

float NegativeNan() {
  const std::uint32_t bits = 0xffc00001U;
  float f;
  std::memcpy(&f, &bits, sizeof f);
  return f;
}

// Queries: training-like rows, then for every threshold a row with that feature at the threshold and at
// the doubles and floats just above and below it, and rows of special values.
std::vector<double> Queries(const train::RandomForestModel& m) {
  const forest_code_fixture::Problem p = forest_code_fixture::MakeProblem(60, m.dim, m.num_classes, 99);
  std::vector<double> q = p.x;
  std::size_t k = 0;
  const auto row_with = [&](std::size_t feature, double v) {
    const std::size_t r = k++ % p.rows;
    for (std::size_t j = 0; j < m.dim; ++j) q.push_back(j == feature ? v : p.x[r * m.dim + j]);
  };
  for (const ForestNode& n : m.nodes) {
    if (n.IsLeaf()) continue;
    const auto t = static_cast<float>(n.threshold);
    for (const double v :
         {n.threshold, std::nextafter(n.threshold, 1e300), std::nextafter(n.threshold, -1e300),
          static_cast<double>(std::nextafter(t, 1e30F)), static_cast<double>(std::nextafter(t, -1e30F)), -n.threshold})
      row_with(static_cast<std::size_t>(n.feature), v);
  }
  const double inf = std::numeric_limits<double>::infinity();
  const double specials[] = {std::nan(""),  static_cast<double>(NegativeNan()),
                             -std::nan(""), inf,
                             -inf,          1e300,
                             -1e300,        0.0,
                             -0.0,          1e-300,
                             -1e-300,       4e38,
                             -4e38,         3.4028235e38,
                             -3.4028235e38};
  for (const double s : specials)
    for (std::size_t j = 0; j < m.dim; ++j) {
      row_with(j, s);
      for (std::size_t i = 0; i < m.dim; ++i) q.push_back(s);
    }
  return q;
}

TEST(ForestCode, IdenticalToForestPredictProba) {
  const std::vector<forest_code_fixture::Case> cases = forest_code_fixture::Cases();
  ASSERT_EQ(cases.size(), Entries().size());
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const train::RandomForestModel& m = cases[c].model;
    const Entry& e = Entries()[c];
    SCOPED_TRACE(e.name);
    ASSERT_EQ(e.name, cases[c].name);
    ASSERT_EQ(e.dim, m.dim);
    ASSERT_EQ(e.classes, m.num_classes);
    ASSERT_EQ(e.trees, m.tree_roots.size());
    ASSERT_TRUE(ValidateForest(m.View()).has_value());
    const std::vector<ForestNodeF32> nodes32 = m.NodesF32();
    const ForestViewF32 view32{nodes32, m.tree_roots, m.dim, m.num_classes};
    const train::FastForestStorage fast = train::BuildFastForest(m.View());
    const std::vector<double> q = Queries(m);
    const std::size_t rows = q.size() / m.dim, nc = m.num_classes;
    std::size_t float_differs = 0;
    for (std::size_t r = 0; r < rows; ++r) {
      const std::span<const double> x(q.data() + r * m.dim, m.dim);
      std::vector<double> want(nc), got(nc), want_f(nc), got_f(nc);
      const std::int32_t a = ForestPredictProba(m.View(), x, want);
      EXPECT_EQ(e.proba_double(x.data(), got.data()), a) << "row " << r;
      EXPECT_EQ(e.label_double(x.data()), a) << "row " << r;
      EXPECT_EQ(std::memcmp(want.data(), got.data(), nc * sizeof(double)), 0) << "row " << r;
      // Float queries: the float32 forest's votes.
      std::vector<float> xf(x.begin(), x.end());
      if (r % 7 == 3) xf[r % m.dim] = NegativeNan();
      const std::int32_t b = ForestPredictProba(view32, xf, want_f);
      EXPECT_EQ(e.proba_float(xf.data(), got_f.data()), b) << "row " << r;
      EXPECT_EQ(e.label_float(xf.data()), b) << "row " << r;
      EXPECT_EQ(std::memcmp(want_f.data(), got_f.data(), nc * sizeof(double)), 0) << "row " << r;
      std::vector<float> pf(nc), want_pf(nc);
      EXPECT_EQ(e.proba_float_f32(xf.data(), pf.data()),
                FastForestPredictProba<float>(fast.View(), std::span<const float>(xf), std::span<float>(want_pf)));
      EXPECT_EQ(std::memcmp(pf.data(), want_pf.data(), nc * sizeof(float)), 0) << "row " << r;
      float_differs += want_f == want ? 0 : 1;
    }
    // Rows just above a threshold in double are at it in float: the double entry is checked on
    // decisions only double queries give (the one-leaf forest has none).
    if (e.name != "uf_code_one_leaf") {
      EXPECT_GT(float_differs, 0U);
    }
  }
}

TEST(ForestCode, RefusesThresholdsThatAreNotFloatValues) {
  const std::vector<ForestNode> nodes = {{0.1, 0, 1, 2, 0}, {0, kForestLeaf, -1, -1, 0}, {0, kForestLeaf, -1, -1, 1}};
  const std::vector<std::uint32_t> roots = {0};
  EXPECT_THROW(train::ForestCode(ForestView{nodes, roots, 1, 2}, "f"), std::invalid_argument);
}

}  // namespace
}  // namespace underfoot::models
