// Window descriptors (src/features/include/underfoot/features/window_descriptors.hpp): parity with numpy/scipy
// (tests/fixtures/window_descriptors.json from tools/make_descriptor_fixture.py) in double and
// float, hand-computed tiny windows, the FFT against a naive DFT, every error path, and streaming
// windows equal to batch slices bit for bit.
#include "underfoot/features/window_descriptors.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "underfoot/core/random.hpp"

#ifndef UNDERFOOT_FIXTURE_DIR
#define UNDERFOOT_FIXTURE_DIR "tests/fixtures"
#endif

namespace underfoot::features {
namespace {

// The 13 stats that need no spectral configuration, in enum order.
constexpr std::array<WindowStat, 13> kTimeStats = {WindowStat::kMean,
                                                   WindowStat::kStd,
                                                   WindowStat::kMin,
                                                   WindowStat::kMax,
                                                   WindowStat::kRms,
                                                   WindowStat::kMav,
                                                   WindowStat::kWaveformLength,
                                                   WindowStat::kSkewness,
                                                   WindowStat::kKurtosis,
                                                   WindowStat::kZeroCrossingRate,
                                                   WindowStat::kHjorthActivity,
                                                   WindowStat::kHjorthMobility,
                                                   WindowStat::kHjorthComplexity};

const nlohmann::json& Fixture() {
  static const nlohmann::json j = [] {
    const std::string path = std::string(UNDERFOOT_FIXTURE_DIR) + "/window_descriptors.json";
    std::ifstream in(path);
    if (!in) {
      ADD_FAILURE() << "cannot open fixture " << path;
      return nlohmann::json::object();
    }
    return nlohmann::json::parse(in);
  }();
  return j;
}

SpectralWindow WindowFromName(const std::string& s) {
  return s == "hann" ? SpectralWindow::kHann : SpectralWindow::kRectangular;
}

std::vector<FrequencyBand> BandsOf(const nlohmann::json& spec) {
  std::vector<FrequencyBand> bands;
  for (const auto& b : spec.at("bands")) bands.push_back({b.at(0).get<double>(), b.at(1).get<double>()});
  return bands;
}

double Rms(const std::vector<double>& x) {
  double s = 0;
  for (const double v : x) s += v * v;
  return std::sqrt(s / static_cast<double>(x.size()));
}

// Tolerance for stat s against the numpy value `want`: rel * max(|want|, floor). The floor is the
// natural scale of the stat where the value itself may be near 0: the window's rms for location
// (mean, min, max), 1 for skewness, 3 (the Gaussian m4/m2^2) for kurtosis; zcr is a count.
double Tolerance(WindowStat s, double want, double rms, std::size_t n, double rel) {
  switch (s) {
    case WindowStat::kMean:
    case WindowStat::kMin:
    case WindowStat::kMax:
      return rel * std::max(std::fabs(want), rms);
    case WindowStat::kSkewness:
      return rel * std::max(std::fabs(want), 1.0);
    case WindowStat::kKurtosis:
      return rel * std::max(std::fabs(want), 3.0);
    case WindowStat::kZeroCrossingRate:
      // The same count in double and float (no fixture sample lies within a float rounding of its
      // window mean); in float only the division count / (n - 1) rounds.
      return rel > 1e-9 ? 0.5 / static_cast<double>(n - 1) : 0.0;  // less than one crossing
    default:
      return rel * std::fabs(want);
  }
}

// ---------------------------------------------------------------------------------------------
// Names

TEST(WindowDescriptorNames, RoundTripAndRecipeSpelling) {
  const std::array<std::string_view, kNumWindowStats> expected = {"mean",
                                                                  "std",
                                                                  "min",
                                                                  "max",
                                                                  "rms",
                                                                  "mav",
                                                                  "wl",
                                                                  "skewness",
                                                                  "kurtosis",
                                                                  "zcr",
                                                                  "hjorth_activity",
                                                                  "hjorth_mobility",
                                                                  "hjorth_complexity",
                                                                  "spectral_centroid"};
  for (std::size_t i = 0; i < kNumWindowStats; ++i) {
    const auto s = static_cast<WindowStat>(i);
    EXPECT_EQ(WindowStatName(s), expected[i]);
    EXPECT_EQ(kAllWindowStats[i], s);
    const auto parsed = ParseWindowStat(expected[i]);
    ASSERT_TRUE(parsed.has_value()) << expected[i];
    EXPECT_EQ(*parsed, s);
  }
  EXPECT_FALSE(ParseWindowStat("Mean").has_value());
  EXPECT_FALSE(ParseWindowStat("").has_value());
  EXPECT_FALSE(ParseWindowStat("variance").has_value());
  EXPECT_EQ(WindowStatName(static_cast<WindowStat>(200)), "?");
  static_assert(ParseWindowStat("zcr") == WindowStat::kZeroCrossingRate);
}

// ---------------------------------------------------------------------------------------------
// Parity with numpy / scipy

TEST(WindowDescriptorParity, FixtureCoversTheCases) {
  const auto& j = Fixture();
  ASSERT_TRUE(j.contains("windows"));
  EXPECT_EQ(j.at("windows").size(), 7U);
  bool has_short = false, has_constant = false;
  for (const auto& w : j.at("windows")) {
    has_short = has_short || w.at("x").size() == 11;
    has_constant = has_constant || w.at("name") == "constant";
    EXPECT_EQ(w.at("stats").size(), kTimeStats.size());
  }
  EXPECT_TRUE(has_short);
  EXPECT_TRUE(has_constant);
}

// Every time-domain stat, double, against numpy/scipy: 1e-12 relative (see Tolerance), zcr exact.
TEST(WindowDescriptorParity, TimeStatsMatchNumpyInDouble) {
  for (const auto& w : Fixture().at("windows")) {
    const auto x = w.at("x").get<std::vector<double>>();
    std::array<double, kTimeStats.size()> out{};
    auto r = ComputeWindowStats<double>(x, kTimeStats, out);
    ASSERT_TRUE(r) << r.error().message;
    const double rms = Rms(x);
    for (std::size_t i = 0; i < kTimeStats.size(); ++i) {
      const std::string name(WindowStatName(kTimeStats[i]));
      const double want = w.at("stats").at(name).get<double>();
      EXPECT_NEAR(out[i], want, Tolerance(kTimeStats[i], want, rms, x.size(), 1e-12)) << w.at("name") << " " << name;
    }
  }
}

// Every single-descriptor function returns exactly the ComputeWindowStats value.
TEST(WindowDescriptorParity, SingleFunctionsEqualComputeWindowStatsBitForBit) {
  for (const auto& w : Fixture().at("windows")) {
    const auto xv = w.at("x").get<std::vector<double>>();
    const std::span<const double> x(xv);
    std::array<double, kTimeStats.size()> out{};
    ASSERT_TRUE(ComputeWindowStats<double>(x, kTimeStats, out));
    const std::array<core::Expected<double>, kTimeStats.size()> single = {Mean(x),
                                                                          StandardDeviation(x),
                                                                          Minimum(x),
                                                                          Maximum(x),
                                                                          RootMeanSquare(x),
                                                                          MeanAbsoluteValue(x),
                                                                          WaveformLength(x),
                                                                          Skewness(x),
                                                                          Kurtosis(x),
                                                                          ZeroCrossingRate(x),
                                                                          HjorthActivity(x),
                                                                          HjorthMobility(x),
                                                                          HjorthComplexity(x)};
    for (std::size_t i = 0; i < kTimeStats.size(); ++i) {
      ASSERT_TRUE(single[i]) << WindowStatName(kTimeStats[i]);
      EXPECT_EQ(std::memcmp(&*single[i], &out[i], sizeof(double)), 0)
          << w.at("name") << " " << WindowStatName(kTimeStats[i]);
    }
  }
}

// Power spectrum, band energies and centroid against np.fft.rfft, double. Power bins within
// 1e-13 of the window's total power (an FFT's error is relative to the signal energy, not to each
// bin; observed 3e-16), band energies 1e-12 relative to max(band, 1e-3 total) (observed 1.1e-13),
// centroid 1e-12 relative (observed 3e-15).
TEST(WindowDescriptorParity, SpectraMatchNumpyInDouble) {
  std::size_t configs = 0;
  for (const auto& w : Fixture().at("windows")) {
    const auto x = w.at("x").get<std::vector<double>>();
    const double fs = w.at("sample_rate_hz").get<double>();
    for (const auto& spec : w.at("spectral")) {
      ++configs;
      const SpectralConfig cfg{.sample_rate_hz = fs,
                               .nfft = spec.at("nfft").get<std::size_t>(),
                               .window = WindowFromName(spec.at("window").get<std::string>())};
      std::vector<Complex<double>> scratch(SpectralScratchSize(cfg.nfft));
      const auto want_p = spec.at("power").get<std::vector<double>>();
      std::vector<double> p(NumSpectrumBins(cfg.nfft));
      auto rp = PowerSpectrum<double>(x, cfg, p, scratch);
      ASSERT_TRUE(rp) << rp.error().message;
      ASSERT_EQ(*rp, want_p.size());
      double total = 0;
      for (const double v : want_p) total += v;
      for (std::size_t k = 0; k < p.size(); ++k) {
        EXPECT_NEAR(p[k], want_p[k], 1e-13 * total) << w.at("name") << " nfft " << cfg.nfft << " bin " << k;
      }
      const auto bands = BandsOf(spec);
      const auto want_e = spec.at("band_energies").get<std::vector<double>>();
      std::vector<double> e(bands.size());
      auto re = BandEnergies<double>(x, cfg, bands, e, scratch);
      ASSERT_TRUE(re) << re.error().message;
      for (std::size_t b = 0; b < bands.size(); ++b) {
        EXPECT_NEAR(e[b], want_e[b], 1e-12 * std::max(want_e[b], 1e-3 * total))
            << w.at("name") << " nfft " << cfg.nfft << " band " << b;
      }
      const double want_c = spec.at("centroid").get<double>();
      auto rc = SpectralCentroid<double>(x, cfg, scratch);
      ASSERT_TRUE(rc) << rc.error().message;
      EXPECT_NEAR(*rc, want_c, 1e-12 * want_c) << w.at("name") << " nfft " << cfg.nfft;
      // The centroid through ComputeWindowStats is the same number.
      std::array<double, kNumWindowStats> all{};
      ASSERT_TRUE(ComputeWindowStats<double>(x, kAllWindowStats, all, cfg, scratch));
      EXPECT_EQ(all[static_cast<std::size_t>(WindowStat::kSpectralCentroid)], *rc);
    }
  }
  EXPECT_EQ(configs, 19U);
}

// The float instantiation (the microcontroller's) against the same double references, inputs
// rounded to float: 2e-5 relative with the floors of Tolerance (observed <= 2.2e-6: the 9.8
// offset costs digits of the 7 a float has before the moments see the data), zcr the same count;
// spectra 1e-5 of the total power per bin (observed 3.5e-7), 5e-4 relative to
// max(band, 1e-3 total) (observed 1.1e-4), centroid 1e-5 relative (observed 1.1e-6).
TEST(WindowDescriptorParity, FloatInstantiationWithinFloatTolerance) {
  for (const auto& w : Fixture().at("windows")) {
    const auto xd = w.at("x").get<std::vector<double>>();
    const std::vector<float> x(xd.begin(), xd.end());
    std::array<float, kTimeStats.size()> out{};
    auto r = ComputeWindowStats<float>(x, kTimeStats, out);
    ASSERT_TRUE(r) << r.error().message;
    const double rms = Rms(xd);
    for (std::size_t i = 0; i < kTimeStats.size(); ++i) {
      const std::string name(WindowStatName(kTimeStats[i]));
      const double want = w.at("stats").at(name).get<double>();
      EXPECT_NEAR(out[i], want, Tolerance(kTimeStats[i], want, rms, x.size(), 2e-5)) << w.at("name") << " " << name;
    }
    const double fs = w.at("sample_rate_hz").get<double>();
    for (const auto& spec : w.at("spectral")) {
      const SpectralConfig cfg{.sample_rate_hz = fs,
                               .nfft = spec.at("nfft").get<std::size_t>(),
                               .window = WindowFromName(spec.at("window").get<std::string>())};
      std::vector<Complex<float>> scratch(SpectralScratchSize(cfg.nfft));
      const auto want_p = spec.at("power").get<std::vector<double>>();
      double total = 0;
      for (const double v : want_p) total += v;
      std::vector<float> p(NumSpectrumBins(cfg.nfft));
      ASSERT_TRUE(PowerSpectrum<float>(x, cfg, p, scratch));
      for (std::size_t k = 0; k < p.size(); ++k) {
        EXPECT_NEAR(p[k], want_p[k], 1e-5 * total) << w.at("name") << " bin " << k;
      }
      const auto bands = BandsOf(spec);
      const auto want_e = spec.at("band_energies").get<std::vector<double>>();
      std::vector<float> e(bands.size());
      ASSERT_TRUE(BandEnergies<float>(x, cfg, bands, e, scratch));
      for (std::size_t b = 0; b < bands.size(); ++b) {
        EXPECT_NEAR(e[b], want_e[b], 5e-4 * std::max(want_e[b], 1e-3 * total))
            << w.at("name") << " nfft " << cfg.nfft << " band " << b;
      }
      auto rc = SpectralCentroid<float>(x, cfg, scratch);
      ASSERT_TRUE(rc);
      const double want_c = spec.at("centroid").get<double>();
      EXPECT_NEAR(*rc, want_c, 1e-5 * want_c) << w.at("name") << " nfft " << cfg.nfft;
    }
  }
}

TEST(WindowDescriptorParity, PearsonMatchesNumpyCorrcoef) {
  const auto& cases = Fixture().at("correlations");
  ASSERT_EQ(cases.size(), 5U);
  for (const auto& c : cases) {
    const auto x = c.at("x").get<std::vector<double>>();
    const auto y = c.at("y").get<std::vector<double>>();
    const double want = c.at("r").get<double>();
    auto r = PearsonCorrelation<double>(x, y);
    ASSERT_TRUE(r) << r.error().message;
    // |r| <= 1, so 1e-12 absolute (numpy's own rounding of an exact +-1 is ~2e-16).
    EXPECT_NEAR(*r, want, 1e-12) << c.at("name");
    const std::vector<float> xf(x.begin(), x.end()), yf(y.begin(), y.end());
    auto rf = PearsonCorrelation<float>(xf, yf);
    ASSERT_TRUE(rf);
    EXPECT_NEAR(*rf, want, 1e-5) << c.at("name");
  }
}

// ---------------------------------------------------------------------------------------------
// Hand-computed windows

std::array<double, kTimeStats.size()> AllTime(std::span<const double> x) {
  std::array<double, kTimeStats.size()> out{};
  auto r = ComputeWindowStats<double>(x, kTimeStats, out);
  EXPECT_TRUE(r) << (r ? "" : r.error().message);
  return out;
}

double At(const std::array<double, kTimeStats.size()>& v, WindowStat s) { return v[static_cast<std::size_t>(s)]; }

// x = {1, 2, 3, 4}: mean 2.5, centred {-1.5, -0.5, 0.5, 1.5}; m2 = 1.25, m3 = 0,
// m4 = (2 * 5.0625 + 2 * 0.0625) / 4 = 2.5625, kurtosis = 2.5625 / 1.5625 - 3 = -1.36;
// rms = sqrt(30 / 4); wl = 3; one sign change in 3 pairs; dx = {1, 1, 1}: var 0, so mobility and
// complexity are 0 by convention.
TEST(WindowDescriptorHand, RampOfFour) {
  const std::array<double, 4> x = {1, 2, 3, 4};
  const auto v = AllTime(x);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kMean), 2.5);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kStd), std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kMin), 1.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kMax), 4.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kRms), std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kMav), 2.5);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kWaveformLength), 3.0);
  EXPECT_NEAR(At(v, WindowStat::kSkewness), 0.0, 1e-15);
  EXPECT_NEAR(At(v, WindowStat::kKurtosis), -1.36, 1e-15);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kZeroCrossingRate), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kHjorthActivity), 1.25);
  EXPECT_EQ(At(v, WindowStat::kHjorthMobility), 0.0);
  EXPECT_EQ(At(v, WindowStat::kHjorthComplexity), 0.0);
}

