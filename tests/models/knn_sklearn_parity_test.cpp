// Parity of models::KnnPredictProba with scikit-learn's KNeighborsClassifier (brute force,
// Euclidean, uniform weights), plus a hand-computed case and the documented tie-breaking rules.
// The reference outputs come from tools/make_knn_fixture.py (tests/fixtures/knn_sklearn.json).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/knn.hpp"

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::models {
namespace {

constexpr double kProbaTolerance = 1e-12;

struct SklearnFixture {
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  std::vector<double> train_features;
  std::vector<std::int32_t> train_labels;
  std::vector<std::vector<double>> queries;
  nlohmann::json cases;
};

SklearnFixture LoadFixture() {
  const std::string path = std::string(UNDERFOOT_FIXTURE_DIR) + "/knn_sklearn.json";
  std::ifstream in(path);
  if (!in) {
    ADD_FAILURE() << "cannot open fixture " << path;
    return {};
  }
  const nlohmann::json j = nlohmann::json::parse(in);
  SklearnFixture f;
  f.dim = j.at("dim").get<std::size_t>();
  f.num_classes = j.at("num_classes").get<std::size_t>();
  for (const auto& row : j.at("train_features")) {
    EXPECT_EQ(row.size(), f.dim);
    for (const auto& v : row) f.train_features.push_back(v.get<double>());
  }
  for (const auto& y : j.at("train_labels")) f.train_labels.push_back(y.get<std::int32_t>());
  for (const auto& row : j.at("query_features")) f.queries.push_back(row.get<std::vector<double>>());
  f.cases = j.at("cases");
  return f;
}

TEST(KnnSklearnParity, FixtureIsNonTrivial) {
  const SklearnFixture f = LoadFixture();
  ASSERT_EQ(f.dim, 8U);
  ASSERT_EQ(f.num_classes, 5U);
  EXPECT_EQ(f.train_labels.size(), 120U);
  EXPECT_EQ(f.queries.size(), 60U);
  ASSERT_EQ(f.cases.size(), 6U);
}

TEST(KnnSklearnParity, PredictAndProbaMatchSklearnForEveryK) {
  const SklearnFixture f = LoadFixture();
  ASSERT_FALSE(f.train_labels.empty());
  const KnnModelView view{f.train_features, f.train_labels, f.dim, f.num_classes};
  ASSERT_TRUE(ValidateKnnModel(view).has_value());

  std::size_t compared = 0;
  for (const auto& c : f.cases) {
    const auto k = c.at("k").get<std::size_t>();
    const auto& predict = c.at("predict");
    const auto& proba_ref = c.at("predict_proba");
    ASSERT_EQ(predict.size(), f.queries.size());
    ASSERT_EQ(proba_ref.size(), f.queries.size());
    for (std::size_t q = 0; q < f.queries.size(); ++q) {
      std::array<double, kMaxClasses> proba{};
      const std::int32_t label = KnnPredictProba(view, k, f.queries[q], proba);
      EXPECT_EQ(label, predict[q].get<std::int32_t>()) << "k=" << k << " query=" << q;
      ASSERT_EQ(proba_ref[q].size(), f.num_classes);
      for (std::size_t cls = 0; cls < f.num_classes; ++cls) {
        EXPECT_NEAR(proba[cls], proba_ref[q][cls].get<double>(), kProbaTolerance)
            << "k=" << k << " query=" << q << " class=" << cls;
      }
      ++compared;
    }
  }
  EXPECT_EQ(compared, 6U * 60U);
}

// Training set in 2-D (row: point -> class):
//   0: (0, 0) -> 0      1: (3, 0) -> 1      2: (0, 4) -> 1      3: (1, 1) -> 0
// Query x = (1, 0). Squared distances:
//   row 0: 1^2 + 0^2 = 1      row 1: 2^2 + 0^2 = 4
//   row 2: 1^2 + 4^2 = 17     row 3: 0^2 + 1^2 = 1
// Neighbour order by (distance, row): 0 (1), 3 (1), 1 (4), 2 (17).
//   k = 1: {0}        votes 0:1 1:0 -> class 0, proba (1, 0)
//   k = 3: {0, 3, 1}  votes 0:2 1:1 -> class 0, proba (2/3, 1/3)
//   k = 4: all        votes 0:2 1:2 -> tie, smallest index -> class 0, proba (1/2, 1/2)
// Query x = (3, 3). Squared distances: row 0: 18, row 1: 9, row 2: 10, row 3: 8.
//   k = 3: {3, 1, 2}  votes 0:1 1:2 -> class 1, proba (1/3, 2/3)
TEST(KnnHandComputed, FourPointsInTwoDimensions) {
  const std::vector<double> features = {0, 0, 3, 0, 0, 4, 1, 1};
  const std::vector<std::int32_t> labels = {0, 1, 1, 0};
  const KnnModelView view{features, labels, 2, 2};
  ASSERT_TRUE(ValidateKnnModel(view).has_value());

  std::array<Neighbour, 4> nn{};
  const std::array<double, 2> x1 = {1, 0};
  KNearest(view, 4, x1, nn);
  EXPECT_EQ(nn[0].row, 0U);
  EXPECT_EQ(nn[1].row, 3U);
  EXPECT_EQ(nn[2].row, 1U);
  EXPECT_EQ(nn[3].row, 2U);
  EXPECT_DOUBLE_EQ(nn[0].squared_distance, 1.0);
  EXPECT_DOUBLE_EQ(nn[1].squared_distance, 1.0);
  EXPECT_DOUBLE_EQ(nn[2].squared_distance, 4.0);
  EXPECT_DOUBLE_EQ(nn[3].squared_distance, 17.0);

  std::array<double, 2> proba{};
  EXPECT_EQ(KnnPredictProba(view, 1, x1, proba), 0);
  EXPECT_DOUBLE_EQ(proba[0], 1.0);
  EXPECT_DOUBLE_EQ(proba[1], 0.0);
  EXPECT_EQ(KnnPredictProba(view, 3, x1, proba), 0);
  EXPECT_DOUBLE_EQ(proba[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(proba[1], 1.0 / 3.0);
  EXPECT_EQ(KnnPredictProba(view, 4, x1, proba), 0);
  EXPECT_DOUBLE_EQ(proba[0], 0.5);
  EXPECT_DOUBLE_EQ(proba[1], 0.5);

  const std::array<double, 2> x2 = {3, 3};
  EXPECT_EQ(KnnPredictProba(view, 3, x2, proba), 1);
  EXPECT_DOUBLE_EQ(proba[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(proba[1], 2.0 / 3.0);
}

// Equal distances: the earlier training row is the nearer neighbour. Class-vote ties: the
// smallest class index wins, whatever the order of the rows.
TEST(KnnTieBreaking, EqualDistancesGoToEarlierRowAndVoteTiesToSmallestClass) {
  // 1-D, query at 0. Rows 0..3 at -1, +1, -1, +1 (all at distance 1), row 4 at 5.
  const std::vector<double> features = {-1, 1, -1, 1, 5};
  const std::vector<std::int32_t> labels = {2, 1, 0, 1, 0};
  const KnnModelView view{features, labels, 1, 3};
  const std::array<double, 1> x = {0};

  std::array<Neighbour, 4> nn{};
  KNearest(view, 4, x, nn);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(nn[i].row, i) << "position " << i;

  std::array<double, 3> proba{};
  // k = 1: of the four equally near rows, row 0 (class 2) is taken.
  EXPECT_EQ(KnnPredictProba(view, 1, x, proba), 2);
  EXPECT_DOUBLE_EQ(proba[2], 1.0);
  // k = 2: rows 0 and 1 -> one vote each for classes 2 and 1 -> smallest index, class 1.
  EXPECT_EQ(KnnPredictProba(view, 2, x, proba), 1);
  EXPECT_DOUBLE_EQ(proba[0], 0.0);
  EXPECT_DOUBLE_EQ(proba[1], 0.5);
  EXPECT_DOUBLE_EQ(proba[2], 0.5);
  // k = 3: rows 0, 1, 2 -> classes 2, 1, 0, a three-way tie -> class 0.
  EXPECT_EQ(KnnPredictProba(view, 3, x, proba), 0);
  for (std::size_t c = 0; c < 3; ++c) EXPECT_DOUBLE_EQ(proba[c], 1.0 / 3.0);

  // The same tie with the rows reversed: the later rows are now first, the vote tie still goes
  // to the smallest class index, not to the first row's class.
  const std::vector<double> reversed_features = {1, -1, 1, -1, 5};
  const std::vector<std::int32_t> reversed_labels = {1, 2, 1, 0, 0};
  const KnnModelView reversed{reversed_features, reversed_labels, 1, 3};
  EXPECT_EQ(KnnPredictProba(reversed, 2, x, proba), 1);  // rows 0, 1: classes 1, 2
  EXPECT_EQ(KnnPredictProba(reversed, 1, x, proba), 1);  // row 0
}

}  // namespace
}  // namespace underfoot::models

namespace underfoot::models {
namespace {

// The float32 model path (the Cortex-M4F's, and half the memory traffic on a host) gives
// scikit-learn's float64 predictions on the fixture too: its neighbour-boundary gaps (>= 4.6e-5)
// are far above float32 rounding of these distances.
TEST(KnnSklearnParity, Float32ModelGivesTheSamePredictions) {
  const SklearnFixture f = LoadFixture();
  ASSERT_FALSE(f.train_labels.empty());
  const std::vector<float> features(f.train_features.begin(), f.train_features.end());
  const KnnModelViewF32 view{features, f.train_labels, f.dim, f.num_classes};
  ASSERT_TRUE(ValidateKnnModel(view).has_value());
  std::size_t compared = 0;
  for (const auto& c : f.cases) {
    const auto k = c.at("k").get<std::size_t>();
    for (std::size_t q = 0; q < f.queries.size(); ++q) {
      const std::vector<float> x(f.queries[q].begin(), f.queries[q].end());
      std::array<double, kMaxClasses> proba{};
      EXPECT_EQ(KnnPredictProba(view, k, x, proba), c.at("predict")[q].get<std::int32_t>())
          << "k=" << k << " query=" << q;
      for (std::size_t cls = 0; cls < f.num_classes; ++cls) {
        EXPECT_NEAR(proba[cls], c.at("predict_proba")[q][cls].get<double>(), kProbaTolerance);
      }
      ++compared;
    }
  }
  EXPECT_EQ(compared, 6U * 60U);
}

// The blocked kernel (four rows at a time, shuffled reduction) sums in exactly the order of the
// single-row kernel: bit-identical distances for every dim, including scalar tails.
template <class T>
void ExpectBlockedEqualsSingle() {
  core::SplitMix64 rng(11);
  for (std::size_t dim = 1; dim <= 41; ++dim) {
    std::vector<T> rows(4 * dim), x(dim);
    for (auto& v : rows) v = static_cast<T>(1000.0 * rng.Uniform() - 300.0);
    for (auto& v : x) v = static_cast<T>(1000.0 * rng.Uniform() - 300.0);
    T blocked[4];
    SquaredDistance4<T>(rows.data(), dim, x.data(), dim, blocked);
    for (std::size_t r = 0; r < 4; ++r) {
      const T single = SquaredDistance<T>(rows.data() + r * dim, x.data(), dim);
      EXPECT_EQ(blocked[r], single) << "dim " << dim << " row " << r;
      long double exact = 0;
      for (std::size_t j = 0; j < dim; ++j) {
        const long double d = static_cast<long double>(rows[r * dim + j]) - x[j];
        exact += d * d;
      }
      EXPECT_NEAR(static_cast<double>(single), static_cast<double>(exact), 1e-5 * static_cast<double>(exact) + 1e-9);
    }
  }
}

TEST(KnnKernels, BlockedDistanceEqualsSingleRowBitForBitDouble) { ExpectBlockedEqualsSingle<double>(); }
TEST(KnnKernels, BlockedDistanceEqualsSingleRowBitForBitFloat) { ExpectBlockedEqualsSingle<float>(); }

// The hand-computed case above, through the float32 path (all values exact in float).
TEST(KnnHandComputed, FourPointsInTwoDimensionsFloat) {
  const std::vector<float> features = {0, 0, 3, 0, 0, 4, 1, 1};
  const std::vector<std::int32_t> labels = {0, 1, 1, 0};
  const KnnModelViewF32 view{features, labels, 2, 2};
  std::array<BasicNeighbour<float>, 4> nn{};
  const std::array<float, 2> x1 = {1, 0};
  KNearest(view, 4, x1, nn);
  EXPECT_EQ(nn[0].row, 0U);
  EXPECT_EQ(nn[1].row, 3U);
  EXPECT_EQ(nn[2].row, 1U);
  EXPECT_EQ(nn[3].row, 2U);
  EXPECT_EQ(nn[3].squared_distance, 17.0F);
  std::array<double, 2> proba{};
  const std::array<float, 2> x2 = {3, 3};
  EXPECT_EQ(KnnPredictProba(view, 3, x2, proba), 1);
  EXPECT_DOUBLE_EQ(proba[1], 2.0 / 3.0);
}

}  // namespace
}  // namespace underfoot::models

namespace underfoot::models {
namespace {

// KNearest (blocked, with its dim-specialised paths for 20 and 40) against a plain reference:
// every distance by the single-row kernel, then a stable sort by (distance, row).
template <class T>
void ExpectKNearestMatchesReference(std::size_t dim, std::size_t rows, std::size_t k) {
  core::SplitMix64 rng(dim * 131 + rows);
  std::vector<T> features(rows * dim), x(dim);
  std::vector<std::int32_t> labels(rows);
  for (auto& v : features) v = static_cast<T>(600.0 * rng.Uniform());
  for (auto& v : x) v = static_cast<T>(600.0 * rng.Uniform());
  for (auto& y : labels) y = static_cast<std::int32_t>(rng.UniformIndex(5));
  // A duplicated row makes an exact tie: the earlier row must come first.
  std::copy(features.begin(), features.begin() + static_cast<std::ptrdiff_t>(dim),
            features.begin() + static_cast<std::ptrdiff_t>((rows - 1) * dim));
  const BasicKnnModelView<T> view{features, labels, dim, 5};
  std::vector<BasicNeighbour<T>> want(rows);
  for (std::size_t r = 0; r < rows; ++r) want[r] = {SquaredDistance<T>(features.data() + r * dim, x.data(), dim), r};
  std::stable_sort(want.begin(), want.end(),
                   [](const auto& a, const auto& b) { return a.squared_distance < b.squared_distance; });
  std::vector<BasicNeighbour<T>> got(k);
  KNearest(view, k, x, got);
  for (std::size_t i = 0; i < k; ++i) {
    EXPECT_EQ(got[i].row, want[i].row) << "dim " << dim << " rank " << i;
    EXPECT_EQ(got[i].squared_distance, want[i].squared_distance) << "dim " << dim << " rank " << i;
  }
}

TEST(KnnKernels, KNearestMatchesPlainReferenceForSpecialisedAndGenericDims) {
  for (const std::size_t dim : {20U, 40U, 7U, 33U}) {
    for (const std::size_t rows : {5U, 750U, 1001U}) {
      ExpectKNearestMatchesReference<double>(dim, rows, 5);
      ExpectKNearestMatchesReference<float>(dim, rows, 5);
    }
  }
}

TEST(KnnKernels, DuplicateRowTieKeepsTheEarlierRow) {
  // Row 0 and the last row are identical: with the query equal to them, row 0 ranks first.
  const std::vector<double> features = {1, 2, 9, 9, 5, 5, 1, 2};
  const std::vector<std::int32_t> labels = {1, 0, 0, 0};
  const KnnModelView view{features, labels, 2, 2};
  std::array<Neighbour, 2> nn{};
  const std::array<double, 2> x = {1, 2};
  KNearest(view, 2, x, nn);
  EXPECT_EQ(nn[0].row, 0U);
  EXPECT_EQ(nn[1].row, 3U);
}

}  // namespace
}  // namespace underfoot::models

#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models {
namespace {

// A constant training column must standardise to exactly 0 with scale 1 (sklearn's
// StandardScaler): its computed mean is not exactly the constant, and a scale of ~1e-15 would turn
// a query's different value in that column into a z-score of ~1e13 that swamps every distance.
TEST(KnnClassifierStandardisation, ConstantColumnDoesNotSwampTheDistances) {
  std::vector<double> X;
  std::vector<std::int32_t> y;
  for (int i = 0; i < 120; ++i) {
    X.push_back(i < 60 ? 0.1 * i : 10.0 + 0.1 * i);
    X.push_back(3.7);
    y.push_back(i < 60 ? 0 : 1);
  }
  train::KnnClassifier knn(train::KnnParams{.k = 1, .standardize = true});
  knn.Fit(X, 120, 2, y, 2);
  EXPECT_EQ(knn.scale()[1], 1.0);
  EXPECT_EQ(knn.mean()[1], 3.7);
  EXPECT_EQ(knn.Predict(std::array<double, 2>{0.5, 9.0}), 0);
  EXPECT_EQ(knn.Predict(std::array<double, 2>{17.0, -4.0}), 1);
}

// The microcontroller's distance (plain loops over lanes) is bit for bit the vector one, for
// every length around the lane boundaries, in float and double.
template <class T>
void CheckLaneLoops() {
  core::SplitMix64 rng(5);
  for (std::size_t dim = 1; dim <= 70; ++dim) {
    std::vector<T> a(dim), b(dim);
    for (std::size_t trial = 0; trial < 20; ++trial) {
      for (std::size_t j = 0; j < dim; ++j) {
        a[j] = static_cast<T>(rng.Uniform() * 1000.0 - 500.0);
        b[j] = static_cast<T>(rng.Uniform() * 1000.0 - 500.0);
      }
      ASSERT_EQ(detail::SquaredDistanceLaneLoops<T>(a.data(), b.data(), dim),
                SquaredDistance<T>(a.data(), b.data(), dim))
          << "dim " << dim;
    }
  }
}
TEST(KnnDistance, LaneLoopsAreBitIdenticalToTheVectorKernelFloat) { CheckLaneLoops<float>(); }
TEST(KnnDistance, LaneLoopsAreBitIdenticalToTheVectorKernelDouble) { CheckLaneLoops<double>(); }

}  // namespace
}  // namespace underfoot::models
