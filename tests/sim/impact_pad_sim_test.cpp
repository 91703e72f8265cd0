#include "underfoot/sim/impact_pad_sim.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <future>
#include <map>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace {

using underfoot::sim::ImpactContactInterval;
using underfoot::sim::ImpactPadRecording;
using underfoot::sim::ImpactPadSimConfig;
using underfoot::sim::ImpactPadSimulator;
using underfoot::sim::kImpactPadHeelFirstCell;
using underfoot::sim::kImpactPadTactileCells;

constexpr int kWood = 0, kFoam = 1, kGravel = 2, kRug = 3, kMetal = 4, kConcrete = 5, kDryMulch = 6, kWetMulch = 7,
              kDrySeeds = 8, kWetSeeds = 9;

// Full protocol runs (25 impacts), generated once per (terrain, trial, set) and shared by the tests.
const ImpactPadRecording& CachedRun(int terrain, int trial, int set) {
  static std::mutex mutex;
  static std::map<std::tuple<int, int, int>, ImpactPadRecording> cache;
  static const ImpactPadSimulator sim{ImpactPadSimConfig{}};
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find({terrain, trial, set});
    if (it != cache.end()) return it->second;
  }
  ImpactPadRecording r = sim.Run(terrain, trial, set);
  std::lock_guard<std::mutex> lock(mutex);
  return cache.emplace(std::make_tuple(terrain, trial, set), std::move(r)).first->second;
}

// Six runs of one terrain (trial 0 sets 0..3, trial 1 sets 0..1), generated in parallel.
std::vector<const ImpactPadRecording*> Runs(int terrain) {
  std::vector<std::future<const ImpactPadRecording*>> jobs;
  for (const auto& [trial, set] : {std::pair{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 0}, {1, 1}})
    jobs.push_back(std::async(std::launch::async, [=, t = trial, s = set] { return &CachedRun(terrain, t, s); }));
  std::vector<const ImpactPadRecording*> runs;
  for (auto& j : jobs) runs.push_back(j.get());
  return runs;
}

double Sum(const underfoot::sim::ImpactPadSlowFrame& f, std::size_t first, std::size_t count) {
  double s = 0.0;
  for (std::size_t i = first; i < first + count; ++i) s += f.tactile_kpa[i];
  return s;
}

// Mean heel-strip sum over the slow frames in [t0, t1).
double MeanHeelSum(const ImpactPadRecording& r, double t0, double t1) {
  double s = 0.0;
  int n = 0;
  for (const auto& f : r.slow) {
    if (f.time_s >= t0 && f.time_s < t1) {
      s += Sum(f, kImpactPadHeelFirstCell, 6);
      ++n;
    }
  }
  return n > 0 ? s / n : std::nan("");
}

// Per impact: peak of the heel-strip sum above the 0.3 s before contact (a simple statistic).
std::vector<double> PeakHeelSums(const ImpactPadRecording& r) {
  std::vector<double> out;
  for (const auto& c : r.contacts) {
    const double base = MeanHeelSum(r, c.start_s - 0.3, c.start_s - 0.02);
    double peak = -1e9;
    for (const auto& f : r.slow)
      if (f.time_s >= c.start_s && f.time_s <= c.end_s)
        peak = std::max(peak, Sum(f, kImpactPadHeelFirstCell, 6) - base);
    out.push_back(peak);
  }
  return out;
}

std::size_t FastIndex(const ImpactPadRecording& r, double t) {
  return std::min(r.fast.size(), static_cast<std::size_t>(std::max(0.0, t * r.fast_rate_hz)));
}

// Energy of the first difference (a crude high-pass, weights the kHz range) over [t0, t1).
double DiffEnergy(const ImpactPadRecording& r, double t0, double t1) {
  double e = 0.0;
  for (std::size_t m = FastIndex(r, t0) + 1; m < FastIndex(r, t1); ++m) {
    const double d = static_cast<double>(r.fast[m].acoustic) - r.fast[m - 1].acoustic;
    e += d * d;
  }
  return e;
}

