#include "underfoot/sim/skin_slide_sim.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <future>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

namespace {

using underfoot::sim::kSkinAxes;
using underfoot::sim::kSkinCells;
using underfoot::sim::kSkinForceSensorsPerCell;
using underfoot::sim::SkinBehaviour;
using underfoot::sim::SkinRecording;
using underfoot::sim::SkinSlideConfig;
using underfoot::sim::SkinSlideSimulator;

constexpr int kSand = 0, kGlass = 1, kSponge = 2, kPaper = 3, kBubble = 4;
constexpr double kLight = 0.5, kHeavy = 1.5;
constexpr int kTrialsPerObject = 4;  // of the protocol's 15: enough for medians, fast in Debug
constexpr double kRate = 250.0;

using Key = std::tuple<int, double, int, SkinBehaviour>;

// Records of the default simulator, generated once and shared by the tests.
const SkinRecording& Cached(const Key& key) {
  static std::mutex mutex;
  static std::map<Key, SkinRecording> cache;
  static const SkinSlideSimulator sim{SkinSlideConfig{}};
  {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  SkinRecording r = sim.Run(std::get<0>(key), std::get<1>(key), std::get<2>(key), std::get<3>(key));
  std::lock_guard<std::mutex> lock(mutex);
  return cache.emplace(key, std::move(r)).first->second;
}

// Trials 0..kTrialsPerObject-1 of one object and behaviour, generated on two threads.
std::vector<const SkinRecording*> Trials(int texture, double weight, SkinBehaviour behaviour) {
  std::vector<std::future<void>> jobs;
  for (int half = 0; half < 2; ++half)
    jobs.push_back(std::async(std::launch::async, [=] {
      for (int t = half; t < kTrialsPerObject; t += 2) Cached({texture, weight, t, behaviour});
    }));
  for (auto& j : jobs) j.get();
  std::vector<const SkinRecording*> out;
  for (int t = 0; t < kTrialsPerObject; ++t) out.push_back(&Cached({texture, weight, t, behaviour}));
  return out;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Power spectral density (Hann-windowed periodogram, mean removed; (m/s^2)^2 / Hz) of x sampled at
// `rate`, at frequencies f_lo..f_hi in steps of df (Hz).
std::vector<double> Psd(std::span<const double> x, double rate, double f_lo, double f_hi, double df) {
  const std::size_t n = x.size();
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= static_cast<double>(n);
  std::vector<double> w(n);
  double w2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    w[i] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(n - 1));
    w2 += w[i] * w[i];
  }
  std::vector<double> out;
  for (double f = f_lo; f <= f_hi + 1e-9; f += df) {
    // exp(-i 2 pi f t_i) by a rotating phasor (no sin / cos per sample).
    const double step_c = std::cos(2.0 * std::numbers::pi * f / rate);
    const double step_s = -std::sin(2.0 * std::numbers::pi * f / rate);
    double pc = 1.0, ps = 0.0, re = 0.0, im = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const double v = w[i] * (x[i] - mean);
      re += v * pc;
      im += v * ps;
      const double nc = pc * step_c - ps * step_s;
      ps = pc * step_s + ps * step_c;
      pc = nc;
    }
    out.push_back((re * re + im * im) / (rate * w2));
  }
  return out;
}

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

// The record from slip onset (+ 20 ms) on, per channel.
std::span<const double> AfterOnset(const SkinRecording& r, std::span<const double> channel) {
  const std::size_t first = static_cast<std::size_t>(std::max(0.0, r.slip_onset_s) * r.rate_hz) + 5;
  return channel.subspan(std::min(first, channel.size() - 32));
}

// Spectrum summed over the three axes of every contacting cell after slip onset.
std::vector<double> ContactSpectrum(const SkinRecording& r, double f_lo, double f_hi, double df) {
  std::vector<double> sum;
  for (int c = 0; c < kSkinCells; ++c) {
    if (!r.in_contact[static_cast<std::size_t>(c)]) continue;
    for (int a = 0; a < kSkinAxes; ++a) {
      const auto p = Psd(AfterOnset(r, r.Accel(c, a)), r.rate_hz, f_lo, f_hi, df);
      if (sum.empty()) sum.assign(p.size(), 0.0);
      for (std::size_t i = 0; i < p.size(); ++i) sum[i] += p[i];
    }
  }
  return sum;
}