// x = {1, -1, 1, -1}: mean 0, var 1, 3 crossings in 3 pairs, wl 6; dx = {-2, 2, -2}: mean -2/3,
// var 4 - 4/9 = 32/9; ddx = {4, -4}: var 16; mobility sqrt(32/9), mobility(dx) = sqrt(16 / (32/9))
// = sqrt(4.5), complexity = sqrt(4.5 * 9 / 32) = 1.125. Kurtosis: m4 = 1, so 1 - 3 = -2.
TEST(WindowDescriptorHand, Alternating) {
  const std::array<double, 4> x = {1, -1, 1, -1};
  const auto v = AllTime(x);
  EXPECT_EQ(At(v, WindowStat::kMean), 0.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kStd), 1.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kZeroCrossingRate), 1.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kWaveformLength), 6.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kKurtosis), -2.0);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kHjorthMobility), std::sqrt(32.0 / 9.0));
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kHjorthComplexity), 1.125);
}

// x = {0, 0, 0, 1}: mean 1/4, m2 = 3/16, m3 = 3/32, m4 = 21/256:
// skewness = (3/32) / (3/16)^1.5 = 2/sqrt(3), kurtosis = (21/256) / (9/256) - 3 = -2/3.
// Crossings: centred {-1/4, -1/4, -1/4, 3/4}: one, of 3 pairs.
TEST(WindowDescriptorHand, SkewedStep) {
  const std::array<double, 4> x = {0, 0, 0, 1};
  const auto v = AllTime(x);
  EXPECT_NEAR(At(v, WindowStat::kSkewness), 2.0 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(At(v, WindowStat::kKurtosis), -2.0 / 3.0, 1e-15);
  EXPECT_DOUBLE_EQ(At(v, WindowStat::kZeroCrossingRate), 1.0 / 3.0);
  // Mirrored window: skewness changes sign, kurtosis does not.
  const std::array<double, 4> m = {0, 0, 0, -1};
  const auto vm = AllTime(m);
  EXPECT_NEAR(At(vm, WindowStat::kSkewness), -2.0 / std::sqrt(3.0), 1e-15);
  EXPECT_NEAR(At(vm, WindowStat::kKurtosis), -2.0 / 3.0, 1e-15);
}

// A sample exactly at the mean is not a crossing: {1, 2, 3} has centred {-1, 0, 1}.
TEST(WindowDescriptorHand, SampleAtTheMeanIsNoCrossing) {
  const std::array<double, 3> x = {1, 2, 3};
  EXPECT_EQ(*ZeroCrossingRate<double>(x), 0.0);
  const std::array<double, 3> y = {-1, 1, -1};  // mean -1/3: two crossings
  EXPECT_DOUBLE_EQ(*ZeroCrossingRate<double>(y), 1.0);
}

// Signs, not the product: centred values of 1e-200 would make a product that underflows to 0.
TEST(WindowDescriptorHand, TinyCrossingsStillCount) {
  const std::array<double, 4> x = {1e-200, -1e-200, 1e-200, -1e-200};
  EXPECT_DOUBLE_EQ(*ZeroCrossingRate<double>(x), 1.0);
}

// A constant window away from zero: mean exactly the value (9.81 * 170 / 170 need not be), every
// centred stat exactly 0, spectrum exactly 0.
TEST(WindowDescriptorHand, ConstantWindowConvention) {
  const std::vector<double> x(170, 9.81);
  const auto v = AllTime(x);
  EXPECT_EQ(At(v, WindowStat::kMean), 9.81);
  for (const WindowStat s : {WindowStat::kStd, WindowStat::kSkewness, WindowStat::kKurtosis,
                             WindowStat::kZeroCrossingRate, WindowStat::kHjorthActivity, WindowStat::kHjorthMobility,
                             WindowStat::kHjorthComplexity, WindowStat::kWaveformLength}) {
    EXPECT_EQ(At(v, s), 0.0) << WindowStatName(s);
  }
  std::vector<Complex<double>> scratch(256);
  const SpectralConfig cfg{.sample_rate_hz = 100.0, .nfft = 256, .window = SpectralWindow::kHann};
  EXPECT_EQ(*SpectralCentroid<double>(x, cfg, scratch), 0.0);
  std::array<double, 2> e{1, 1};
  const std::array<FrequencyBand, 2> bands = {{{0, 10}, {10, 50}}};
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, e, scratch));
  EXPECT_EQ(e[0], 0.0);
  EXPECT_EQ(e[1], 0.0);
  const std::vector<double> y(170, 1.0);
  EXPECT_EQ(*PearsonCorrelation<double>(x, y), 0.0);
}

