// KNearestFiltered (models/knn_filter.hpp): exactly KNearest's neighbours (rows and distances, bit for
// bit, ties to the earlier row) on clustered data like the benchmark's, on integer-valued data full
// of exact ties and duplicate rows, with odd dims, dim 1, row counts that are not a multiple of 16,
// features on very different scales, queries far outside the rows' range (clipped) and non-finite
// queries (KNearest itself); float and double models; and the filter skips most rows on clustered
// data (the point of it). KnnPredictProbaFiltered equals KnnPredictProba.
#include "underfoot/models/knn_filter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/train/knn_filter_build.hpp"

namespace underfoot::models {
namespace {

struct Data {
  std::vector<double> x, queries;
  std::vector<std::int32_t> y;
  std::size_t dim = 0;
};

// Clusters: centres N(0,1)-ish, spread 1.5, as bench/foot_force_bench.cpp; scale_j multiplies feature j.
Data Clustered(std::size_t rows, std::size_t dim, std::size_t queries, std::uint64_t seed, bool scaled) {
  core::SplitMix64 rng(seed);
  const auto noise = [&] { return (rng.Uniform() + rng.Uniform() + rng.Uniform() + rng.Uniform() - 2.0) * 1.7; };
  std::vector<double> centres(5 * dim);
  for (auto& c : centres) c = noise();
  Data d;
  d.dim = dim;
  const auto scale = [&](std::size_t j) { return scaled ? std::pow(10.0, static_cast<double>(j % 5) - 2.0) : 1.0; };
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t c = rng.UniformIndex(5);
    d.y.push_back(static_cast<std::int32_t>(c));
    for (std::size_t j = 0; j < dim; ++j) d.x.push_back((centres[c * dim + j] + 1.5 * noise()) * scale(j));
  }
  for (std::size_t q = 0; q < queries; ++q) {
    const std::size_t c = rng.UniformIndex(5);
    for (std::size_t j = 0; j < dim; ++j) d.queries.push_back((centres[c * dim + j] + 1.5 * noise()) * scale(j));
  }
  return d;
}

// Small integers: many exact ties, duplicate rows, queries equal to rows.
Data Ties(std::size_t rows, std::size_t dim, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  Data d;
  d.dim = dim;
  for (std::size_t r = 0; r < rows; ++r) {
    d.y.push_back(static_cast<std::int32_t>(rng.UniformIndex(3)));
    if (r >= 4 && rng.Uniform() < 0.2) {  // a duplicate of an earlier row
      const std::size_t src = rng.UniformIndex(r);
      for (std::size_t j = 0; j < dim; ++j) d.x.push_back(d.x[src * dim + j]);
      continue;
    }
    for (std::size_t j = 0; j < dim; ++j) d.x.push_back(static_cast<double>(rng.UniformIndex(4)));
  }
  for (std::size_t q = 0; q < 60; ++q) {
    if (q % 3 == 0) {
      const std::size_t src = rng.UniformIndex(rows);
      for (std::size_t j = 0; j < dim; ++j) d.queries.push_back(d.x[src * dim + j]);
    } else {
      for (std::size_t j = 0; j < dim; ++j) d.queries.push_back(static_cast<double>(rng.UniformIndex(4)) + 0.5);
    }
  }
  return d;
}

template <class T>
std::size_t ExpectSameAsKNearest(const Data& d, std::size_t k, std::size_t num_classes = 5) {
  const std::vector<T> x(d.x.begin(), d.x.end()), q(d.queries.begin(), d.queries.end());
  const BasicKnnModelView<T> m{x, d.y, d.dim, num_classes};
  EXPECT_TRUE(ValidateKnnModel(m).has_value());
  const auto storage = train::BuildKnnFilter(m);
  EXPECT_TRUE(storage.has_value());
  if (!storage) return 0;
  const auto f = ValidateKnnFilter(m, storage->View());
  EXPECT_TRUE(f.has_value()) << f.error().message;
  std::size_t exact = 0;
  const std::size_t nq = q.size() / d.dim;
  for (std::size_t i = 0; i < nq; ++i) {
    const std::span<const T> xq(q.data() + i * d.dim, d.dim);
    std::vector<BasicNeighbour<T>> want(k), got(k);
    KNearest<T>(m, k, xq, want);
    exact += KNearestFiltered<T>(m, *f, k, xq, got);
    for (std::size_t n = 0; n < k; ++n) {
      EXPECT_EQ(want[n].row, got[n].row) << "query " << i << " neighbour " << n;
      EXPECT_EQ(std::memcmp(&want[n].squared_distance, &got[n].squared_distance, sizeof(T)), 0) << "query " << i;
    }
    std::vector<double> pa(num_classes), pb(num_classes);
    EXPECT_EQ(KnnPredictProba<T>(m, k, xq, pa), KnnPredictProbaFiltered<T>(m, *f, k, xq, pb));
    EXPECT_EQ(pa, pb);
  }
  return exact;
}

TEST(KnnFilter, SameNeighboursAsKNearestOnClusteredData) {
  const Data d = Clustered(750, 40, 200, 750, false);
  for (const std::size_t k : {std::size_t{1}, std::size_t{3}, std::size_t{7}}) {
    const std::size_t exact64 = ExpectSameAsKNearest<double>(d, k);
    const std::size_t exact32 = ExpectSameAsKNearest<float>(d, k);
    // The filter's point: far fewer exact distances than rows (750 per query).
    EXPECT_LT(exact64, 200U * 750U / 4U) << "k " << k;
    EXPECT_LT(exact32, 200U * 750U / 4U) << "k " << k;
  }
}

TEST(KnnFilter, SameNeighboursWithTiesDuplicatesOddDimsAndScales) {
  for (const std::size_t dim : {std::size_t{1}, std::size_t{3}, std::size_t{20}, std::size_t{41}}) {
    const Data t = Ties(37, dim, 10 + dim);
    for (const std::size_t k : {std::size_t{1}, std::size_t{3}, std::size_t{5}}) {
      ExpectSameAsKNearest<double>(t, k, 3);
      ExpectSameAsKNearest<float>(t, k, 3);
    }
    const Data s = Clustered(101, dim, 50, 20 + dim, true);
    ExpectSameAsKNearest<double>(s, 3);
    ExpectSameAsKNearest<float>(s, 3);
  }
}

TEST(KnnFilter, FarAndNonFiniteQueries) {
  Data d = Clustered(200, 9, 0, 3, false);
  for (const double v : {1e6, -1e6, 1e200, std::numeric_limits<double>::infinity(), std::nan("")}) {
    for (std::size_t j = 0; j < d.dim; ++j) d.queries.push_back(j == 4 ? v : 0.25 * static_cast<double>(j));
  }
  d.queries.resize(d.dim * 3);  // 1e6, -1e6, 1e200 for double below; all five through the fallbacks
  ExpectSameAsKNearest<double>(d, 3);
  const std::vector<double> x(d.x.begin(), d.x.end());
  const KnnModelView m{x, d.y, d.dim, 5};
  const auto storage = train::BuildKnnFilter(m);
  ASSERT_TRUE(storage.has_value());
  const auto f = ValidateKnnFilter(m, storage->View());
  ASSERT_TRUE(f.has_value());
  std::vector<double> nanq(d.dim, 0.5);
  nanq[2] = std::nan("");
  std::vector<Neighbour> a(3), b(3);
  KNearest<double>(m, 3, nanq, a);
  EXPECT_EQ(KNearestFiltered<double>(m, *f, 3, nanq, b), 200U);  // KNearest itself
  for (std::size_t n = 0; n < 3; ++n) EXPECT_EQ(a[n].row, b[n].row);
}

TEST(KnnFilter, BuildAndValidateRefuseWhatTheyCannotServe) {
  const Data d = Clustered(40, 4, 0, 1, false);
  const KnnModelView m{d.x, d.y, d.dim, 5};
  auto s = train::BuildKnnFilter(m);
  ASSERT_TRUE(s.has_value());
  EXPECT_TRUE(ValidateKnnFilter(m, s->View()).has_value());
  auto bad = *s;
  bad.rows = 39;
  EXPECT_FALSE(ValidateKnnFilter(m, bad.View()).has_value());
  bad = *s;
  bad.blocks.pop_back();
  EXPECT_FALSE(ValidateKnnFilter(m, bad.View()).has_value());
  bad = *s;
  bad.q_max = 20000;
  EXPECT_FALSE(ValidateKnnFilter(m, bad.View()).has_value());
  bad = *s;
  bad.scale = 0;
  EXPECT_FALSE(ValidateKnnFilter(m, bad.View()).has_value());
  std::vector<double> huge = d.x;
  huge[5] = 1e200;
  EXPECT_FALSE(train::BuildKnnFilter(KnnModelView{huge, d.y, d.dim, 5}).has_value());
}

}  // namespace
}  // namespace underfoot::models
