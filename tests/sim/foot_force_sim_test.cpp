#include "underfoot/sim/foot_force_sim.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using underfoot::sim::FootForceSimConfig;
using underfoot::sim::FootForceWalk;
using underfoot::sim::SimulateFootForceWalk;

constexpr double kOn = 150.0;
constexpr double kOff = 80.0;
constexpr int kSurfaceCount = 5;

std::vector<double> Left(const FootForceWalk& w) {
  std::vector<double> x;
  for (const auto& s : w.samples) x.push_back(s.left);
  return x;
}

std::vector<double> Right(const FootForceWalk& w) {
  std::vector<double> x;
  for (const auto& s : w.samples) x.push_back(s.right);
  return x;
}

// Upward crossings of kOn after the signal has been at or below kOff (the segmenter's trigger).
std::vector<std::size_t> Onsets(const std::vector<double>& x) {
  std::vector<std::size_t> onsets;
  bool armed = false;
  bool contact = false;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!contact && armed && x[i] >= kOn) {
      contact = true;
      onsets.push_back(i);
    } else if (contact && x[i] <= kOff) {
      contact = false;
    }
    if (!armed && x[i] <= kOff) armed = true;
  }
  return onsets;
}

// Per-stride maximum of the left foot over the steady strides.
std::vector<double> StridePeaks(const FootForceWalk& w, int warmup) {
  const auto x = Left(w);
  const auto on = Onsets(x);
  std::vector<double> peaks;
  for (std::size_t k = static_cast<std::size_t>(warmup); k + 1 < on.size(); ++k) {
    peaks.push_back(*std::max_element(x.begin() + static_cast<std::ptrdiff_t>(on[k]),
                                      x.begin() + static_cast<std::ptrdiff_t>(on[k + 1])));
  }
  return peaks;
}

double Mean(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

TEST(FootForceSim, SameInputsGiveIdenticalSamples) {
  const FootForceSimConfig config;
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    const auto a = SimulateFootForceWalk(config, surface, 3, 6);
    const auto b = SimulateFootForceWalk(config, surface, 3, 6);
    ASSERT_EQ(a.samples.size(), b.samples.size());
    EXPECT_EQ(a.surface, surface);
    EXPECT_EQ(a.trial, 3);
    for (std::size_t i = 0; i < a.samples.size(); ++i) {
      ASSERT_EQ(a.samples[i].left, b.samples[i].left) << "sample " << i;
      ASSERT_EQ(a.samples[i].right, b.samples[i].right) << "sample " << i;
      ASSERT_EQ(a.samples[i].time_s, b.samples[i].time_s) << "sample " << i;
    }
  }
}

TEST(FootForceSim, DifferentTrialOrSeedGivesDifferentWalk) {
  FootForceSimConfig config;
  const auto base = SimulateFootForceWalk(config, 1, 0, 6);
  const auto other_trial = SimulateFootForceWalk(config, 1, 1, 6);
  config.seed = 2;
  const auto other_seed = SimulateFootForceWalk(config, 1, 0, 6);
  EXPECT_NE(Left(base), Left(other_trial));
  EXPECT_NE(Right(base), Right(other_trial));
  EXPECT_NE(Left(base), Left(other_seed));
}

TEST(FootForceSim, ValuesInAdcRangeAndTimeStepIsSamplePeriod) {
  const FootForceSimConfig config;
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    const auto w = SimulateFootForceWalk(config, surface, 0, 8);
    ASSERT_FALSE(w.samples.empty());
    int max_left = 0;
    for (std::size_t i = 0; i < w.samples.size(); ++i) {
      const auto& s = w.samples[i];
      ASSERT_LE(s.left, 1023);
      ASSERT_LE(s.right, 1023);
      ASSERT_NEAR(s.time_s, static_cast<double>(i) * 0.050, 1e-9);
      max_left = std::max<int>(max_left, s.left);
    }
    EXPECT_GT(max_left, 400) << "surface " << surface << ": stance load hardly visible";
  }
}