// A single sample: the stats that need no difference are defined.
TEST(WindowDescriptorHand, SingleSample) {
  const std::array<double, 1> x = {-3.0};
  const std::array<WindowStat, 7> which = {WindowStat::kMean, WindowStat::kStd, WindowStat::kMin,     WindowStat::kMax,
                                           WindowStat::kRms,  WindowStat::kMav, WindowStat::kKurtosis};
  std::array<double, 7> out{};
  ASSERT_TRUE(ComputeWindowStats<double>(x, which, out));
  EXPECT_EQ(out, (std::array<double, 7>{-3, 0, -3, -3, 3, 3, 0}));
}

TEST(WindowDescriptorHand, PearsonSmallCases) {
  const std::array<double, 4> x = {1, 2, 3, 4};
  const std::array<double, 4> up = {2, 4, 6, 8};
  const std::array<double, 4> down = {4, 3, 2, 1};
  const std::array<double, 4> flat = {5, 5, 5, 5};
  const std::array<double, 4> v = {1, 3, 2, 4};  // cov 1, var 1.25 each: r = 0.8
  EXPECT_DOUBLE_EQ(*PearsonCorrelation<double>(x, up), 1.0);
  EXPECT_DOUBLE_EQ(*PearsonCorrelation<double>(x, down), -1.0);
  EXPECT_EQ(*PearsonCorrelation<double>(x, flat), 0.0);
  EXPECT_EQ(*PearsonCorrelation<double>(flat, x), 0.0);
  EXPECT_NEAR(*PearsonCorrelation<double>(x, v), 0.8, 1e-15);
}

// Numerical care: an offset of 1e8 (ulp 1.5e-8) on unit noise. The moments come from the centred
// samples, so std matches a long-double two-pass reference to 1e-9; the raw power-sum formula
// sqrt(E[x^2] - E[x]^2) is off by O(1) here (x^2 ~ 1e16 has an ulp of 2).
TEST(WindowDescriptorHand, LargeOffsetKeepsTheDigits) {
  core::SplitMix64 rng(7);
  std::vector<double> x(170);
  for (double& v : x) v = 1e8 + (rng.Uniform() - 0.5) * 3.0;
  long double mean = 0;
  for (const double v : x) mean += v;
  mean /= static_cast<long double>(x.size());
  long double m2 = 0, m3 = 0;
  for (const double v : x) {
    const long double d = static_cast<long double>(v) - mean;
    m2 += d * d;
    m3 += d * d * d;
  }
  m2 /= static_cast<long double>(x.size());
  m3 /= static_cast<long double>(x.size());
  const double want_std = static_cast<double>(std::sqrt(m2));
  const double want_skew = static_cast<double>(m3 / (m2 * std::sqrt(m2)));
  EXPECT_NEAR(*StandardDeviation<double>(x), want_std, 1e-9 * want_std);
  EXPECT_NEAR(*Skewness<double>(x), want_skew, 1e-8);
  double sum = 0, sum_sq = 0;
  for (const double v : x) {
    sum += v;
    sum_sq += v * v;
  }
  const double n = static_cast<double>(x.size());
  const double naive = std::sqrt(std::max(sum_sq / n - (sum / n) * (sum / n), 0.0));
  EXPECT_GT(std::fabs(naive - want_std), 1e-3) << "the naive formula was expected to fail here";
}

// ---------------------------------------------------------------------------------------------
// FFT

std::vector<std::complex<long double>> NaiveDft(const std::vector<Complex<double>>& z) {
  const std::size_t m = z.size();
  std::vector<std::complex<long double>> out(m);
  const long double two_pi = 2.0L * 3.141592653589793238462643383279502884L;
  std::vector<std::complex<long double>> w(m);  // exp(-2 pi i r / m), r = j k mod m
  for (std::size_t r = 0; r < m; ++r) {
    const long double a = -two_pi * static_cast<long double>(r) / static_cast<long double>(m);
    w[r] = {std::cos(a), std::sin(a)};
  }
  for (std::size_t k = 0; k < m; ++k) {
    std::complex<long double> acc = 0;
    for (std::size_t j = 0; j < m; ++j) acc += std::complex<long double>(z[j].re, z[j].im) * w[(j * k) % m];
    out[k] = acc;
  }
  return out;
}

// Relative RMS error ||X - X_ref|| / ||X_ref|| below 2 eps (log2 m + 1) for m = 1..2048.
TEST(WindowDescriptorFft, MatchesNaiveDft) {
  core::SplitMix64 rng(42);
  for (std::size_t m = 1; m <= 2048; m *= 2) {
    std::vector<Complex<double>> z(m);
    for (auto& c : z) c = {rng.Uniform() - 0.5, rng.Uniform() - 0.5};
    const auto ref = NaiveDft(z);
    std::vector<Complex<double>> tw(std::max<std::size_t>(m / 2, 1));
    auto r = ComplexFft<double>(z, tw);
    ASSERT_TRUE(r) << r.error().message;
    long double err = 0, norm = 0;
    for (std::size_t k = 0; k < m; ++k) {
      err += std::norm(std::complex<long double>(z[k].re, z[k].im) - ref[k]);
      norm += std::norm(ref[k]);
    }
    const double rel = static_cast<double>(std::sqrt(err / norm));
    const double bound = 2.0 * std::numeric_limits<double>::epsilon() * (std::log2(static_cast<double>(m)) + 1.0);
    EXPECT_LT(rel, bound) << "m = " << m;
  }
}

// The real-input path (half-length complex FFT + unpacking) against |naive DFT|^2 / n of the
// centred, tapered, zero-padded window, for odd and even n and every nfft from the smallest.
TEST(WindowDescriptorFft, PowerSpectrumMatchesNaiveDft) {
  core::SplitMix64 rng(3);
  for (const std::size_t n : {2U, 3U, 5U, 8U, 11U, 64U, 100U, 170U}) {
    std::vector<double> x(n);
    for (double& v : x) v = 2.0 + rng.Uniform();
    for (const SpectralWindow window : {SpectralWindow::kRectangular, SpectralWindow::kHann}) {
      for (std::size_t nfft = NextPowerOfTwo(n); nfft <= 4 * NextPowerOfTwo(n); nfft *= 2) {
        double mean = 0;
        for (const double v : x) mean += v;
        mean /= static_cast<double>(n);
        std::vector<Complex<double>> padded(nfft, Complex<double>{0, 0});
        for (std::size_t i = 0; i < n; ++i) {
          const double w =
              window == SpectralWindow::kHann
                  ? 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n))
                  : 1.0;
          padded[i].re = (x[i] - mean) * w;
        }
        const auto ref = NaiveDft(padded);
        std::vector<Complex<double>> scratch(SpectralScratchSize(nfft));
        std::vector<double> p(NumSpectrumBins(nfft));
        const SpectralConfig cfg{.sample_rate_hz = 1.0, .nfft = nfft, .window = window};
        auto r = PowerSpectrum<double>(x, cfg, p, scratch);
        ASSERT_TRUE(r) << r.error().message;
        long double total = 0;
        for (std::size_t k = 0; k <= nfft / 2; ++k) total += std::norm(ref[k]) / n;
        for (std::size_t k = 0; k <= nfft / 2; ++k) {
          const double want = static_cast<double>(std::norm(ref[k]) / static_cast<long double>(n));
          EXPECT_NEAR(p[k], want, 1e-14 * static_cast<double>(total)) << "n " << n << " nfft " << nfft << " k " << k;
        }
      }
    }
  }
}