// Sum of all force sensors at the end of the record (mean of the last 100 ms): the holding force.
double HoldingForce(const SkinRecording& r) {
  double s = 0.0;
  for (int c = 0; c < kSkinCells; ++c)
    for (int k = 0; k < kSkinForceSensorsPerCell; ++k) {
      const auto ch = r.Force(c, k);
      for (std::size_t i = ch.size() - 25; i < ch.size(); ++i) s += ch[i] / 25.0;
    }
  return s;
}

// RMS of the first difference / sqrt 2: white noise keeps its RMS, slow gravity / drift vanish.
double DiffRms(std::span<const double> x) {
  double s = 0.0;
  for (std::size_t i = 1; i < x.size(); ++i) s += (x[i] - x[i - 1]) * (x[i] - x[i - 1]);
  return std::sqrt(s / (2.0 * static_cast<double>(x.size() - 1)));
}

TEST(SkinSlideSim, SameInputsGiveIdenticalBitsInAnyOrderAndThread) {
  const SkinSlideSimulator a{SkinSlideConfig{}};
  const SkinSlideSimulator b{SkinSlideConfig{}};
  const SkinRecording r1 = a.Run(kBubble, kHeavy, 3, SkinBehaviour::kSliding);
  (void)a.Run(kSand, kLight, 0, SkinBehaviour::kGrip);  // another run in between changes nothing
  auto other_thread =
      std::async(std::launch::async, [&] { return b.Run(kBubble, kHeavy, 3, SkinBehaviour::kSliding); });
  const SkinRecording r2 = other_thread.get();
  EXPECT_EQ(r1.accel, r2.accel);
  EXPECT_EQ(r1.force, r2.force);
  EXPECT_EQ(r1.sliding_speed_m_s, r2.sliding_speed_m_s);
  EXPECT_EQ(r1.in_contact, r2.in_contact);
}

TEST(SkinSlideSim, OtherTrialSeedWeightOrBehaviourDiffers) {
  const SkinSlideSimulator sim{SkinSlideConfig{}};
  SkinSlideConfig seeded;
  seeded.seed = 2;
  const SkinRecording& base = Cached({kSand, kLight, 0, SkinBehaviour::kSliding});
  EXPECT_NE(base.accel, Cached({kSand, kLight, 1, SkinBehaviour::kSliding}).accel);
  EXPECT_NE(base.accel, SkinSlideSimulator(seeded).Run(kSand, kLight, 0, SkinBehaviour::kSliding).accel);
  EXPECT_NE(base.accel, sim.Run(kSand, 0.5000001, 0, SkinBehaviour::kSliding).accel);
  EXPECT_NE(base.force, Cached({kSand, kLight, 0, SkinBehaviour::kGrip}).force);
}

