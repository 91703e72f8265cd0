// The kNN vote over column groups (classifier.hpp, KnnVoteClassifier): per group a kNN on that
// group's columns, fused by the foot-force method's rule (descriptor_fusion.hpp).
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

#include "underfoot/core/random.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/train/classifier.hpp"

namespace underfoot::models::train {
namespace {

// Four columns in two groups: columns 0, 1 separate the classes one way, columns 2, 3 another.
// Rows (class): group 0 values, group 1 values.
//   r0 (0): (0, 0), (0, 0)      r1 (0): (0, 1), (9, 9)
//   r2 (1): (9, 9), (0, 1)      r3 (1): (9, 8), (9, 8)
//   r4 (2): (5, 5), (5, 5)
const std::vector<double> kX = {0, 0, 0, 0, 0, 1, 9, 9, 9, 9, 0, 1, 9, 8, 9, 8, 5, 5, 5, 5};
const std::vector<std::int32_t> kY = {0, 0, 1, 1, 2};

std::unique_ptr<KnnVoteClassifier> Fitted(std::size_t k) {
  auto c = std::make_unique<KnnVoteClassifier>(
      KnnVoteParams{.k = k, .standardize = false, .vote_by = "given", .groups = {0, 0, 1, 1}});
  c->Fit(kX, 5, 4, kY, 3);
  return c;
}

TEST(KnnVote, EachGroupVotesOnItsColumnsAndTheRuleFuses) {
  const auto c = Fitted(1);
  ASSERT_EQ(c->group_columns().size(), 2U);
  EXPECT_EQ(c->group_columns()[1], (std::vector<std::size_t>{2, 3}));
  std::vector<double> p(3);
  // Query (0, 0.2 | 9, 8.9): group 0's nearest row is r0 (class 0), group 1's is r1 (9, 9), class 0:
  // both confirm class 0 (k = 1: a vote share of 1 is a confirmation).
  EXPECT_EQ(c->PredictProba(std::vector<double>{0, 0.2, 9, 8.9}, p), 0);
  EXPECT_EQ(p, (std::vector<double>{1.0, 0.0, 0.0}));
  // Query (9, 8.9 | 0, 0.2): group 0 -> r2 (9, 9), class 1; group 1 -> r0 (0, 0), class 0. One
  // confirmation each: tied, then the most predicted (one each): tied; the seeded draw picks one of
  // {0, 1}, never 2, and the mean shares are (0.5, 0.5, 0).
  const std::int32_t tied = c->PredictProba(std::vector<double>{9, 8.9, 0, 0.2}, p);
  EXPECT_TRUE(tied == 0 || tied == 1) << tied;
  EXPECT_EQ(p, (std::vector<double>{0.5, 0.5, 0.0}));
  // The same row gets the same label every time, whatever was asked in between.
  for (int i = 0; i < 5; ++i) {
    (void)c->PredictProba(std::vector<double>{5, 5, 5, 5}, p);
    EXPECT_EQ(c->PredictProba(std::vector<double>{9, 8.9, 0, 0.2}, p), tied);
  }
}

TEST(KnnVote, AConfirmedClassBeatsTheMajorityOfVoteShares) {
  // k = 3, three groups of one column each; training values per column:
  //   rows of class 0 at 0, 0, 0; of class 1 at 10, 10, 10 in every column.
  // A query at (0, 6, 6): group 0's three neighbours are all class 0 (confirmed); groups 1 and 2
  // see 10, 10, 10 nearest (|6 - 10| < |6 - 0|): class 1 confirmed twice. Rule step (1): the class
  // confirmed by the most groups, class 1, although class 0 has one full share.
  const std::vector<double> x = {0, 0, 0, 0, 0, 0, 0, 0, 0, 10, 10, 10, 10, 10, 10, 10, 10, 10};
  const std::vector<std::int32_t> y = {0, 0, 0, 1, 1, 1};
  KnnVoteClassifier c(KnnVoteParams{.k = 3, .standardize = false, .vote_by = "given", .groups = {0, 1, 2}});
  c.Fit(x, 6, 3, y, 2);
  std::vector<double> p(2);
  EXPECT_EQ(c.PredictProba(std::vector<double>{0, 6, 6}, p), 1);
  EXPECT_DOUBLE_EQ(p[0], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(p[1], 2.0 / 3.0);
}

TEST(KnnVote, MeanSharesAreTheGroupsKnnSharesAndNoGroupsIsOnePlainKnn) {
  const auto c = Fitted(3);
  // Group g's kNN alone, on its two columns.
  std::vector<double> xs[2];
  for (std::size_t r = 0; r < 5; ++r) {
    for (int g = 0; g < 2; ++g) {
      xs[g].push_back(kX[r * 4 + 2 * g]);
      xs[g].push_back(kX[r * 4 + 2 * g + 1]);
    }
  }
  const std::vector<double> q = {1, 2, 7, 6};
  std::vector<double> want(3, 0.0), share(3), got(3);
  for (int g = 0; g < 2; ++g) {
    KnnClassifier knn(KnnParams{.k = 3, .standardize = false});
    knn.Fit(xs[g], 5, 2, kY, 3);
    (void)knn.PredictProba(std::span<const double>(q.data() + 2 * g, 2), share);
    for (int k = 0; k < 3; ++k) want[k] += share[k] / 2.0;
  }
  (void)c->PredictProba(q, got);
  EXPECT_EQ(got, want);
  // Without groups: one group of all columns, the plain kNN's shares.
  KnnVoteClassifier one(KnnVoteParams{.k = 3, .standardize = false, .vote_by = "given", .groups = {}});
  one.Fit(kX, 5, 4, kY, 3);
  KnnClassifier plain(KnnParams{.k = 3, .standardize = false});
  plain.Fit(kX, 5, 4, kY, 3);
  std::vector<double> a(3), b(3);
  (void)one.PredictProba(q, a);
  (void)plain.PredictProba(q, b);
  EXPECT_EQ(a, b);
}

TEST(KnnVote, GroupsThatDoNotFitTheColumnsAreRefusedByName) {
  const auto message = [](std::vector<std::size_t> groups) {
    KnnVoteClassifier c(KnnVoteParams{.k = 1, .vote_by = "given", .groups = std::move(groups)});
    try {
      c.Fit(kX, 5, 4, kY, 3);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(message({0, 0, 1}), "KnnVoteClassifier::Fit: groups has 3 entries for 4 feature columns");
  EXPECT_EQ(message({0, 0, 2, 2}),
            "KnnVoteClassifier::Fit: group 1 holds no column (groups are numbered 0..2 without gaps)");
  EXPECT_EQ(message({0, 0, 1, 64}), "KnnVoteClassifier::Fit: groups[3] = 64 is not below kMaxVoteGroups = 64");
}

// precision = "float" (kKnnPrecisions): the rows rounded once to float32, the standardised query
// too, distances in float32.
TEST(KnnPrecision, FloatRoundsRowsAndQueryOnceAndChangesTheNeighbourWhereFloatCannotTellThemApart) {
  // One column: r0 = 1 (class 0), r1 = 1 + 2^-30 (class 1), which rounds to 1.0f. The query
  // 1 + 2^-30 is r1 exactly in double (class 1); in float it is 1.0f, at distance 0 from both rows,
  // and the tie goes to the earlier row (class 0).
  const double eps = 1.0 / (1 << 30);
  const std::vector<double> x = {1.0, 1.0 + eps};
  const std::vector<std::int32_t> y = {0, 1};
  KnnClassifier dbl(KnnParams{.k = 1, .standardize = false});
  KnnClassifier flt(KnnParams{.k = 1, .standardize = false, .precision = "float"});
  dbl.Fit(x, 2, 1, y, 2);
  flt.Fit(x, 2, 1, y, 2);
  EXPECT_TRUE(dbl.rows_f32().empty());
  EXPECT_EQ(flt.rows_f32(), (std::vector<float>{1.0F, 1.0F}));
  std::vector<double> p(2);
  EXPECT_EQ(dbl.PredictProba(std::vector<double>{1.0 + eps}, p), 1);
  EXPECT_EQ(flt.PredictProba(std::vector<double>{1.0 + eps}, p), 0);
  EXPECT_EQ(p, (std::vector<double>{1.0, 0.0}));
  // The model file keeps the precision: the loaded model answers as the fitted one.
  const auto loaded = KnnClassifier::FromJson(flt.ToJson());
  EXPECT_EQ(std::get<KnnParams>(loaded->Spec()).precision, "float");
  EXPECT_EQ(loaded->rows_f32(), flt.rows_f32());
  EXPECT_EQ(loaded->PredictProba(std::vector<double>{1.0 + eps}, p), 0);
}

TEST(KnnPrecision, FloatAnswersAreTheFloat32KernelOnTheRoundedRowsAndStandardisedQuery) {
  core::SplitMix64 rng(7);
  const std::size_t rows = 120, dim = 9, classes = 4;
  std::vector<double> x(rows * dim);
  std::vector<std::int32_t> y(rows);
  for (std::size_t r = 0; r < rows; ++r) {
    y[r] = static_cast<std::int32_t>(r % classes);
    for (std::size_t j = 0; j < dim; ++j) x[r * dim + j] = 100.0 * rng.Uniform() + 3.0 * static_cast<double>(y[r] * j);
  }
  KnnClassifier flt(KnnParams{.k = 5, .standardize = true, .precision = "float"});
  flt.Fit(x, rows, dim, y, classes);
  ASSERT_EQ(flt.rows_f32().size(), rows * dim);
  for (std::size_t i = 0; i < rows * dim; ++i)
    ASSERT_EQ(flt.rows_f32()[i], static_cast<float>(flt.set().features()[i]));
  const KnnModelViewF32 view{flt.rows_f32(), flt.set().labels(), dim, classes};
  std::vector<double> got(classes), want(classes), q(dim);
  std::vector<float> zf(dim);
  for (int t = 0; t < 50; ++t) {
    for (std::size_t j = 0; j < dim; ++j) {
      q[j] = 100.0 * rng.Uniform() + 10.0 * static_cast<double>(t % 3);
      zf[j] = static_cast<float>((q[j] - flt.mean()[j]) / flt.scale()[j]);
    }
    const std::int32_t a = flt.PredictProba(q, got);
    const std::int32_t b = KnnPredictProba<float, double>(view, 5, zf, want);
    EXPECT_EQ(a, b);
    EXPECT_EQ(got, want);
  }
  // The vote in float: each group's shares are its float kNN's.
  KnnVoteClassifier vote(KnnVoteParams{
      .k = 5, .standardize = false, .vote_by = "given", .groups = {0, 0, 0, 1, 1, 1, 2, 2, 2}, .precision = "float"});
  vote.Fit(x, rows, dim, y, classes);
  ASSERT_EQ(vote.sets_f32().size(), 3U);
  std::vector<double> mean(classes, 0.0), share(classes);
  for (std::size_t g = 0; g < 3; ++g) {
    std::vector<double> xg;
    for (std::size_t r = 0; r < rows; ++r)
      for (std::size_t j = 0; j < 3; ++j) xg.push_back(x[r * dim + 3 * g + j]);
    KnnClassifier one(KnnParams{.k = 5, .standardize = false, .precision = "float"});
    one.Fit(xg, rows, 3, y, classes);
    (void)one.PredictProba(std::span<const double>(q.data() + 3 * g, 3), share);
    for (std::size_t c = 0; c < classes; ++c) mean[c] += share[c] / 3.0;
  }
  (void)vote.PredictProba(q, got);
  EXPECT_EQ(got, mean);
  const auto loaded = KnnVoteClassifier::FromJson(vote.ToJson());
  std::vector<double> again(classes);
  EXPECT_EQ(loaded->PredictProba(q, again), vote.PredictProba(q, got));
  EXPECT_EQ(again, got);
}

// references = "class_means": one mean pattern per class (the foot-force method's references).
TEST(KnnReferences, ClassMeansKeepOnePatternPerClassAndBoundK) {
  // Class means of kX: class 0 (r0, r1) = (0, 0.5, 4.5, 4.5), class 1 (r2, r3) = (9, 8.5, 4.5, 4.5),
  // class 2 (r4) = (5, 5, 5, 5).
  KnnClassifier knn(KnnParams{.k = 1, .standardize = false, .references = "class_means"});
  knn.Fit(kX, 5, 4, kY, 3);
  EXPECT_EQ(knn.set().features(), (std::vector<double>{0, 0.5, 4.5, 4.5, 9, 8.5, 4.5, 4.5, 5, 5, 5, 5}));
  EXPECT_EQ(knn.set().labels(), (std::vector<std::int32_t>{0, 1, 2}));
  std::vector<double> p(3);
  // (1, 1, 4, 4): squared distances 1.75 (class 0), 121 (class 1), 34 (class 2).
  EXPECT_EQ(knn.PredictProba(std::vector<double>{1, 1, 4, 4}, p), 0);
  const auto loaded = KnnClassifier::FromJson(knn.ToJson());
  EXPECT_EQ(loaded->set().features(), knn.set().features());
  EXPECT_EQ(std::get<KnnParams>(loaded->Spec()).references, "class_means");
  // k above the number of class means, and a class without rows, are refused by name.
  KnnClassifier k4(KnnParams{.k = 4, .standardize = false, .references = "class_means"});
  EXPECT_THROW(
      {
        try {
          k4.Fit(kX, 5, 4, kY, 3);
        } catch (const std::invalid_argument& e) {
          EXPECT_STREQ(e.what(),
                       "KnnClassifier::Fit: k = 4 must be at most the 3 class means (references = \"class_means\")");
          throw;
        }
      },
      std::invalid_argument);
  KnnClassifier empty_class(KnnParams{.k = 1, .standardize = false, .references = "class_means"});
  EXPECT_THROW(empty_class.Fit(kX, 5, 4, kY, 4), std::invalid_argument);

  // The vote over groups {0, 0, 1, 1}: group 0's means (0, 0.5), (9, 8.5), (5, 5); group 1's
  // (4.5, 4.5), (4.5, 4.5), (5, 5).
  KnnVoteClassifier vote(KnnVoteParams{
      .k = 1, .standardize = false, .vote_by = "given", .groups = {0, 0, 1, 1}, .references = "class_means"});
  vote.Fit(kX, 5, 4, kY, 3);
  ASSERT_EQ(vote.sets().size(), 2U);
  EXPECT_EQ(vote.sets()[0].features(), (std::vector<double>{0, 0.5, 9, 8.5, 5, 5}));
  EXPECT_EQ(vote.sets()[1].features(), (std::vector<double>{4.5, 4.5, 4.5, 4.5, 5, 5}));
  // (0, 0, 4.5, 4.5): group 0 -> class 0; group 1 is at distance 0 from classes 0 and 1, the tie
  // goes to the earlier row, class 0: confirmed twice.
  EXPECT_EQ(vote.PredictProba(std::vector<double>{0, 0, 4.5, 4.5}, p), 0);
  EXPECT_EQ(p, (std::vector<double>{1.0, 0.0, 0.0}));
  // (9, 9, 5, 5): group 0 -> class 1, group 1 -> class 2: one confirmation each, one prediction
  // each, the draw picks 1 or 2.
  const std::int32_t drawn = vote.PredictProba(std::vector<double>{9, 9, 5, 5}, p);
  EXPECT_TRUE(drawn == 1 || drawn == 2) << drawn;
  EXPECT_EQ(p, (std::vector<double>{0.0, 0.5, 0.5}));
  const auto vote_loaded = KnnVoteClassifier::FromJson(vote.ToJson());
  EXPECT_EQ(vote_loaded->sets()[0].features(), vote.sets()[0].features());
  EXPECT_EQ(vote_loaded->PredictProba(std::vector<double>{9, 9, 5, 5}, p), drawn);
}

}  // namespace
}  // namespace underfoot::models::train
