#include "underfoot/models/descriptor_fusion.hpp"

#include <gtest/gtest.h>

#include <array>
#include <set>
#include <vector>

namespace underfoot::models {
namespace {

std::int32_t Fuse(const std::vector<double>& votes, std::size_t nc, std::uint64_t seed = 1) {
  core::SplitMix64 rng(seed);
  std::vector<double> proba(nc);
  return FuseDescriptorVotes(votes, nc, rng, proba);
}

TEST(DescriptorFusion, ConfirmedClassWinsOverTheMajority) {
  // Three classifiers lean to class 0 (2 of 3 votes), one is sure of class 2 (3 of 3): class 2.
  const double t = 1.0 / 3.0;
  const std::vector<double> votes = {2 * t, t, 0,  //
                                     2 * t, 0, t,  //
                                     2 * t, t, 0,  //
                                     0,     0, 1};
  EXPECT_EQ(Fuse(votes, 3), 2);
}

TEST(DescriptorFusion, MostConfirmationsWin) {
  const std::vector<double> votes = {1,   0,   0,  //
                                     0,   1,   0,  //
                                     0,   1,   0,  //
                                     0.5, 0.5, 0};
  EXPECT_EQ(Fuse(votes, 3), 1);
}

TEST(DescriptorFusion, WithoutConfirmationTheMajorityWins) {
  const double t = 1.0 / 3.0;
  const std::vector<double> votes = {t,     2 * t, 0,  //
                                     0,     2 * t, t,  //
                                     2 * t, t,     0,  //
                                     0,     t,     2 * t};
  EXPECT_EQ(Fuse(votes, 3), 1);  // predictions 1, 1, 0, 2
}

TEST(DescriptorFusion, TiesAreBrokenBySeededRandomChoiceAmongTiedOnly) {
  // Two classifiers sure of class 0, two sure of class 2: a tie between 0 and 2, never 1.
  const std::vector<double> votes = {1, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1};
  std::set<std::int32_t> seen;
  for (std::uint64_t seed = 0; seed < 64; ++seed) seen.insert(Fuse(votes, 3, seed));
  EXPECT_EQ(seen, (std::set<std::int32_t>{0, 2}));
  EXPECT_EQ(Fuse(votes, 3, 5), Fuse(votes, 3, 5));  // deterministic for a seed
}

TEST(DescriptorFusion, FusedProbabilityIsTheMeanVoteShare) {
  core::SplitMix64 rng(1);
  const std::vector<double> votes = {1, 0, 0.5, 0.5};
  std::array<double, 2> proba{};
  FuseDescriptorVotes(votes, 2, rng, proba);
  EXPECT_DOUBLE_EQ(proba[0], 0.75);
  EXPECT_DOUBLE_EQ(proba[1], 0.25);
}

}  // namespace
}  // namespace underfoot::models