TEST(SkinSlideSim, ShapesAndChannelViews) {
  const SkinRecording& r = Cached({kPaper, kLight, 0, SkinBehaviour::kSliding});
  EXPECT_EQ(r.texture, kPaper);
  EXPECT_EQ(r.weight_kg, kLight);
  EXPECT_EQ(r.trial, 0);
  EXPECT_EQ(r.behaviour, SkinBehaviour::kSliding);
  EXPECT_EQ(r.rate_hz, kRate);
  ASSERT_EQ(r.samples, 250u);
  ASSERT_EQ(r.accel.size(), 14u * 3u * 250u);
  ASSERT_EQ(r.force.size(), 14u * 3u * 250u);
  const auto ch = r.Accel(9, 2);
  ASSERT_EQ(ch.size(), 250u);
  EXPECT_EQ(ch.data(), r.accel.data() + (9 * 3 + 2) * 250);
  EXPECT_EQ(r.Force(13, 1).data(), r.force.data() + (13 * 3 + 1) * 250);
  EXPECT_THROW((void)r.Accel(14, 0), std::out_of_range);
  EXPECT_THROW((void)r.Accel(0, 3), std::out_of_range);
  EXPECT_THROW((void)r.Force(-1, 0), std::out_of_range);
  EXPECT_THROW((void)r.Force(0, 3), std::out_of_range);
  EXPECT_GE(r.slip_onset_s, 0.0);
  EXPECT_GT(r.sliding_speed_m_s, 0.0);
  const SkinRecording& g = Cached({kPaper, kLight, 0, SkinBehaviour::kGrip});
  EXPECT_EQ(g.sliding_speed_m_s, 0.0);
  EXPECT_EQ(g.slip_onset_s, -1.0);

  // Other clock and length; an unseen weight.
  SkinSlideConfig cfg;
  cfg.rate_hz = 500.0;
  cfg.duration_s = 0.4;
  const SkinRecording s = SkinSlideSimulator(cfg).Run(kBubble, 0.7, 20, SkinBehaviour::kSliding);
  EXPECT_EQ(s.samples, 200u);
  EXPECT_EQ(s.accel.size(), 14u * 3u * 200u);
  EXPECT_EQ(s.rate_hz, 500.0);
}

TEST(SkinSlideSim, ConfigErrorsNameTheField) {
  auto expect_named = [](const SkinSlideConfig& c, const std::string& field) {
    try {
      SkinSlideSimulator sim(c);
      ADD_FAILURE() << "no exception for " << field;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    }
  };
  const auto with = [](auto edit) {
    SkinSlideConfig c;
    edit(c);
    return c;
  };
  expect_named(with([](SkinSlideConfig& c) { c.rate_hz = 0.0; }), "rate_hz");
  expect_named(with([](SkinSlideConfig& c) { c.rate_hz = std::nan(""); }), "rate_hz");
  expect_named(with([](SkinSlideConfig& c) { c.duration_s = -1.0; }), "duration_s");
  expect_named(with([](SkinSlideConfig& c) { c.duration_s = 0.01; }), "duration_s");  // < 16 samples
  expect_named(with([](SkinSlideConfig& c) { c.noise_scale = -0.1; }), "noise_scale");
  expect_named(with([](SkinSlideConfig& c) { c.internal_oversampling = 7; }), "internal_oversampling");
  expect_named(with([](SkinSlideConfig& c) { c.internal_oversampling = 2; }), "internal_oversampling");
  expect_named(with([](SkinSlideConfig& c) { c.open_speed_mm_s = 0.0; }), "open_speed_mm_s");
  expect_named(with([](SkinSlideConfig& c) { c.close_speed_mm_s = 0.5; }), "close_speed_mm_s");
  expect_named(with([](SkinSlideConfig& c) { c.skin_drag_n_s_m = 0.0; }), "skin_drag_n_s_m");
  expect_named(with([](SkinSlideConfig& c) { c.accel_noise_mg = -1.0; }), "accel_noise_mg");
  expect_named(with([](SkinSlideConfig& c) { c.force_noise_n = std::nan(""); }), "force_noise_n");
}

