// Greedy choice of identification directions (models/surface_identification.hpp) against a brute
// force written independently here with FitHarmonicSurfaceModel on gathered samples.
#include "underfoot/models/surface_identification.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace underfoot::models {
namespace {

constexpr std::array<double, 3> kTruth = {2.0, 0.10, 0.08};

double Truth(double alpha) {
  HarmonicSurfaceModel m;
  m.amplitude = kTruth;
  return m.Evaluate(alpha);
}

// 15 samples per direction bin (0.5 s at 30 Hz), alpha jittered by up to 1 degree (the MAPE
// compares bin means with the model at the bin centre, so jitter alone gives ~0.04 %); K_e = truth
// times (1 + bias_b + noise), bias and noise from a fixed LCG (deterministic, no library RNG).
struct Samples {
  std::vector<double> alpha, ke;
};
Samples Gather(double bias_scale, double noise_scale, double jitter_degrees = 1.0) {
  Samples s;
  std::uint64_t state = 12345;
  const auto uniform = [&] {  // in [-1, 1)
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state >> 11) / static_cast<double>(1ULL << 52) - 1.0;
  };
  for (std::size_t b = 0; b < kDirectionBins; ++b) {
    const double bias = bias_scale * uniform();
    for (int i = 0; i < 15; ++i) {
      const double a = 5.0 * static_cast<double>(b) + jitter_degrees * uniform();
      s.alpha.push_back(a);
      s.ke.push_back(Truth(a) * (1.0 + bias + noise_scale * uniform()));
    }
  }
  return s;
}

// MAPE against the reference's per-bin means, computed here from scratch.
double BruteMape(const HarmonicSurfaceModel& m, const Samples& ref) {
  std::array<double, kDirectionBins> sum{};
  std::array<int, kDirectionBins> n{};
  for (std::size_t i = 0; i < ref.alpha.size(); ++i) {
    const auto b = static_cast<std::size_t>(std::lround(WrapDegrees(ref.alpha[i]) / 5.0)) % kDirectionBins;
    sum[b] += ref.ke[i];
    ++n[b];
  }
  double e = 0;
  int bins = 0;
  for (std::size_t b = 0; b < kDirectionBins; ++b) {
    if (n[b] == 0) continue;
    const double mean = sum[b] / n[b];
    e += std::fabs(mean - m.Evaluate(5.0 * static_cast<double>(b))) / mean;
    ++bins;
  }
  return 100.0 * e / bins;
}

HarmonicSurfaceModel FitOn(const Samples& id, const std::vector<std::size_t>& bins) {
  std::vector<double> a, k;
  for (std::size_t i = 0; i < id.alpha.size(); ++i)
    for (const auto b : bins)
      if (DirectionBin(id.alpha[i]) == b) a.push_back(id.alpha[i]), k.push_back(id.ke[i]);
  auto m = FitHarmonicSurfaceModel(a, k);
  return m ? *m : HarmonicSurfaceModel{};
}

TEST(SurfaceIdentification, NoiseFreeSamplesGiveTheModelExactly) {
  const auto s = Gather(0.0, 0.0, 0.0);
  std::array<IdentificationStep, 8> steps{};
  const auto n = SelectIdentificationDirections(s.alpha, s.ke, s.alpha, s.ke, 9, steps);
  ASSERT_TRUE(n.has_value()) << n.error().message;
  ASSERT_EQ(*n, 7U);
  for (std::size_t k = 0; k < *n; ++k) {
    EXPECT_EQ(steps[k].num_directions, k + 3);
    std::size_t chosen = 0;
    for (const bool c : steps[k].chosen) chosen += c;
    EXPECT_EQ(chosen, k + 3);
    EXPECT_LT(steps[k].mape_percent, 1e-9);
    for (std::size_t j = 0; j < 3; ++j) EXPECT_NEAR(steps[k].model.amplitude[j], kTruth[j], 1e-9);
  }
}

TEST(SurfaceIdentification, GreedyChoiceMatchesABruteForce) {
  const auto id = Gather(0.03, 0.05);  // what the robot measures while identifying
  const auto ref = Gather(0.0, 0.0);   // the fully measured surface
  std::array<IdentificationStep, 3> steps{};
  const auto n = SelectIdentificationDirections(id.alpha, id.ke, ref.alpha, ref.ke, 5, steps);
  ASSERT_TRUE(n.has_value()) << n.error().message;
  ASSERT_EQ(*n, 3U);
  // Best triple by brute force over every triple of bins.
  double best = std::numeric_limits<double>::infinity();
  std::vector<std::size_t> best_bins;
  for (std::size_t i = 0; i < kDirectionBins; ++i)
    for (std::size_t j = i + 1; j < kDirectionBins; ++j)
      for (std::size_t k = j + 1; k < kDirectionBins; ++k) {
        if ((j - i) == 36 && (k - j) == 36) continue;  // cannot happen with 72 bins; keeps the loop plain
        std::vector<double> a, y;
        for (std::size_t r = 0; r < id.alpha.size(); ++r) {
          const auto b = DirectionBin(id.alpha[r]);
          if (b == i || b == j || b == k) a.push_back(id.alpha[r]), y.push_back(id.ke[r]);
        }
        const auto m = FitHarmonicSurfaceModel(a, y);
        if (!m) continue;
        const double e = BruteMape(*m, ref);
        if (e < best) best = e, best_bins = {i, j, k};
      }
  ASSERT_EQ(best_bins.size(), 3U);
  for (const auto b : best_bins) EXPECT_TRUE(steps[0].chosen[b]) << b;
  EXPECT_NEAR(steps[0].mape_percent, best, 1e-9);
  // The next step: the single addition with the lowest MAPE.
  double best4 = std::numeric_limits<double>::infinity();
  for (std::size_t c = 0; c < kDirectionBins; ++c) {
    if (steps[0].chosen[c]) continue;
    auto bins = best_bins;
    bins.push_back(c);
    best4 = std::min(best4, BruteMape(FitOn(id, bins), ref));
  }
  EXPECT_NEAR(steps[1].mape_percent, best4, 1e-9);
  EXPECT_GT(steps[0].mape_percent, 0.0);
}

TEST(SurfaceIdentification, RefusesWhatCannotBeIdentified) {
  const auto s = Gather(0.0, 0.01);
  std::array<IdentificationStep, 4> steps{};
  std::vector<double> a(s.alpha.begin(), s.alpha.begin() + 30), k(s.ke.begin(), s.ke.begin() + 30);  // 2 bins
  EXPECT_FALSE(SelectIdentificationDirections(a, k, s.alpha, s.ke, 4, steps).has_value());
  EXPECT_FALSE(SelectIdentificationDirections(s.alpha, s.ke, s.alpha, s.ke, 2, steps).has_value());
  EXPECT_FALSE(SelectIdentificationDirections(s.alpha, s.ke, s.alpha, s.ke, 9, steps).has_value());  // 7 steps > 4
  std::vector<double> bad = s.ke;
  bad[3] = std::nan("");
  EXPECT_FALSE(SelectIdentificationDirections(s.alpha, bad, s.alpha, s.ke, 4, steps).has_value());
}

}  // namespace
}  // namespace underfoot::models