// Per impact: high-passed acoustic energy from contact to 0.3 s after it, minus the ambient energy
// expected over that length (rate from the 0.4 s before contact): the impact's own sound.
std::vector<double> ImpactSoundEnergy(const ImpactPadRecording& r) {
  std::vector<double> out;
  for (const auto& c : r.contacts) {
    const double noise_rate = DiffEnergy(r, c.start_s - 0.45, c.start_s - 0.05) / 0.4;
    const double t0 = c.start_s - 0.02;
    const double t1 = c.end_s + 0.3;
    out.push_back(DiffEnergy(r, t0, t1) - noise_rate * (t1 - t0));
  }
  return out;
}

double MeanCapacitive(const ImpactPadRecording& r, double t0, double t1) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t m = FastIndex(r, t0); m < FastIndex(r, t1); ++m, ++n) s += r.fast[m].capacitive;
  return n > 0 ? s / static_cast<double>(n) : std::nan("");
}

// Per impact: mean capacitive reading during the hold minus the 0.3 s before contact (zero-aligned).
std::vector<double> CapacitiveRise(const ImpactPadRecording& r) {
  std::vector<double> out;
  for (const auto& c : r.contacts)
    out.push_back(MeanCapacitive(r, c.peak_time_s, c.peak_time_s + 0.4) -
                  MeanCapacitive(r, c.start_s - 0.35, c.start_s - 0.05));
  return out;
}