TEST(SkinSlideSim, RunArgumentErrorsNameTheArgument) {
  const SkinSlideSimulator sim{SkinSlideConfig{}};
  auto expect_named = [&](int texture, double weight, int trial, const std::string& name) {
    try {
      (void)sim.Run(texture, weight, trial, SkinBehaviour::kGrip);
      ADD_FAILURE() << "no exception for " << name;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  };
  expect_named(-1, kLight, 0, "texture");
  expect_named(5, kLight, 0, "texture");
  expect_named(0, 0.0, 0, "weight_kg");
  expect_named(0, -1.0, 0, "weight_kg");
  expect_named(0, 5.01, 0, "weight_kg");
  expect_named(0, std::nan(""), 0, "weight_kg");
  expect_named(0, kLight, -1, "trial");
  EXPECT_THROW((void)sim.Run(0, kLight, 0, static_cast<SkinBehaviour>(7)), std::invalid_argument);
  EXPECT_NO_THROW((void)sim.Run(0, 5.0, 1000, SkinBehaviour::kGrip));
}

TEST(SkinSlideSim, HeavierObjectsSlideFaster) {
  for (int texture = 0; texture < 5; ++texture) {
    std::vector<double> light, heavy;
    for (const auto* r : Trials(texture, kLight, SkinBehaviour::kSliding)) light.push_back(r->sliding_speed_m_s);
    for (const auto* r : Trials(texture, kHeavy, SkinBehaviour::kSliding)) heavy.push_back(r->sliding_speed_m_s);
    EXPECT_GT(Median(heavy), 1.5 * Median(light)) << texture;
    // Plausible speeds for a held object slipping out (cm/s, not free fall).
    EXPECT_GT(Median(light), 0.005) << texture;
    EXPECT_LT(Median(heavy), 0.5) << texture;
  }
}

TEST(SkinSlideSim, BubbleFrequencyScalesWithSlidingSpeed) {
  // Bubble pitch ~10 mm: the dominant frequency is the bump rate v / pitch.
  std::vector<double> speed, freq;
  for (double w : {kLight, kHeavy}) {
    for (const auto* r : Trials(kBubble, w, SkinBehaviour::kSliding)) {
      const auto p = ContactSpectrum(*r, 1.0, 40.0, 0.25);
      const std::size_t peak = static_cast<std::size_t>(std::max_element(p.begin(), p.end()) - p.begin());
      speed.push_back(r->sliding_speed_m_s);
      freq.push_back(1.0 + 0.25 * static_cast<double>(peak));
    }
  }
  const std::size_t n = speed.size();
  double mv = 0, mf = 0;
  for (std::size_t i = 0; i < n; ++i) {
    mv += speed[i] / static_cast<double>(n);
    mf += freq[i] / static_cast<double>(n);
  }
  double cvf = 0, cvv = 0, cff = 0;
  std::vector<double> ratio;
  for (std::size_t i = 0; i < n; ++i) {
    cvf += (speed[i] - mv) * (freq[i] - mf);
    cvv += (speed[i] - mv) * (speed[i] - mv);
    cff += (freq[i] - mf) * (freq[i] - mf);
    ratio.push_back(freq[i] / (speed[i] / 0.010));
  }
  EXPECT_GT(cvf / std::sqrt(cvv * cff), 0.8);
  EXPECT_GT(Median(ratio), 0.75);
  EXPECT_LT(Median(ratio), 1.35);
}

TEST(SkinSlideSim, SandPaperVibratesHigherThanSponge) {
  auto centroids = [](int texture) {
    std::vector<double> out;
    for (double w : {kLight, kHeavy})
      for (const auto* r : Trials(texture, w, SkinBehaviour::kSliding)) {
        const auto p = ContactSpectrum(*r, 2.0, 125.0, 1.0);
        double num = 0.0, den = 0.0;
        for (std::size_t i = 0; i < p.size(); ++i) {
          num += (2.0 + static_cast<double>(i)) * p[i];
          den += p[i];
        }
        out.push_back(num / den);
      }
    return out;
  };
  const double sand = Median(centroids(kSand));
  const double sponge = Median(centroids(kSponge));
  EXPECT_GT(sand, sponge + 20.0) << sand << " vs " << sponge;
}

TEST(SkinSlideSim, NoContentAliasesIntoTheBand) {
  // Sand paper at the high weight: the most content near and above the Nyquist frequency.
  std::vector<const SkinRecording*> runs = Trials(kSand, kHeavy, SkinBehaviour::kSliding);
  double above = 0.0, total = 0.0;
  for (const auto* r : runs) {
    const auto p = ContactSpectrum(*r, 2.0, 125.0, 1.0);
    for (std::size_t i = 0; i < p.size(); ++i) {
      total += p[i];
      if (2.0 + static_cast<double>(i) > 110.0) above += p[i];
    }
  }
  EXPECT_LT(above / total, 0.05);
  // The same records, noise-free, at 250 and at 500 Hz: there is content above 125 Hz, yet the
  // 250 Hz record's band below 90 Hz carries the same power as the 500 Hz one (nothing folded in).
  SkinSlideConfig slow_cfg, fast_cfg;
  slow_cfg.noise_scale = fast_cfg.noise_scale = 0.0;
  fast_cfg.rate_hz = 500.0;
  const SkinSlideSimulator slow_sim(slow_cfg), fast_sim(fast_cfg);
  double band_250 = 0.0, band_500 = 0.0, high_500 = 0.0;
  for (int t = 0; t < 2; ++t) {
    const SkinRecording slow = slow_sim.Run(kSand, kHeavy, t, SkinBehaviour::kSliding);
    const SkinRecording quick = fast_sim.Run(kSand, kHeavy, t, SkinBehaviour::kSliding);
    for (int c = 0; c < kSkinCells; ++c) {
      if (!slow.in_contact[static_cast<std::size_t>(c)]) continue;
      for (int a = 0; a < kSkinAxes; ++a) {
        band_250 += Mean(Psd(slow.Accel(c, a), 250.0, 20.0, 90.0, 2.0));
        band_500 += Mean(Psd(quick.Accel(c, a), 500.0, 20.0, 90.0, 2.0));
        high_500 += Mean(Psd(quick.Accel(c, a), 500.0, 130.0, 170.0, 4.0));
      }
    }
  }
  EXPECT_GT(high_500, 0.1 * band_500) << high_500 << " vs " << band_500;  // content above 125 Hz exists
  EXPECT_LT(band_250, 1.3 * band_500) << band_250 << " vs " << band_500;
  EXPECT_GT(band_250, 0.7 * band_500) << band_250 << " vs " << band_500;
}

TEST(SkinSlideSim, GripForceGrowsWithWeight) {
  for (int texture = 0; texture < 5; ++texture) {
    std::vector<double> light, heavy;
    for (const auto* r : Trials(texture, kLight, SkinBehaviour::kGrip)) light.push_back(HoldingForce(*r));
    for (const auto* r : Trials(texture, kHeavy, SkinBehaviour::kGrip)) heavy.push_back(HoldingForce(*r));
    EXPECT_GT(Median(heavy), 1.5 * Median(light)) << texture;
  }
}

TEST(SkinSlideSim, ForcesAreNonNegativeAndAllChannelsFinite) {
  for (int texture : {kSand, kGlass, kSponge, kPaper, kBubble})
    for (SkinBehaviour b : {SkinBehaviour::kSliding, SkinBehaviour::kGrip})
      for (const auto* r : Trials(texture, kHeavy, b)) {
        for (double f : r->force) {
          ASSERT_TRUE(std::isfinite(f));
          ASSERT_GE(f, 0.0);
        }
        for (double a : r->accel) ASSERT_TRUE(std::isfinite(a));
      }
}

TEST(SkinSlideSim, CellsOutOfContactCarryOnlyNoise) {
  // accel_noise_mg = 3 (0.029 m/s^2) plus 3.9 mg quantisation steps; force noise 0.01 N clamped at 0.
  int quiet_cells = 0;
  double loud = 0.0;
  for (int texture : {kSand, kBubble})
    for (const auto* r : Trials(texture, kHeavy, SkinBehaviour::kSliding))
      for (int c = 0; c < kSkinCells; ++c) {
        if (r->in_contact[static_cast<std::size_t>(c)]) {
          for (int a = 0; a < kSkinAxes; ++a) loud = std::max(loud, DiffRms(r->Accel(c, a)));
          continue;
        }
        ++quiet_cells;
        for (int a = 0; a < kSkinAxes; ++a) EXPECT_LT(DiffRms(r->Accel(c, a)), 0.045) << c << " " << a;
        for (int k = 0; k < kSkinForceSensorsPerCell; ++k) {
          double mean = 0.0;
          for (double f : r->Force(c, k)) mean += f / static_cast<double>(r->samples);
          EXPECT_LT(mean, 0.01);
        }
      }
  EXPECT_GT(quiet_cells, 0);
  EXPECT_GT(loud, 0.3);  // contacting cells do vibrate
}

}  // namespace