TEST(FootForceSim, OtherSampleRateChangesTimeStepAndStrideLength) {
  FootForceSimConfig config;
  config.sample_rate_hz = 50.0;
  const auto w = SimulateFootForceWalk(config, 2, 0, 6);
  ASSERT_GT(w.samples.size(), 2U);
  EXPECT_NEAR(w.samples[1].time_s - w.samples[0].time_s, 0.020, 1e-12);
  const auto on = Onsets(Left(w));
  ASSERT_EQ(on.size(), 3U + 6U + 1U);
  const double spacing = static_cast<double>(on.back() - on[3]) / 6.0;
  EXPECT_NEAR(spacing, 190.0, 0.03 * 190.0);
}

TEST(FootForceSim, SampleCountMatchesStridesWarmupAndTail) {
  const FootForceSimConfig config;  // 3 warm-up strides, 76 samples per stride
  for (int strides : {1, 5, 20}) {
    const auto w = SimulateFootForceWalk(config, 0, 0, strides);
    const double nominal = (3.0 + strides) * 76.0;
    const double n = static_cast<double>(w.samples.size());
    // Lead-in and tail are short (under half a stride each); period jitter is a few percent.
    EXPECT_GT(n, 0.93 * nominal + 5.0) << strides;
    EXPECT_LT(n, 1.07 * nominal + 76.0) << strides;
  }
}

TEST(FootForceSim, LeftOnsetsOnePerStrideSpacedByStridePeriod) {
  const FootForceSimConfig config;
  const int strides = 20;
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    for (int trial = 0; trial < 3; ++trial) {
      const auto w = SimulateFootForceWalk(config, surface, trial, strides);
      const auto on = Onsets(Left(w));
      // Warm-up strides, steady strides and the closing heel strike.
      ASSERT_EQ(on.size(), static_cast<std::size_t>(config.warmup_strides + strides + 1))
          << "surface " << surface << " trial " << trial;
      const auto first = static_cast<std::size_t>(config.warmup_strides);
      const double spacing = static_cast<double>(on.back() - on[first]) / strides;
      EXPECT_NEAR(spacing, 76.0, 0.03 * 76.0) << "surface " << surface << " trial " << trial;
      // The closing strike is inside the recording, with some tail after it.
      EXPECT_LT(on.back() + 3, w.samples.size());
    }
  }
}

TEST(FootForceSim, WithoutJitterEverySteadyStrideIsNominal) {
  FootForceSimConfig config;
  config.stride_period_jitter = 0.0;
  config.warmup_strides = 0;
  const auto w = SimulateFootForceWalk(config, 4, 2, 10);
  const auto on = Onsets(Left(w));
  ASSERT_EQ(on.size(), 11U);
  for (std::size_t k = 0; k + 1 < on.size(); ++k) {
    EXPECT_GE(on[k + 1] - on[k], 75U);
    EXPECT_LE(on[k + 1] - on[k], 77U);
  }
}

TEST(FootForceSim, StridesVaryWithJitter) {
  FootForceSimConfig config;
  config.stride_period_jitter = 0.04;
  const auto w = SimulateFootForceWalk(config, 0, 0, 20);
  const auto on = Onsets(Left(w));
  ASSERT_GE(on.size(), 10U);
  std::vector<std::size_t> lengths;
  for (std::size_t k = 3; k + 1 < on.size(); ++k) lengths.push_back(on[k + 1] - on[k]);
  const auto [lo, hi] = std::minmax_element(lengths.begin(), lengths.end());
  EXPECT_GE(*hi - *lo, 3U);
}

TEST(FootForceSim, RightFootStrikesAboutHalfAStrideAfterLeft) {
  const FootForceSimConfig config;
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    const auto w = SimulateFootForceWalk(config, surface, 1, 12);
    const auto left = Onsets(Left(w));
    const auto right = Onsets(Right(w));
    ASSERT_GE(left.size(), 10U);
    std::vector<double> phases;
    for (std::size_t k = 0; k + 1 < left.size(); ++k) {
      const auto it = std::find_if(right.begin(), right.end(), [&](std::size_t r) { return r > left[k]; });
      ASSERT_NE(it, right.end());
      const double phase = static_cast<double>(*it - left[k]) / static_cast<double>(left[k + 1] - left[k]);
      EXPECT_GT(phase, 0.40);
      EXPECT_LT(phase, 0.60);
      phases.push_back(phase);
    }
    EXPECT_NEAR(Mean(phases), 0.5, 0.04) << "surface " << surface;
  }
}