// nfft = 0 picks the smallest power of two >= max(n, 2).
TEST(WindowDescriptorFft, AutomaticNfft) {
  EXPECT_EQ(ResolveNfft(0, 170), 256U);
  EXPECT_EQ(ResolveNfft(0, 256), 256U);
  EXPECT_EQ(ResolveNfft(0, 1), 2U);
  EXPECT_EQ(ResolveNfft(0, 11), 16U);
  EXPECT_EQ(ResolveNfft(512, 170), 512U);
  std::vector<double> x(170);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = std::sin(0.3 * static_cast<double>(i));
  std::vector<Complex<double>> scratch(256);
  const double a = *SpectralCentroid<double>(x, {.sample_rate_hz = 100.0}, scratch);
  const double b = *SpectralCentroid<double>(x, {.sample_rate_hz = 100.0, .nfft = 256}, scratch);
  EXPECT_EQ(a, b);
}

// Bin convention. A cosine with exactly 16 cycles in n = nfft = 64 samples at fs = 64 Hz lives in
// bin 16 (f = 16 Hz) only: [16, 20) holds it, [10, 16) does not; the top band [20, 32] includes
// the Nyquist bin; bands tiling [0, fs/2] sum to the total power.
TEST(WindowDescriptorFft, BandBinConvention) {
  std::vector<double> x(64);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = std::cos(2.0 * std::numbers::pi * 16.0 * static_cast<double>(i) / 64.0);
  std::vector<Complex<double>> scratch(64);
  const SpectralConfig cfg{.sample_rate_hz = 64.0, .nfft = 64};
  const std::array<FrequencyBand, 3> bands = {{{10.0, 16.0}, {16.0, 20.0}, {20.0, 32.0}}};
  std::array<double, 3> e{};
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, e, scratch));
  // |X_16| = n / 2 = 32, P = 32^2 / 64 = 16.
  EXPECT_NEAR(e[0], 0.0, 1e-20 + 1e-12);
  EXPECT_NEAR(e[1], 16.0, 1e-12);
  EXPECT_NEAR(e[2], 0.0, 1e-12);
  // Nyquist: alternating signal, all power in bin 32 (f = 32 Hz = fs/2): |X_32| = 64, P = 64.
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = (i % 2 == 0) ? 1.0 : -1.0;
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, e, scratch));
  EXPECT_NEAR(e[2], 64.0, 1e-12);
  EXPECT_NEAR(e[0] + e[1], 0.0, 1e-12);
  // Tiling bands: every bin exactly once.
  core::SplitMix64 rng(11);
  for (double& v : x) v = rng.Uniform();
  std::vector<double> p(33);
  ASSERT_TRUE(PowerSpectrum<double>(x, cfg, p, scratch));
  double total = 0;
  for (const double v : p) total += v;
  const std::array<FrequencyBand, 4> tiling = {{{0.0, 3.5}, {3.5, 8.0}, {8.0, 17.0}, {17.0, 32.0}}};
  std::array<double, 4> t{};
  ASSERT_TRUE(BandEnergies<double>(x, cfg, tiling, t, scratch));
  EXPECT_NEAR(t[0] + t[1] + t[2] + t[3], total, 1e-13 * total);
  // [8, 17) holds bins 8..16, i.e. the bins in between the edges.
  double want = 0;
  for (std::size_t k = 8; k <= 16; ++k) want += p[k];
  EXPECT_NEAR(t[2], want, 1e-14 * total);
}

// SpectralScratch: the spectrum and the twiddles it keeps give the very bits of a fresh
// computation, across FFT lengths (the twiddles move with nfft), tapers and windows; a spectrum is
// reused only for the same samples, FFT length and taper, and ForgetSpectrum drops it.
TEST(WindowDescriptorFft, SpectralScratchReuseIsBitIdenticalToFreshScratch) {
  core::SplitMix64 rng(23);
  std::vector<double> a(170), b(170), c(50);
  for (double& v : a) v = rng.Uniform() - 0.5;
  for (double& v : b) v = 3.0 * rng.Uniform();
  for (double& v : c) v = rng.Uniform();
  const std::array<WindowStat, 3> which = {WindowStat::kMean, WindowStat::kSpectralCentroid, WindowStat::kStd};
  const std::array<FrequencyBand, 3> bands = {{{0.0, 2.0}, {2.0, 10.0}, {10.0, 50.0}}};
  std::vector<Complex<double>> kept_storage(SpectralScratchSize(256));
  SpectralScratch<double> kept(kept_storage);
  const auto bits = [](std::span<const double> v) {
    std::vector<std::uint64_t> out(v.size());
    std::memcpy(out.data(), v.data(), v.size() * sizeof(double));
    return out;
  };
  struct Step {
    const std::vector<double>* x;
    std::size_t nfft;  // 0: the stats' own (next power of two)
    SpectralWindow window;
    bool bands;
  };
  const std::vector<Step> steps = {
      {&a, 0, SpectralWindow::kRectangular, false},   // fills the twiddles of 256
      {&a, 256, SpectralWindow::kRectangular, true},  // the same spectrum: reused
      {&a, 256, SpectralWindow::kHann, true},         // another taper: computed
      {&c, 0, SpectralWindow::kRectangular, false},   // nfft 64: the twiddles move
      {&c, 64, SpectralWindow::kRectangular, true},
      {&b, 256, SpectralWindow::kRectangular, true},  // back to 256: twiddles filled again
      {&b, 0, SpectralWindow::kRectangular, false},
      {&a, 512, SpectralWindow::kRectangular, true},  // scratch too small: refused, nothing kept
  };
  for (std::size_t i = 0; i < steps.size(); ++i) {
    SCOPED_TRACE(i);
    const Step& st = steps[i];
    const SpectralConfig cfg{.sample_rate_hz = 100.0, .nfft = st.nfft, .window = st.window};
    std::vector<Complex<double>> fresh(SpectralScratchSize(256));
    std::array<double, 3> got{}, want{};
    if (st.bands) {
      const auto g = BandEnergies<double>(*st.x, cfg, bands, got, kept);
      const auto w = BandEnergies<double>(*st.x, cfg, bands, want, fresh);
      ASSERT_EQ(g.has_value(), w.has_value());
      if (!g) {
        EXPECT_EQ(g.error().message, w.error().message);
        continue;
      }
    } else {
      ASSERT_TRUE(ComputeWindowStats<double>(*st.x, which, got, cfg, kept));
      ASSERT_TRUE(ComputeWindowStats<double>(*st.x, which, want, cfg, fresh));
    }
    EXPECT_EQ(bits(got), bits(want));
  }
  // The key is the samples' address: the same address with other values reuses the old spectrum
  // (the documented contract) until ForgetSpectrum.
  const SpectralConfig cfg{.sample_rate_hz = 100.0, .nfft = 256};
  std::array<double, 3> first{}, stale{}, after{}, want{};
  std::vector<double> x = a;
  kept.ForgetSpectrum();
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, first, kept));
  x = b;
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, stale, kept));
  EXPECT_EQ(bits(stale), bits(first));
  kept.ForgetSpectrum();
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, after, kept));
  std::vector<Complex<double>> fresh(SpectralScratchSize(256));
  ASSERT_TRUE(BandEnergies<double>(x, cfg, bands, want, fresh));
  EXPECT_EQ(bits(after), bits(want));
  EXPECT_NE(bits(after), bits(first));
}

// Centroid of a tone: its frequency; of two tones of equal power: their midpoint.
TEST(WindowDescriptorFft, CentroidOfTones) {
  std::vector<double> x(128);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = std::sin(2.0 * std::numbers::pi * 10.0 * static_cast<double>(i) / 128.0);
  std::vector<Complex<double>> scratch(128);
  const SpectralConfig cfg{.sample_rate_hz = 128.0, .nfft = 128};
  EXPECT_NEAR(*SpectralCentroid<double>(x, cfg, scratch), 10.0, 1e-10);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] += std::sin(2.0 * std::numbers::pi * 30.0 * static_cast<double>(i) / 128.0);
  EXPECT_NEAR(*SpectralCentroid<double>(x, cfg, scratch), 20.0, 1e-10);
}

// ---------------------------------------------------------------------------------------------
// Errors

void ExpectError(const core::Error& e, std::string_view mentions) {
  ASSERT_NE(e.message, nullptr);
  EXPECT_NE(std::string_view(e.message).find(mentions), std::string_view::npos) << e.message;
}

