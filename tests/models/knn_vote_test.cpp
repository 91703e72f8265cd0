// The kNN vote over column groups (classifier.hpp, KnnVoteClassifier): per group a kNN on that
// group's columns, fused by the foot-force method's rule (descriptor_fusion.hpp).
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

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

}  // namespace
}  // namespace underfoot::models::train