TEST(FootForceSim, StanceWellAboveAndSwingWellBelowThresholds) {
  const FootForceSimConfig config;
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    for (int trial = 0; trial < 2; ++trial) {
      const auto w = SimulateFootForceWalk(config, surface, trial, 10);
      const auto x = Left(w);
      const auto on = Onsets(x);
      ASSERT_GE(on.size(), 5U);
      for (std::size_t k = 0; k + 1 < on.size(); ++k) {
        const auto len = static_cast<double>(on[k + 1] - on[k]);
        // The reading is high already at the onset sample or the one after (fast rise).
        EXPECT_GT(std::max(x[on[k]], x[on[k] + 1]), 250.0);
        // Single support of the left foot (after the right foot lifted, before it lands again).
        for (auto i = on[k] + 2; i < on[k] + static_cast<std::size_t>(0.45 * len); ++i) {
          ASSERT_GT(x[i], 2.0 * kOff) << "surface " << surface << " sample " << i;
        }
        // Swing: from after toe-off to just before the next heel strike.
        for (auto i = on[k] + static_cast<std::size_t>(0.70 * len); i + 1 < on[k + 1]; ++i) {
          ASSERT_LT(x[i], 0.5 * kOff) << "surface " << surface << " sample " << i;
        }
      }
    }
  }
}

TEST(FootForceSim, NoiseParameterControlsSwingSpread) {
  FootForceSimConfig quiet;
  quiet.sensor_noise_counts = 0.0;
  FootForceSimConfig noisy;
  noisy.sensor_noise_counts = 12.0;
  auto swing_spread = [](const FootForceWalk& w) {
    const auto x = Left(w);
    const auto on = Onsets(x);
    double sum = 0.0;
    double sum_sq = 0.0;
    double n = 0.0;
    for (std::size_t k = 0; k + 1 < on.size(); ++k) {
      const auto len = static_cast<double>(on[k + 1] - on[k]);
      for (auto i = on[k] + static_cast<std::size_t>(0.72 * len); i + 1 < on[k + 1]; ++i) {
        sum += x[i];
        sum_sq += x[i] * x[i];
        n += 1.0;
      }
    }
    return std::sqrt(sum_sq / n - (sum / n) * (sum / n));
  };
  const double quiet_sd = swing_spread(SimulateFootForceWalk(quiet, 3, 0, 10));
  const double noisy_sd = swing_spread(SimulateFootForceWalk(noisy, 3, 0, 10));
  EXPECT_LT(quiet_sd, 2.0);
  EXPECT_GT(noisy_sd, 4.0);
}

TEST(FootForceSim, WarmupStridesPrecedeTheSteadyOnes) {
  FootForceSimConfig config;
  config.warmup_strides = 0;
  EXPECT_EQ(Onsets(Left(SimulateFootForceWalk(config, 2, 0, 7))).size(), 8U);
  config.warmup_strides = 5;
  EXPECT_EQ(Onsets(Left(SimulateFootForceWalk(config, 2, 0, 7))).size(), 13U);
}

void ExpectInvalid(const FootForceSimConfig& config, int surface, int strides, const std::string& name) {
  try {
    (void)SimulateFootForceWalk(config, surface, 0, strides);
    ADD_FAILURE() << "no exception for " << name;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
  }
}