TEST(WindowDescriptorErrors, EmptyWindow) {
  const std::span<const double> empty;
  ExpectError(Mean(empty).error(), "x must not be empty");
  ExpectError(StandardDeviation(empty).error(), "x must not be empty");
  ExpectError(Minimum(empty).error(), "x must not be empty");
  ExpectError(Maximum(empty).error(), "x must not be empty");
  ExpectError(RootMeanSquare(empty).error(), "x must not be empty");
  ExpectError(MeanAbsoluteValue(empty).error(), "x must not be empty");
  ExpectError(Skewness(empty).error(), "x must not be empty");
  ExpectError(Kurtosis(empty).error(), "x must not be empty");
  ExpectError(HjorthActivity(empty).error(), "x must not be empty");
  std::vector<Complex<double>> scratch(16);
  std::array<double, 9> out{};
  const std::array<FrequencyBand, 1> band = {{{0, 1}}};
  ExpectError(SpectralCentroid<double>(empty, {.sample_rate_hz = 8}, scratch).error(), "x must not be empty");
  ExpectError(PowerSpectrum<double>(empty, {.sample_rate_hz = 8}, out, scratch).error(), "x must not be empty");
  ExpectError(BandEnergies<double>(empty, {.sample_rate_hz = 8}, band, out, scratch).error(), "x must not be empty");
  ExpectError(PearsonCorrelation<double>(empty, empty).error(), "x must not be empty");
  std::array<WindowStat, 0> none{};
  ExpectError(ComputeWindowStats<double>(empty, none, out).error(), "x must not be empty");
}

TEST(WindowDescriptorErrors, TooShortForADifference) {
  const std::array<double, 1> one = {1.0};
  const std::array<double, 2> two = {1.0, 2.0};
  ExpectError(WaveformLength<double>(one).error(), "wl needs a window of at least 2");
  ExpectError(ZeroCrossingRate<double>(one).error(), "zcr needs a window of at least 2");
  ExpectError(HjorthMobility<double>(one).error(), "hjorth_mobility needs a window of at least 2");
  ExpectError(HjorthComplexity<double>(two).error(), "hjorth_complexity needs a window of at least 3");
  EXPECT_TRUE(WaveformLength<double>(two));
  EXPECT_TRUE(ZeroCrossingRate<double>(two));
  EXPECT_TRUE(HjorthMobility<double>(two));
  const std::array<double, 3> three = {1.0, 3.0, 2.0};
  EXPECT_TRUE(HjorthComplexity<double>(three));
  EXPECT_EQ(WindowStatMinSamples(WindowStat::kHjorthComplexity), 3U);
}

TEST(WindowDescriptorErrors, NonFiniteInput) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const double bad : {nan, inf, -inf}) {
    std::vector<double> x(16, 1.0);
    x[7] = bad;
    std::array<double, kNumWindowStats> out{};
    ExpectError(ComputeWindowStats<double>(x, kTimeStats, out).error(), "x must be finite");
    ExpectError(Mean<double>(x).error(), "x must be finite");
    ExpectError(Maximum<double>(x).error(), "x must be finite");
    std::vector<Complex<double>> scratch(16);
    const SpectralConfig cfg{.sample_rate_hz = 10.0};
    ExpectError(SpectralCentroid<double>(x, cfg, scratch).error(), "x must be finite");
    ExpectError(PowerSpectrum<double>(x, cfg, out, scratch).error(), "x must be finite");
    const std::array<FrequencyBand, 1> band = {{{0, 5}}};
    ExpectError(BandEnergies<double>(x, cfg, band, out, scratch).error(), "x must be finite");
    const std::vector<double> good(16, 2.0);
    ExpectError(PearsonCorrelation<double>(x, good).error(), "x must be finite");
    ExpectError(PearsonCorrelation<double>(good, x).error(), "y must be finite");
    const std::vector<float> xf(x.begin(), x.end());
    ExpectError(Mean<float>(xf).error(), "x must be finite");
  }
  // Finite samples whose squares overflow.
  std::vector<double> huge(16, 1e200);
  huge[3] = -1e200;
  ExpectError(RootMeanSquare<double>(huge).error(), "x must be finite");
  // Finite sums, but the fourth central moment overflows: an error, never inf or NaN out.
  std::vector<double> big(16, 1e100);
  big[0] = -1e100;
  ExpectError(Kurtosis<double>(big).error(), "overflowed");
  EXPECT_TRUE(Mean<double>(big));
}

TEST(WindowDescriptorErrors, OutputsAndWhich) {
  const std::array<double, 4> x = {1, 2, 3, 4};
  std::array<double, 1> small{};
  const std::array<WindowStat, 2> two = {WindowStat::kMean, WindowStat::kStd};
  ExpectError(ComputeWindowStats<double>(x, two, small).error(), "out must hold");
  const std::array<WindowStat, 1> bad = {static_cast<WindowStat>(99)};
  ExpectError(ComputeWindowStats<double>(x, bad, small).error(), "which holds a value");
  const std::array<WindowStat, 1> centroid = {WindowStat::kSpectralCentroid};
  ExpectError(ComputeWindowStats<double>(x, centroid, small).error(), "spectral_centroid needs");
  // Without the centroid the spectral configuration is not looked at.
  std::vector<Complex<double>> none;
  EXPECT_TRUE(ComputeWindowStats<double>(x, std::span<const WindowStat>(two).first(1), small, SpectralConfig{}, none));
}

TEST(WindowDescriptorErrors, SpectralConfiguration) {
  std::vector<double> x(170, 0.0);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = static_cast<double>(i % 7);
  std::vector<Complex<double>> scratch(1024);
  std::vector<double> out(600);
  auto centroid = [&](SpectralConfig c) { return SpectralCentroid<double>(x, c, scratch); };
  ExpectError(centroid({.sample_rate_hz = 0.0}).error(), "sample_rate_hz");
  ExpectError(centroid({.sample_rate_hz = -100.0}).error(), "sample_rate_hz");
  ExpectError(centroid({.sample_rate_hz = std::numeric_limits<double>::quiet_NaN()}).error(), "sample_rate_hz");
  ExpectError(centroid({.sample_rate_hz = std::numeric_limits<double>::infinity()}).error(), "sample_rate_hz");
  ExpectError(centroid({.sample_rate_hz = 100.0, .nfft = 300}).error(), "nfft must be a power of two");
  ExpectError(centroid({.sample_rate_hz = 100.0, .nfft = 128}).error(), "nfft must be a power of two >= max");
  ExpectError(centroid({.sample_rate_hz = 100.0, .nfft = 256, .window = static_cast<SpectralWindow>(7)}).error(),
              "SpectralConfig.window");
  std::vector<Complex<double>> small(255);
  ExpectError(SpectralCentroid<double>(x, {.sample_rate_hz = 100.0, .nfft = 256}, small).error(), "scratch must hold");
  const std::array<double, 1> one = {1.0};
  ExpectError(SpectralCentroid<double>(one, {.sample_rate_hz = 100.0, .nfft = 1}, scratch).error(), "nfft");
  EXPECT_TRUE(SpectralCentroid<double>(one, {.sample_rate_hz = 100.0, .nfft = 2}, scratch));
  // Power spectrum output.
  std::vector<double> bins(128);
  ExpectError(PowerSpectrum<double>(x, {.sample_rate_hz = 100.0, .nfft = 256}, bins, scratch).error(),
              "out must hold NumSpectrumBins");
  ExpectError(PowerSpectrum<double>(x, {.sample_rate_hz = 100.0, .nfft = 100}, out, scratch).error(), "nfft");
  // Bands.
  const SpectralConfig cfg{.sample_rate_hz = 100.0, .nfft = 256};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (const FrequencyBand b : {FrequencyBand{-1.0, 5.0}, FrequencyBand{5.0, 5.0}, FrequencyBand{6.0, 5.0},
                                FrequencyBand{10.0, 50.5}, FrequencyBand{nan, 5.0}, FrequencyBand{0.0, nan}}) {
    const std::array<FrequencyBand, 2> bands = {FrequencyBand{0.0, 1.0}, b};
    ExpectError(BandEnergies<double>(x, cfg, bands, out, scratch).error(), "bands: each band");
  }
  const std::array<FrequencyBand, 2> ok = {FrequencyBand{0.0, 1.0}, FrequencyBand{1.0, 50.0}};
  std::array<double, 1> one_out{};
  ExpectError(BandEnergies<double>(x, cfg, ok, one_out, scratch).error(), "out must hold one value per band");
  ExpectError(BandEnergies<double>(x, {.sample_rate_hz = 100.0, .nfft = 64}, ok, out, scratch).error(), "nfft");
  EXPECT_TRUE(BandEnergies<double>(x, cfg, ok, out, scratch));
  // Complex FFT.
  std::vector<Complex<double>> data(12);
  ExpectError(ComplexFft<double>(data, scratch).error(), "power of two");
  data.resize(16);
  std::vector<Complex<double>> tw(7);
  ExpectError(ComplexFft<double>(data, tw).error(), "twiddle_scratch");
  std::vector<Complex<double>> no_data;
  ExpectError(ComplexFft<double>(no_data, tw).error(), "power of two");
  // Pearson lengths.
  const std::vector<double> y(169, 1.0);
  ExpectError(PearsonCorrelation<double>(x, y).error(), "y must have the length of x");
}