template <typename F>
std::vector<double> Pool(const std::vector<const ImpactPadRecording*>& runs, F stat) {
  std::vector<double> all;
  for (const auto* r : runs) {
    const auto v = stat(*r);
    all.insert(all.end(), v.begin(), v.end());
  }
  return all;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

double Median(const std::vector<double>& v) { return Quantile(v, 0.5); }

// Fraction of `a` inside the 10-90 % range of `b`.
double FractionInside(const std::vector<double>& a, const std::vector<double>& b) {
  const double lo = Quantile(b, 0.1), hi = Quantile(b, 0.9);
  const auto n = std::count_if(a.begin(), a.end(), [&](double x) { return x >= lo && x <= hi; });
  return static_cast<double>(n) / static_cast<double>(a.size());
}

template <typename T>
bool SameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

TEST(ImpactPadSim, SameSeedAndRunGiveIdenticalBits) {
  ImpactPadSimConfig config;
  config.impacts_per_run = 3;
  const ImpactPadSimulator sim(config);
  for (int terrain : {kGravel, kMetal, kWetSeeds}) {
    const auto a = sim.Run(terrain, 2, 1);
    const auto b = ImpactPadSimulator(config).Run(terrain, 2, 1);
    EXPECT_TRUE(SameBits(a.slow, b.slow)) << terrain;
    EXPECT_TRUE(SameBits(a.fast, b.fast)) << terrain;
    EXPECT_TRUE(SameBits(a.contacts, b.contacts)) << terrain;
    EXPECT_EQ(a.terrain, terrain);
    EXPECT_EQ(a.trial, 2);
    EXPECT_EQ(a.set, 1);
  }
}

TEST(ImpactPadSim, OtherRunOrSeedDiffers) {
  ImpactPadSimConfig config;
  config.impacts_per_run = 3;
  const ImpactPadSimulator sim(config);
  const auto base = sim.Run(kGravel, 0, 0);
  config.seed = 2;
  const auto other_seed = ImpactPadSimulator(config).Run(kGravel, 0, 0);
  for (const auto& other : {sim.Run(kGravel, 0, 1), sim.Run(kGravel, 1, 0), sim.Run(kDryMulch, 0, 0), other_seed}) {
    EXPECT_FALSE(SameBits(base.fast, other.fast));
    EXPECT_FALSE(SameBits(base.slow, other.slow));
  }
}

TEST(ImpactPadSim, ClocksAreThirtyEightHertzAndAudioRate) {
  const auto& r = CachedRun(kWood, 0, 0);
  ASSERT_GT(r.slow.size(), 100U);
  ASSERT_GT(r.fast.size(), 100000U);
  EXPECT_EQ(r.slow_rate_hz, 38.0);
  EXPECT_EQ(r.fast_rate_hz, 44100.0);
  EXPECT_GE(r.slow[0].time_s, 0.0);
  EXPECT_LT(r.slow[0].time_s, 1.0 / 38.0);
  for (std::size_t n = 1; n < r.slow.size(); ++n)
    ASSERT_NEAR(r.slow[n].time_s - r.slow[n - 1].time_s, 1.0 / 38.0, 1e-9) << n;
  for (std::size_t m = 0; m < r.fast.size(); m += 997) ASSERT_NEAR(r.fast[m].time_s, m / 44100.0, 1e-9) << m;
  // Both streams cover the same span.
  EXPECT_NEAR(r.slow.back().time_s, r.fast.back().time_s, 1.0 / 38.0);
}

TEST(ImpactPadSim, OneContactPerImpactSpacedByTheRigCycle) {
  for (int terrain = 0; terrain < 10; ++terrain) {
    const auto& r = CachedRun(terrain, 0, terrain % 4);
    ASSERT_EQ(r.contacts.size(), 25U) << terrain;
    for (std::size_t k = 0; k < r.contacts.size(); ++k) {
      const auto& c = r.contacts[k];
      EXPECT_LT(c.start_s, c.peak_time_s) << terrain << " impact " << k;
      EXPECT_LE(c.peak_time_s, c.end_s) << terrain << " impact " << k;
      // Press + 0.5 s hold + release: longer than the hold, shorter than 2 s.
      EXPECT_GT(c.end_s - c.start_s, 0.55) << terrain << " impact " << k;
      EXPECT_LT(c.end_s - c.start_s, 2.0) << terrain << " impact " << k;
      if (k > 0) {
        // At least the 0.5 s pause between impacts; a cycle is under 3 s.
        EXPECT_GT(c.start_s - r.contacts[k - 1].end_s, 0.5) << terrain << " impact " << k;
        EXPECT_LT(c.start_s - r.contacts[k - 1].start_s, 3.0) << terrain << " impact " << k;
      }
    }
    EXPECT_GT(r.contacts.front().start_s, 0.5) << "lead-in";
    EXPECT_GT(r.fast.back().time_s, r.contacts.back().end_s + 0.3) << "pause after the last impact";
  }
}

TEST(ImpactPadSim, PeakForceIsTheRigTarget) {
  for (int terrain = 0; terrain < 10; ++terrain) {
    for (const auto& c : CachedRun(terrain, 0, terrain % 4).contacts) {
      EXPECT_NEAR(c.peak_force_n, 250.0, 0.05 * 250.0) << terrain;
    }
  }
}

TEST(ImpactPadSim, TactileSumRisesDuringContactAndReturnsBetween) {
  for (int terrain = 0; terrain < 10; ++terrain) {
    const auto& r = CachedRun(terrain, 1, terrain % 4);
    for (std::size_t k = 0; k + 1 < r.contacts.size(); ++k) {
      const auto& c = r.contacts[k];
      const double before = MeanHeelSum(r, c.start_s - 0.3, c.start_s - 0.02);
      const double hold = MeanHeelSum(r, c.peak_time_s, c.peak_time_s + 0.3);
      const double after = MeanHeelSum(r, c.end_s + 0.15, r.contacts[k + 1].start_s - 0.05);
      EXPECT_GT(hold - before, 3.0) << terrain << " impact " << k;             // kPa, even on foam
      EXPECT_LT(std::abs(after - before), 0.8) << terrain << " impact " << k;  // back near baseline
      // Nothing loads the cells before contact: the sum at contact start is the baseline.
    }
  }
}

TEST(ImpactPadSim, SoftTerrainSpreadsTheLoadOffTheCells) {
  const auto metal = Pool(Runs(kMetal), PeakHeelSums);
  const auto foam = Pool(Runs(kFoam), PeakHeelSums);
  // Clearly different pair: the distributions do not overlap at all.
  EXPECT_GT(*std::min_element(metal.begin(), metal.end()), 2.0 * *std::max_element(foam.begin(), foam.end()));
}

TEST(ImpactPadSim, RugAndFoamAreAcousticallyQuietMetalRings) {
  const double metal = Median(Pool(Runs(kMetal), ImpactSoundEnergy));
  const double rug = Median(Pool(Runs(kRug), ImpactSoundEnergy));
  const double foam = Median(Pool(Runs(kFoam), ImpactSoundEnergy));
  const double wood = Median(Pool(Runs(kWood), ImpactSoundEnergy));
  EXPECT_GT(metal, 0.0);
  EXPECT_GT(metal, 50.0 * std::max(rug, 1e-4 * metal));
  EXPECT_GT(metal, 50.0 * std::max(foam, 1e-4 * metal));
  EXPECT_GT(wood, 10.0 * std::max(rug, 1e-4 * wood));
  EXPECT_GT(metal, wood);
}

TEST(ImpactPadSim, WetTerrainsRaiseTheCapacitiveDischargeTime) {
  for (const auto& [dry, wet] : {std::pair{kDrySeeds, kWetSeeds}, std::pair{kDryMulch, kWetMulch}}) {
    const auto d = Pool(Runs(dry), CapacitiveRise);
    const auto w = Pool(Runs(wet), CapacitiveRise);
    EXPECT_GT(Quantile(w, 0.05), Quantile(d, 0.95)) << dry << " vs " << wet;
    EXPECT_GT(Median(w), 3.0 * Median(d)) << dry << " vs " << wet;
  }
}

TEST(ImpactPadSim, GravelAndDryMulchOverlapInSimpleStatistics) {
  const auto gravel_runs = Runs(kGravel);
  const auto mulch_runs = Runs(kDryMulch);
  const auto g_peak = Pool(gravel_runs, PeakHeelSums);
  const auto m_peak = Pool(mulch_runs, PeakHeelSums);
  const auto g_sound = Pool(gravel_runs, ImpactSoundEnergy);
  const auto m_sound = Pool(mulch_runs, ImpactSoundEnergy);
  // A good share of each lies inside the other's central range: neither statistic separates them.
  EXPECT_GT(FractionInside(g_peak, m_peak), 0.3);
  EXPECT_GT(FractionInside(m_peak, g_peak), 0.3);
  EXPECT_GT(FractionInside(g_sound, m_sound), 0.3);
  EXPECT_GT(FractionInside(m_sound, g_sound), 0.3);
  // Both are crunchy: louder than the rug by far.
  const double rug = Median(Pool(Runs(kRug), ImpactSoundEnergy));
  EXPECT_GT(Median(g_sound), 10.0 * std::max(rug, 1e-3));
  EXPECT_GT(Median(m_sound), 10.0 * std::max(rug, 1e-3));
}

TEST(ImpactPadSim, GranularBedCompactsOverConsecutiveImpacts) {
  // Press time (contact to peak force) shrinks as the bed compacts and stiffens; wood does not.
  auto press_ratio = [](int terrain) {
    std::vector<double> ratios;
    for (const auto* r : Runs(terrain)) {
      double first = 0.0, last = 0.0;
      for (std::size_t k = 0; k < 5; ++k) {
        first += r->contacts[k].peak_time_s - r->contacts[k].start_s;
        last += r->contacts[20 + k].peak_time_s - r->contacts[20 + k].start_s;
      }
      ratios.push_back(last / first);
    }
    return Median(ratios);
  };
  EXPECT_LT(press_ratio(kGravel), 0.93);
  EXPECT_NEAR(press_ratio(kWood), 1.0, 0.03);
}

TEST(ImpactPadSim, TactileBaselineDriftsLinearly) {
  const auto& r = CachedRun(kConcrete, 0, 2);
  // Non-contact frames: at least 0.2 s away from any contact.
  std::vector<std::size_t> idx;
  for (std::size_t n = 0; n < r.slow.size(); ++n) {
    const double t = r.slow[n].time_s;
    const bool near = std::any_of(r.contacts.begin(), r.contacts.end(), [&](const ImpactContactInterval& c) {
      return t > c.start_s - 0.2 && t < c.end_s + 0.2;
    });
    if (!near) idx.push_back(n);
  }
  ASSERT_GT(idx.size(), 200U);
  int significant = 0;
  std::vector<double> slopes;
  for (std::size_t cell = 0; cell < kImpactPadTactileCells; ++cell) {
    double st = 0, sy = 0, stt = 0, sty = 0;
    const double n = static_cast<double>(idx.size());
    for (std::size_t i : idx) {
      const double t = r.slow[i].time_s, y = r.slow[i].tactile_kpa[cell];
      st += t, sy += y, stt += t * t, sty += t * y;
    }
    const double slope = (n * sty - st * sy) / (n * stt - st * st);
    const double intercept = (sy - slope * st) / n;
    double sse = 0;
    for (std::size_t i : idx) {
      const double e = r.slow[i].tactile_kpa[cell] - (intercept + slope * r.slow[i].time_s);
      sse += e * e;
    }
    const double se = std::sqrt(sse / (n - 2.0) / (stt - st * st / n));
    if (std::abs(slope) > 5.0 * se) ++significant;
    slopes.push_back(slope);
  }
  EXPECT_GE(significant, 6);
  // Per-cell drift: the slopes differ between cells.
  EXPECT_GT(*std::max_element(slopes.begin(), slopes.end()) - *std::min_element(slopes.begin(), slopes.end()), 1e-3);
}

TEST(ImpactPadSim, MicrophoneNoiseIsPresentAndStationaryBetweenImpacts) {
  const auto& r = CachedRun(kFoam, 0, 1);
  std::vector<double> rms;
  for (std::size_t k = 1; k < r.contacts.size(); ++k) {
    const double t0 = r.contacts[k - 1].end_s + 0.1, t1 = r.contacts[k].start_s - 0.05;
    double s = 0, ss = 0;
    std::size_t n = 0;
    for (std::size_t m = FastIndex(r, t0); m < FastIndex(r, t1); ++m, ++n) {
      s += r.fast[m].acoustic;
      ss += static_cast<double>(r.fast[m].acoustic) * r.fast[m].acoustic;
    }
    const double mean = s / static_cast<double>(n);
    rms.push_back(std::sqrt(ss / static_cast<double>(n) - mean * mean));
  }
  const auto [lo, hi] = std::minmax_element(rms.begin(), rms.end());
  EXPECT_GT(*lo, 1e-3);
  EXPECT_LT(*hi / *lo, 1.5);
  // The capacitive line is noisy too: the same drive phase does not give the same reading.
  const ImpactPadRecording& w = CachedRun(kWood, 0, 0);
  double diff = 0.0;
  for (std::size_t m = 1000; m < 3000; ++m) diff += std::abs(w.fast[m].capacitive - w.fast[m + 441].capacitive);
  EXPECT_GT(diff / 2000.0, 1e-3);  // 441 samples = 20 ms = 20 drive periods apart
}

TEST(ImpactPadSim, AccelerometerSeesImpactsAndGravity) {
  const auto& r = CachedRun(kGravel, 0, 0);
  double rest = 0;
  int n = 0;
  for (const auto& f : r.slow)
    if (f.time_s < 0.4) rest += f.accel_g[2], ++n;
  EXPECT_NEAR(rest / n, 1.0, 0.1);
  // Collapses of the bed kick the pad sideways: the x axis varies more in contact than at rest.
  auto var_x = [&](double t0, double t1) {
    double s = 0, ss = 0;
    int m = 0;
    for (const auto& f : r.slow)
      if (f.time_s >= t0 && f.time_s < t1) s += f.accel_g[0], ss += f.accel_g[0] * f.accel_g[0], ++m;
    return ss / m - (s / m) * (s / m);
  };
  double contact = 0, quiet = 0;
  for (std::size_t k = 1; k < r.contacts.size(); ++k) {
    contact += var_x(r.contacts[k].start_s, r.contacts[k].peak_time_s + 0.2);
    quiet += var_x(r.contacts[k - 1].end_s + 0.1, r.contacts[k].start_s - 0.05);
  }
  EXPECT_GT(contact, 2.0 * quiet);
}

TEST(ImpactPadSim, InvalidInputsAreRejectedByName) {
  auto message = [](auto fn) {
    try {
      fn();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  ImpactPadSimConfig bad;
  bad.impacts_per_run = 0;
  EXPECT_NE(message([&] { ImpactPadSimulator s(bad); }).find("impacts_per_run"), std::string::npos);
  bad = ImpactPadSimConfig{};
  bad.fast_rate_hz = 10.0;
  EXPECT_NE(message([&] { ImpactPadSimulator s(bad); }).find("fast_rate_hz"), std::string::npos);
  const ImpactPadSimulator sim{ImpactPadSimConfig{}};
  EXPECT_NE(message([&] { (void)sim.Run(10, 0, 0); }).find("terrain"), std::string::npos);
  EXPECT_NE(message([&] { (void)sim.Run(0, -1, 0); }).find("trial"), std::string::npos);
  EXPECT_NE(message([&] { (void)sim.Run(0, 0, -1); }).find("set"), std::string::npos);
}

}  // namespace