TEST(FootForceSim, InvalidArgumentsThrowNamingTheParameter) {
  const FootForceSimConfig ok;
  ExpectInvalid(ok, -1, 5, "surface");
  ExpectInvalid(ok, 5, 5, "surface");
  ExpectInvalid(ok, 0, 0, "strides");
  ExpectInvalid(ok, 0, -2, "strides");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (double rate : {0.0, -20.0, nan}) {
    FootForceSimConfig c;
    c.sample_rate_hz = rate;
    ExpectInvalid(c, 0, 5, "sample_rate_hz");
  }
  {
    FootForceSimConfig c;
    c.motor_frames_per_stride = 0;
    ExpectInvalid(c, 0, 5, "motor_frames_per_stride");
  }
  for (double period : {0.0, -0.02, nan}) {
    FootForceSimConfig c;
    c.frame_period_s = period;
    ExpectInvalid(c, 0, 5, "frame_period_s");
  }
  for (double jitter : {-0.01, 0.5, 0.9, nan}) {
    FootForceSimConfig c;
    c.stride_period_jitter = jitter;
    ExpectInvalid(c, 0, 5, "stride_period_jitter");
  }
  {
    FootForceSimConfig c;
    c.warmup_strides = -1;
    ExpectInvalid(c, 0, 5, "warmup_strides");
  }
  for (double noise : {-1.0, nan}) {
    FootForceSimConfig c;
    c.sensor_noise_counts = noise;
    ExpectInvalid(c, 0, 5, "sensor_noise_counts");
  }
  // Boundary values that are valid.
  FootForceSimConfig edge;
  edge.stride_period_jitter = 0.0;
  edge.sensor_noise_counts = 0.0;
  edge.warmup_strides = 0;
  EXPECT_NO_THROW((void)SimulateFootForceWalk(edge, 4, 0, 1));
  EXPECT_NO_THROW((void)SimulateFootForceWalk(edge, 0, -7, 1));
}

// Honest difficulty: surfaces of similar rigidity overlap, hard wood reads higher on average.
TEST(FootForceSim, SimilarSurfacesOverlapWhileWoodReadsHigher) {
  const FootForceSimConfig config;
  std::vector<std::vector<double>> peaks(kSurfaceCount);
  for (int surface = 0; surface < kSurfaceCount; ++surface) {
    for (int trial = 0; trial < 6; ++trial) {
      const auto p = StridePeaks(SimulateFootForceWalk(config, surface, trial, 15), config.warmup_strides);
      peaks[static_cast<std::size_t>(surface)].insert(peaks[static_cast<std::size_t>(surface)].end(), p.begin(),
                                                      p.end());
    }
  }
  auto overlap = [&](int a, int b) {
    const auto& pa = peaks[static_cast<std::size_t>(a)];
    const auto& pb = peaks[static_cast<std::size_t>(b)];
    const double lo = std::max(*std::min_element(pa.begin(), pa.end()), *std::min_element(pb.begin(), pb.end()));
    const double hi = std::min(*std::max_element(pa.begin(), pa.end()), *std::max_element(pb.begin(), pb.end()));
    return hi - lo;
  };
  EXPECT_GT(overlap(0, 1), 50.0) << "the two foams must be confusable by peak";
  EXPECT_GT(overlap(3, 0), 0.0) << "thick carpet and foam must be confusable by peak";
  EXPECT_GT(overlap(2, 4), 0.0) << "wood must overlap the thin carpet: no class is a constant";
  const double wood = Mean(peaks[2]);
  EXPECT_GT(wood, Mean(peaks[0]) + 30.0);
  EXPECT_GT(wood, Mean(peaks[1]) + 30.0);
  // Order of stiffness shows on average: foam < thick carpet < thin carpet < wood.
  EXPECT_LT(Mean(peaks[3]), Mean(peaks[4]));
  EXPECT_LT(Mean(peaks[4]), wood);
}

// Texture: the rough surfaces ripple more in stance than their smooth counterparts.
TEST(FootForceSim, RoughSurfacesRippleMoreDuringStance) {
  FootForceSimConfig config;
  config.sensor_noise_counts = 0.0;
  auto stance_roughness = [&](int surface) {
    double sum = 0.0;
    double n = 0.0;
    for (int trial = 0; trial < 4; ++trial) {
      const auto x = Left(SimulateFootForceWalk(config, surface, trial, 10));
      const auto on = Onsets(x);
      for (std::size_t k = 3; k + 1 < on.size(); ++k) {
        const auto len = static_cast<double>(on[k + 1] - on[k]);
        // Second difference removes the smooth load profile, keeps the ripple.
        for (auto i = on[k] + static_cast<std::size_t>(0.15 * len); i < on[k] + static_cast<std::size_t>(0.45 * len);
             ++i) {
          sum += std::fabs(x[i + 1] - 2.0 * x[i] + x[i - 1]);
          n += 1.0;
        }
      }
    }
    return sum / n;
  };
  EXPECT_GT(stance_roughness(1), 1.5 * stance_roughness(0));
  EXPECT_GT(stance_roughness(3), 1.5 * stance_roughness(4));
}

}  // namespace