TEST(WindowDescriptorErrors, StreamConfiguration) {
  using Stream = WindowStream<double, 64>;
  ExpectError(Stream::Make({.window_length = 0, .hop = 1}).error(), "window_length");
  ExpectError(Stream::Make({.window_length = 65, .hop = 1}).error(), "window_length");
  ExpectError(Stream::Make({.window_length = 10, .hop = 0}).error(), "hop");
  EXPECT_TRUE(Stream::Make({.window_length = 64, .hop = 200}));
  // The state is 32-bit: a hop that does not fit is refused, the largest that does is taken.
  constexpr std::size_t kMaxHop = std::numeric_limits<std::uint32_t>::max();
  if constexpr (sizeof(std::size_t) > 4) {
    ExpectError(Stream::Make({.window_length = 8, .hop = kMaxHop + 1}).error(), "hop must be < 2^32");
    ExpectError(MultiWindowStream<double, 4, 64>::Make({.channels = 2, .window_length = 8, .hop = kMaxHop + 1}).error(),
                "hop must be < 2^32");
  }
  EXPECT_EQ(Stream::Make({.window_length = 8, .hop = kMaxHop}).value().hop(), kMaxHop);
  auto s = Stream::Make({.window_length = 8, .hop = 4}).value();
  for (int i = 0; i < 8; ++i) s.Step(i);
  std::array<double, 7> small{};
  ExpectError(s.CopyWindow(small).error(), "out must hold");
  using Multi = MultiWindowStream<double, 4, 64>;
  ExpectError(Multi::Make({.channels = 0, .window_length = 8, .hop = 4}).error(), "channels");
  ExpectError(Multi::Make({.channels = 5, .window_length = 8, .hop = 4}).error(), "channels");
  ExpectError(Multi::Make({.channels = 2, .window_length = 65, .hop = 4}).error(), "window_length");
  ExpectError(Multi::Make({.channels = 2, .window_length = 8, .hop = 0}).error(), "hop");
}

// ---------------------------------------------------------------------------------------------
// Descriptor plans: each statistic alone, and any subset, has the bits of the full set

// Windows of `n` samples that exercise the plans: random at several scales and offsets, constant
// (also +0 / -0 mixed), ties at the extremes, a ramp, signed zeros.
template <class T>
std::vector<std::vector<T>> PlanWindows(std::size_t n, std::uint64_t seed) {
  core::SplitMix64 g(seed);
  std::vector<std::vector<T>> out;
  for (const double scale : {1.0, 1e-3, 1e6}) {
    for (const double offset : {0.0, 9.81, -250.0}) {
      std::vector<T> w(n);
      for (T& v : w) v = static_cast<T>(offset + scale * (2.0 * g.Uniform() - 1.0));
      out.push_back(w);
    }
  }
  out.emplace_back(n, static_cast<T>(3.25));
  out.emplace_back(n, static_cast<T>(-0.0));
  std::vector<T> zeros(n, T(0));
  for (std::size_t i = 1; i < n; i += 2) zeros[i] = static_cast<T>(-0.0);
  out.push_back(zeros);
  std::vector<T> ties(n);
  for (std::size_t i = 0; i < n; ++i) ties[i] = static_cast<T>(static_cast<double>(g.UniformIndex(3)) - 1.0);
  out.push_back(ties);
  std::vector<T> ramp(n);
  for (std::size_t i = 0; i < n; ++i) ramp[i] = static_cast<T>(0.5 * static_cast<double>(i));
  out.push_back(ramp);
  return out;
}

// The stats of kTimeStats a window of n samples can have.
std::vector<WindowStat> StatsFor(std::size_t n) {
  std::vector<WindowStat> v;
  for (const WindowStat s : kTimeStats) {
    if (n >= WindowStatMinSamples(s)) v.push_back(s);
  }
  return v;
}

template <class T>
void ExpectSubsetsEqualTheFullSet(std::span<const T> x, const std::vector<WindowStat>& all, core::SplitMix64& g,
                                  const std::string& what) {
  std::vector<T> full(all.size());
  const auto rf = ComputeWindowStats<T>(x, all, full);
  ASSERT_TRUE(rf) << what << ": " << rf.error().message;
  const auto full_of = [&](WindowStat s) {
    return full[static_cast<std::size_t>(std::find(all.begin(), all.end(), s) - all.begin())];
  };
  // Each statistic alone.
  for (const WindowStat s : all) {
    T v = 0;
    const std::array<WindowStat, 1> one = {s};
    const auto r = ComputeWindowStats<T>(x, one, std::span<T>(&v, 1));
    ASSERT_TRUE(r) << what << " " << WindowStatName(s) << ": " << r.error().message;
    const T want = full_of(s);
    EXPECT_EQ(std::memcmp(&v, &want, sizeof(T)), 0)
        << what << " " << WindowStatName(s) << " alone: " << v << " vs " << want;
  }
  // Every pair, and random subsets (random order, repeats allowed).
  std::vector<std::vector<WindowStat>> subsets;
  for (std::size_t i = 0; i < all.size(); ++i) {
    for (std::size_t j = i + 1; j < all.size(); ++j) subsets.push_back({all[i], all[j]});
  }
  for (int k = 0; k < 40; ++k) {
    std::vector<WindowStat> sub(1 + g.UniformIndex(all.size()));
    for (WindowStat& s : sub) s = all[g.UniformIndex(all.size())];
    subsets.push_back(sub);
  }
  for (const auto& sub : subsets) {
    std::vector<T> got(sub.size());
    const auto r = ComputeWindowStats<T>(x, sub, got);
    ASSERT_TRUE(r) << what << ": " << r.error().message;
    for (std::size_t i = 0; i < sub.size(); ++i) {
      const T want = full_of(sub[i]);
      EXPECT_EQ(std::memcmp(&got[i], &want, sizeof(T)), 0)
          << what << " " << WindowStatName(sub[i]) << " in a subset of " << sub.size();
    }
  }
}

template <class T>
void ExpectPlansKeepTheBits() {
  core::SplitMix64 g(22);
  for (const std::size_t n : {1, 2, 3, 4, 5, 7, 16, 64, 255, 256}) {
    const std::vector<WindowStat> all = StatsFor(n);
    for (const auto& w : PlanWindows<T>(n, 100 + n)) {
      ExpectSubsetsEqualTheFullSet<T>(w, all, g, "n = " + std::to_string(n));
    }
  }
}

TEST(WindowDescriptorPlans, EachStatisticAndEverySubsetHasTheBitsOfTheFullSetDouble) {
  ExpectPlansKeepTheBits<double>();
}

TEST(WindowDescriptorPlans, EachStatisticAndEverySubsetHasTheBitsOfTheFullSetFloat) { ExpectPlansKeepTheBits<float>(); }

TEST(WindowDescriptorPlans, SpectralCentroidWithFewOrManyStatisticsKeepsItsBits) {
  const SpectralConfig cfg{.sample_rate_hz = 100.0, .window = SpectralWindow::kHann};
  std::vector<Complex<double>> scratch(SpectralScratchSize(256));
  for (const std::size_t n : {1, 2, 3, 100, 256}) {
    for (const auto& w : PlanWindows<double>(n, n)) {
      std::vector<WindowStat> all = StatsFor(n);
      all.push_back(WindowStat::kSpectralCentroid);
      std::vector<double> full(all.size());
      ASSERT_TRUE(ComputeWindowStats<double>(w, all, full, cfg, scratch));
      for (const auto& sub :
           std::vector<std::vector<WindowStat>>{{WindowStat::kSpectralCentroid},
                                                {WindowStat::kMin, WindowStat::kSpectralCentroid},
                                                {WindowStat::kRms, WindowStat::kSpectralCentroid, WindowStat::kStd}}) {
        std::vector<double> got(sub.size());
        ASSERT_TRUE(ComputeWindowStats<double>(w, sub, got, cfg, scratch));
        const std::size_t at = sub.size() == 3 ? 1 : sub.size() - 1;  // where spectral_centroid is
        EXPECT_EQ(std::memcmp(&got[at], &full.back(), sizeof(double)), 0) << "n = " << n;
      }
    }
  }
}

// The refusal rule does not depend on what is asked: a NaN or infinite sample anywhere, or a
// window whose sum or sum of squares overflows, is refused for every statistic and subset with
// the same message; a window that passes passes for all (whatever else may overflow).
template <class T>
void ExpectOneRefusalRule(const std::vector<T>& x, bool refused, const std::string& what) {
  const std::vector<WindowStat> all = StatsFor(x.size());
  const auto check = [&](std::span<const WindowStat> which, const std::string& label) {
    std::vector<T> out(which.size());
    const auto r = ComputeWindowStats<T>(x, which, out);
    const bool finite_refusal = !r && std::string_view(r.error().message) ==
                                          "x must be finite (a sample is NaN or infinite, or the sums overflow)";
    EXPECT_EQ(finite_refusal, refused) << what << ", " << label << ": " << (r ? "accepted" : r.error().message);
  };
  check(all, "the full set");
  for (const WindowStat s : all) {
    const std::array<WindowStat, 1> one = {s};
    check(one, std::string(WindowStatName(s)) + " alone");
  }
  const std::array<WindowStat, 2> min_max = {WindowStat::kMin, WindowStat::kMax};
  check(min_max, "min, max");
  const std::array<WindowStat, 2> mean_rms = {WindowStat::kMean, WindowStat::kRms};
  check(mean_rms, "mean, rms");
  const std::array<WindowStat, 0> none{};
  check(none, "nothing");
}

template <class T>
void ExpectRefusalRuleCases() {
  const T nan = std::numeric_limits<T>::quiet_NaN();
  const T inf = std::numeric_limits<T>::infinity();
  const T max = std::numeric_limits<T>::max();
  for (const std::size_t n : {1, 2, 3, 16, 256}) {
    for (std::size_t at : {std::size_t{0}, n / 2, n - 1}) {
      for (const T bad : {nan, inf, -inf}) {
        std::vector<T> x(n, T(1.5));
        x[at] = bad;
        ExpectOneRefusalRule<T>(x, true,
                                "n = " + std::to_string(n) + ", " + std::to_string(bad) + " at " + std::to_string(at));
      }
    }
  }
  // Squares that overflow, alone in a window of 1 or among small samples: refused even for min.
  const T huge = std::sqrt(max) * T(2);
  ExpectOneRefusalRule<T>(std::vector<T>(1, huge), true, "one huge sample");
  std::vector<T> one_huge(16, T(1));
  one_huge[5] = -huge;
  ExpectOneRefusalRule<T>(one_huge, true, "one huge sample among 16");
  // A sum that overflows while no square does not exist in T; a sum of two maximal values does.
  ExpectOneRefusalRule<T>(std::vector<T>(2, max), true, "two maximal samples");
  // Just below the squares' overflow: the bounds cannot decide, the full pass accepts it.
  const T near = std::sqrt(max / T(64)) * T(0.9);
  ExpectOneRefusalRule<T>(std::vector<T>(64, near), false, "64 samples whose squares sum to 0.81 T_max");
  std::vector<T> alternating(64, near);
  for (std::size_t i = 1; i < 64; i += 2) alternating[i] = -near;
  ExpectOneRefusalRule<T>(alternating, false, "alternating, sum of squares 0.81 T_max");
  // Just above it: refused for every statistic.
  ExpectOneRefusalRule<T>(std::vector<T>(64, near * T(1.2)), true, "64 samples whose squares sum to 1.17 T_max");
  // Ordinary large samples pass for all.
  ExpectOneRefusalRule<T>(std::vector<T>(16, std::sqrt(max) / T(1000)), false, "large but fine");
}

TEST(WindowDescriptorPlans, OneRefusalRuleWhateverIsAskedDouble) { ExpectRefusalRuleCases<double>(); }
TEST(WindowDescriptorPlans, OneRefusalRuleWhateverIsAskedFloat) { ExpectRefusalRuleCases<float>(); }

// Many windows at once (side by side in the first pass) give each window's own bits and errors.
template <class T>
void ExpectManyWindowsEqualOneByOne(std::size_t length, std::size_t hop, std::size_t count, std::uint64_t seed) {
  core::SplitMix64 g(seed);
  std::vector<T> x(count == 0 ? 0 : (count - 1) * hop + length);
  for (T& v : x) v = static_cast<T>(9.81 + 0.3 * (2.0 * g.Uniform() - 1.0));
  const std::vector<WindowStat> all = StatsFor(length);
  std::vector<std::vector<WindowStat>> sets = {all};
  for (const WindowStat s : all) sets.push_back({s});
  sets.push_back({WindowStat::kMax, WindowStat::kMin});
  sets.push_back({WindowStat::kRms, WindowStat::kMean, WindowStat::kStd});
  for (const auto& which : sets) {
    std::vector<T> many(count * which.size());
    const auto r = ComputeWindowStatsOfWindows<T>(x, {.length = length, .hop = hop, .count = count}, which, many);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(*r, count);
    std::vector<T> one(which.size());
    for (std::size_t k = 0; k < count; ++k) {
      ASSERT_TRUE(ComputeWindowStats<T>(std::span<const T>(x.data() + k * hop, length), which, one));
      EXPECT_EQ(std::memcmp(one.data(), many.data() + k * which.size(), which.size() * sizeof(T)), 0)
          << "length " << length << " hop " << hop << " window " << k << " of " << count << ", " << which.size()
          << " stats from " << WindowStatName(which[0]);
    }
  }
}

TEST(WindowDescriptorPlans, ManyWindowsAtOnceEqualOneWindowAtATime) {
  ExpectManyWindowsEqualOneByOne<double>(256, 128, 37, 1);  // the benchmark's windows; 37 = 4 * 8 + 5
  ExpectManyWindowsEqualOneByOne<double>(1, 1, 20, 2);
  ExpectManyWindowsEqualOneByOne<double>(2, 1, 17, 3);
  ExpectManyWindowsEqualOneByOne<double>(3, 3, 16, 4);    // rows of a matrix
  ExpectManyWindowsEqualOneByOne<double>(64, 100, 9, 5);  // hop > length: gaps
  ExpectManyWindowsEqualOneByOne<double>(170, 85, 7, 6);  // fewer windows than a lane group
  ExpectManyWindowsEqualOneByOne<double>(5, 2, 0, 7);
  ExpectManyWindowsEqualOneByOne<float>(256, 128, 21, 8);
  ExpectManyWindowsEqualOneByOne<float>(3, 1, 11, 9);
}

// Each lane kernel (the portable 2-lane one and, where the CPU has it, AVX2) gives every window
// the first pass of the serial loop, bit for bit, under every plan.
template <detail::FirstPassPlan kPlan, class T>
void ExpectLaneKernelsEqualTheSerialPass(std::size_t length, std::size_t hop) {
  core::SplitMix64 g(length * 31 + hop);
  std::vector<T> x((detail::kLaneWindows - 1) * hop + length);
  for (T& v : x) v = static_cast<T>(-3.0 + 7.0 * g.Uniform());
  if (x.size() > 5) x[5] = static_cast<T>(-0.0);
  std::array<detail::FirstPass<T>, detail::kLaneWindows> lanes{};
  const auto expect_each_window = [&](const char* kernel) {
    for (std::size_t j = 0; j < detail::kLaneWindows; ++j) {
      const auto want = detail::RunPlannedFirstPass<kPlan>(std::span<const T>(x.data() + j * hop, length));
      const auto& got = lanes[j];
      const std::array<T, 6> a = {want.sum, want.sum_sq, want.sum_abs, want.wl, want.min, want.max};
      const std::array<T, 6> b = {got.sum, got.sum_sq, got.sum_abs, got.wl, got.min, got.max};
      EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(a)), 0)
          << kernel << " plan " << static_cast<int>(kPlan) << " length " << length << " hop " << hop << " window " << j;
      EXPECT_EQ(want.nan, got.nan);
    }
  };
  detail::RunFirstPassLanes<kPlan>(x.data(), length, hop, lanes.data());
  expect_each_window("2 lanes");
#if defined(UNDERFOOT_FIRST_PASS_AVX2)
  if constexpr (std::is_same_v<T, double>) {
    if (detail::FirstPassHasAvx2()) {
      lanes = {};
      detail::RunFirstPassLanesAvx2<kPlan>(x.data(), length, hop, lanes.data());
      expect_each_window("AVX2");
    }
  }
#endif
}

template <class T>
void ExpectEveryLaneKernel(std::size_t length, std::size_t hop) {
  using detail::FirstPassPlan;
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kAll, T>(length, hop);
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kMoments, T>(length, hop);
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kMinMax, T>(length, hop);
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kSumSq, T>(length, hop);
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kSumAbs, T>(length, hop);
  ExpectLaneKernelsEqualTheSerialPass<FirstPassPlan::kWl, T>(length, hop);
}

TEST(WindowDescriptorPlans, LaneKernelsEqualTheSerialPassBitForBit) {
  for (const std::size_t length : {1, 2, 3, 4, 5, 6, 7, 8, 9, 255, 256}) {
    for (const std::size_t hop : {std::size_t{1}, length, length + 3}) {
      ExpectEveryLaneKernel<double>(length, hop);
      ExpectEveryLaneKernel<float>(length, hop);
    }
  }
}

TEST(WindowDescriptorPlans, ManyWindowsReportTheFirstBadWindow) {
  std::vector<double> x(40 * 8 + 16, 2.0);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] += 0.001 * static_cast<double>(i % 7);
  const WindowGrid grid{.length = 16, .hop = 8, .count = 41};
  for (const std::size_t bad_at : {std::size_t{0}, std::size_t{77}, std::size_t{300}, x.size() - 1}) {
    for (const double bad :
         {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), 1e200}) {
      std::vector<double> y = x;
      y[bad_at] = bad;
      const std::size_t first = bad_at < 16 ? 0 : (bad_at - 16) / 8 + 1;  // the first window holding it
      for (const WindowStat s : kTimeStats) {
        const std::array<WindowStat, 1> one = {s};
        std::vector<double> out(grid.count, -1.0);
        std::size_t failed = 999;
        const auto r = ComputeWindowStatsOfWindows<double>(y, grid, one, out, &failed);
        ASSERT_FALSE(r) << WindowStatName(s) << " bad at " << bad_at;
        EXPECT_EQ(failed, first) << WindowStatName(s) << " bad at " << bad_at;
        EXPECT_STREQ(r.error().message, "x must be finite (a sample is NaN or infinite, or the sums overflow)");
        double v = 0;
        for (std::size_t k = 0; k < first; ++k) {
          ASSERT_TRUE(
              ComputeWindowStats<double>(std::span<const double>(y.data() + k * 8, 16), one, std::span<double>(&v, 1)));
          EXPECT_EQ(std::memcmp(&v, &out[k], sizeof(double)), 0) << "window " << k << " before the bad one";
        }
      }
    }
  }
}

TEST(WindowDescriptorPlans, ManyWindowsErrors) {
  const std::vector<double> x(10, 1.0);
  std::vector<double> out(20);
  const std::array<WindowStat, 1> mean = {WindowStat::kMean};
  const std::array<WindowStat, 1> wl = {WindowStat::kWaveformLength};
  const std::array<WindowStat, 1> centroid = {WindowStat::kSpectralCentroid};
  std::size_t failed = 7;
  EXPECT_EQ(*ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 2, .count = 0}, mean, out), 0U);
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 0, .hop = 1, .count = 2}, mean, out).error(),
              "x must not be empty");
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 0, .count = 2}, mean, out).error(),
              "grid.hop must be >= 1");
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 11, .hop = 1, .count = 1}, mean, out).error(),
              "x is shorter");
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 2, .count = 5}, mean, out).error(),
              "x is shorter");
  EXPECT_TRUE(ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 2, .count = 4}, mean, out));
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 2, .count = 4}, mean,
                                                  std::span<double>(out.data(), 3))
                  .error(),
              "out must hold");
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 1, .hop = 1, .count = 10}, wl, out, &failed).error(),
              "wl needs a window of at least 2");
  EXPECT_EQ(failed, 0U);
  ExpectError(ComputeWindowStatsOfWindows<double>(x, {.length = 4, .hop = 2, .count = 4}, centroid, out).error(),
              "spectral_centroid needs");
}

// ---------------------------------------------------------------------------------------------
// Streaming == batch

// An accelerometer-like signal: 9.8 offset, two vibration tones, noise, a slow drift and bursts.
template <class T>
std::vector<T> LongSignal(std::size_t n, std::uint64_t seed) {
  core::SplitMix64 rng(seed);
  std::vector<T> x(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / 100.0;
    double v = 9.8 + 0.4 * std::sin(2 * std::numbers::pi * 3.1 * t) + 0.1 * std::sin(2 * std::numbers::pi * 17.0 * t) +
               0.05 * (rng.Uniform() - 0.5) + 1e-4 * t;
    if ((i / 1000) % 7 == 3) v += 2.0 * (rng.Uniform() - 0.5);
    x[i] = static_cast<T>(v);
  }
  return x;
}

template <class T>
void ExpectStreamEqualsBatch(std::size_t length, std::size_t hop, std::size_t total) {
  const std::vector<T> signal = LongSignal<T>(total, 99);
  auto stream = WindowStream<T, 256>::Make({.window_length = length, .hop = hop}).value();
  const SpectralConfig cfg{.sample_rate_hz = 100.0, .window = SpectralWindow::kHann};
  std::vector<Complex<T>> scratch_s(SpectralScratchSize(ResolveNfft(0, length)));
  std::vector<Complex<T>> scratch_b(scratch_s.size());
  const std::array<FrequencyBand, 3> bands = {{{0.0, 5.0}, {5.0, 20.0}, {20.0, 50.0}}};
  std::size_t windows = 0;
  std::vector<T> copy(length);
  for (std::size_t i = 0; i < total; ++i) {
    if (!stream.Step(signal[i])) continue;
    ++windows;
    ASSERT_GE(i + 1, length);
    ASSERT_EQ((i + 1 - length) % hop, 0U) << "window completed at the wrong sample " << i;
    const std::span<const T> w = stream.Window();
    const std::span<const T> batch(signal.data() + (i + 1 - length), length);
    ASSERT_EQ(w.size(), length);
    ASSERT_TRUE(stream.CopyWindow(copy));
    ASSERT_EQ(std::memcmp(copy.data(), batch.data(), length * sizeof(T)), 0);
    std::array<T, kNumWindowStats> a{}, b{};
    ASSERT_TRUE(ComputeWindowStats<T>(w, kAllWindowStats, a, cfg, scratch_s));
    ASSERT_TRUE(ComputeWindowStats<T>(batch, kAllWindowStats, b, cfg, scratch_b));
    ASSERT_EQ(std::memcmp(a.data(), b.data(), sizeof(a)), 0) << "window ending at sample " << i;
    std::array<T, 3> ea{}, eb{};
    ASSERT_TRUE(BandEnergies<T>(w, cfg, bands, ea, scratch_s));
    ASSERT_TRUE(BandEnergies<T>(batch, cfg, bands, eb, scratch_b));
    ASSERT_EQ(std::memcmp(ea.data(), eb.data(), sizeof(ea)), 0) << "window ending at sample " << i;
  }
  EXPECT_EQ(windows, (total - length) / hop + 1);
  EXPECT_EQ(stream.windows_completed(), windows);
  EXPECT_EQ(stream.samples_pushed(), total);
}

TEST(WindowDescriptorStream, EqualsBatchBitForBitDouble) {
  ExpectStreamEqualsBatch<double>(170, 85, 200000);  // the BorealTC IMU window, half overlap
  ExpectStreamEqualsBatch<double>(11, 5, 5000);      // wheel window
  ExpectStreamEqualsBatch<double>(64, 100, 20000);   // hop > window: gaps
  ExpectStreamEqualsBatch<double>(256, 1, 3000);     // full capacity, every sample
}

TEST(WindowDescriptorStream, EqualsBatchBitForBitFloat) {
  ExpectStreamEqualsBatch<float>(170, 85, 100000);
  ExpectStreamEqualsBatch<float>(3, 1, 1000);
}

TEST(WindowDescriptorStream, FillingResetAndBlock) {
  auto s = WindowStream<double, 8>::Make({.window_length = 4, .hop = 2}).value();
  EXPECT_FALSE(s.full());
  EXPECT_TRUE(s.Window().empty());
  EXPECT_FALSE(s.Step(1));
  EXPECT_FALSE(s.Step(2));
  ASSERT_EQ(s.Window().size(), 2U);
  EXPECT_EQ(s.Window()[1], 2.0);
  EXPECT_FALSE(s.Step(3));
  EXPECT_TRUE(s.Step(4));  // first window at sample L
  EXPECT_TRUE(s.full());
  EXPECT_FALSE(s.Step(5));
  EXPECT_TRUE(s.Step(6));  // then every hop
  const std::vector<double> want = {3, 4, 5, 6};
  EXPECT_EQ(std::vector<double>(s.Window().begin(), s.Window().end()), want);
  s.Reset();
  EXPECT_EQ(s.samples_pushed(), 0U);
  EXPECT_TRUE(s.Window().empty());
  std::vector<std::vector<double>> seen;
  const std::array<double, 7> block = {10, 11, 12, 13, 14, 15, 16};
  s.StepBlock(block, [&](std::span<const double> w) { seen.emplace_back(w.begin(), w.end()); });
  ASSERT_EQ(seen.size(), 2U);
  EXPECT_EQ(seen[0], (std::vector<double>{10, 11, 12, 13}));
  EXPECT_EQ(seen[1], (std::vector<double>{12, 13, 14, 15}));
}

// Channels in lockstep: each channel's window is its batch slice, all complete together.
TEST(WindowDescriptorStream, MultiChannelLockstep) {
  constexpr std::size_t kChannels = 6;
  std::array<std::vector<double>, kChannels> sig;
  for (std::size_t c = 0; c < kChannels; ++c) sig[c] = LongSignal<double>(5000, 100 + c);
  auto m = MultiWindowStream<double, 8, 256>::Make({.channels = kChannels, .window_length = 170, .hop = 85}).value();
  EXPECT_EQ(m.channels(), kChannels);
  std::size_t windows = 0;
  for (std::size_t i = 0; i < 5000; ++i) {
    std::array<double, kChannels> frame{};
    for (std::size_t c = 0; c < kChannels; ++c) frame[c] = sig[c][i];
    if (!m.Step(frame)) continue;
    ++windows;
    ASSERT_EQ((i + 1 - 170) % 85, 0U);
    for (std::size_t c = 0; c < kChannels; ++c) {
      const auto w = m.Window(c);
      ASSERT_EQ(w.size(), 170U);
      ASSERT_EQ(std::memcmp(w.data(), sig[c].data() + (i + 1 - 170), 170 * sizeof(double)), 0) << "channel " << c;
    }
    // A cross-channel descriptor on the lockstep windows.
    const auto r = PearsonCorrelation<double>(m.Window(0), m.Window(1));
    ASSERT_TRUE(r);
    const auto rb = PearsonCorrelation<double>(std::span<const double>(sig[0].data() + (i + 1 - 170), 170),
                                               std::span<const double>(sig[1].data() + (i + 1 - 170), 170));
    ASSERT_EQ(*r, *rb);
  }
  EXPECT_EQ(windows, (5000 - 170) / 85 + 1);
  EXPECT_EQ(m.windows_completed(), windows);
}

}  // namespace
}  // namespace underfoot::features
