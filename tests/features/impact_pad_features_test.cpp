// The 81 impact-pad features (src/features/include/underfoot/features/impact_pad_features.hpp) against an
// independent numpy/scipy computation (tests/fixtures/impact_pad_features.json from
// tools/make_impact_pad_fixture.py), plus the corruption variants, the configuration checks and
// the tactile detrending.
//
// The segments are rebuilt here from the closed-form formulas of the generator, with the
// parameters stored in the fixture, operation by operation in the same order (double, the C
// library's sin/exp, -ffp-contract=off), then rounded to float as the frames store them. A
// generation check (frame counts, channel sums, sampled frames) runs first, so a mismatch of the
// synthetic input is told apart from a mismatch of the features.
#include "underfoot/features/impact_pad_features.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "support/fixture.hpp"
#include "underfoot/core/impact_pad_frames.hpp"

namespace underfoot::features {
namespace {

using core::ImpactPadFastFrame;
using core::ImpactPadSlowFrame;

const nlohmann::json& Fixture() { return testing::LoadFixture("impact_pad_features.json"); }

const nlohmann::json& Case(std::string_view name) {
  for (const auto& c : Fixture().at("cases"))
    if (c.at("name").get<std::string>() == name) return c;
  throw std::out_of_range("no fixture case " + std::string(name));
}

ImpactPadFeatureConfig FixtureConfig() {
  const auto& c = Fixture().at("config");
  ImpactPadFeatureConfig config;
  config.slow_rate_hz = c.at("slow_rate_hz").get<double>();
  config.fast_rate_hz = c.at("fast_rate_hz").get<double>();
  config.acoustic_highpass_hz = c.at("acoustic_highpass_hz").get<double>();
  config.nfft = c.at("nfft").get<std::size_t>();
  config.acoustic_first_band_hz = c.at("acoustic_first_band_hz").get<double>();
  config.band_width_hz = c.at("band_width_hz").get<double>();
  config.band_hop_hz = c.at("band_hop_hz").get<double>();
  config.band_floor = c.at("band_floor").get<double>();
  config.rise_fraction = c.at("rise_fraction").get<double>();
  return config;
}

// ---------------------------------------------------------------------------------------------
// The synthetic segment (tools/make_impact_pad_fixture.py, Generate)

double Tones(const nlohmann::json& tones, double t, double two_pi) {
  double acc = 0.0;
  for (const auto& tone : tones) {
    const double f = tone.at(0).get<double>(), a = tone.at(1).get<double>(), ph = tone.at(2).get<double>();
    acc += a * std::sin(two_pi * f * t + ph);
  }
  return acc;
}

double RampTones(const nlohmann::json& tones, double t, double t0, double two_pi) {
  double acc = 0.0;
  for (const auto& tone : tones) {
    const double f = tone.at(0).get<double>(), a = tone.at(1).get<double>(), ph = tone.at(2).get<double>();
    acc += a * (t - t0) * std::sin(two_pi * f * t + ph);
  }
  return acc;
}

struct Segment {
  std::vector<ImpactPadSlowFrame> slow;
  std::vector<ImpactPadFastFrame> fast;
  double start_s = 0, onset_s = 0, offset_s = 0, end_s = 0;

  [[nodiscard]] ImpactSegmentView View() const { return {slow, fast, start_s, onset_s, offset_s, end_s}; }
};

Segment Generate(const nlohmann::json& fixture_case, bool tactile_load = true, bool tactile_noise = true) {
  const auto& fx = Fixture();
  const auto& formula = fx.at("formula");
  const ImpactPadFeatureConfig config = FixtureConfig();
  const double t0 = formula.at("t0_s").get<double>();
  const double sr = config.slow_rate_hz, fr = config.fast_rate_hz;
  const double two_pi = 2.0 * std::numbers::pi;
  const auto index = [&](const char* key) { return static_cast<double>(fixture_case.at(key).get<int>()); };
  Segment s;
  s.start_s = t0;
  s.onset_s = t0 + index("onset_index") / sr;
  s.offset_s = t0 + index("offset_index") / sr;
  s.end_s = t0 + index("end_index") / sr;
  const double cs = s.onset_s, ce = s.offset_s + 1.0 / sr, span = ce - cs;
  const auto u_of = [&](double t) { return (t - cs) / span; };
  const auto env = [&](double t) {
    const double u = u_of(t);
    if (u <= 0.0 || u >= 1.0) return 0.0;
    const double v = std::sin(std::numbers::pi * u);
    return v * v;
  };

  const auto& tp = formula.at("tactile");
  const auto& ac = formula.at("accel");
  const auto& tm = formula.at("temperature");
  const auto num = [](const nlohmann::json& j, const char* key) { return j.at(key).get<double>(); };
  const std::size_t ns = fixture_case.at("end_index").get<std::size_t>() + 1;
  s.slow.resize(ns);
  for (std::size_t i = 0; i < ns; ++i) {
    const double t = t0 + static_cast<double>(i) / sr;
    const double e = env(t), u = u_of(t), k = static_cast<double>(i);
    ImpactPadSlowFrame& f = s.slow[i];
    f.time_s = t;
    for (std::size_t cell = 0; cell < core::kImpactPadTactileCells; ++cell) {
      const double c = static_cast<double>(cell);
      double v = num(tp, "base_kpa") + num(tp, "cell_step_kpa") * c;
      v += num(tp, "drift_step_kpa_per_s") * (c - num(tp, "drift_center_cell")) * (t - t0);
      if (tactile_load)
        v += tp.at("load_kpa").at(cell).get<double>() * e *
             (1.0 + tp.at("load_skew").at(cell).get<double>() * (2.0 * u - 1.0));
      if (tactile_noise) v += num(tp, "noise_kpa") * std::sin(k * k * num(tp, "noise_mult") + c);
      f.tactile_kpa[cell] = static_cast<float>(v);
    }
    for (std::size_t axis = 0; axis < 3; ++axis) {
      const double a = static_cast<double>(axis);
      const double d = (t - (s.onset_s + num(ac, "pulse_delay_s"))) / num(ac, "pulse_width_s");
      double v = ac.at("base_g").at(axis).get<double>();
      v += num(ac, "wobble_g") * std::sin(two_pi * ac.at("wobble_hz").at(axis).get<double>() * t + a);
      v += num(ac, "noise_g") * std::sin(k * k * num(ac, "noise_mult") + num(ac, "noise_phase") + a);
      v += ac.at("pulse_g").at(axis).get<double>() * std::exp(-(d * d)) *
           std::sin(two_pi * num(ac, "pulse_hz") * (t - s.onset_s));
      v += ac.at("load_g").at(axis).get<double>() * e;
      f.accel_g[axis] = static_cast<float>(v);
    }
    f.temperature_c = static_cast<float>(num(tm, "base_c") + num(tm, "slope_c_per_s") * (t - t0));
  }

  const auto& ap = formula.at("acoustic");
  const auto& cp = formula.at("capacitive");
  const std::size_t nf = fixture_case.at("generation_check").at("fast_frames").get<std::size_t>();
  s.fast.resize(nf);
  for (std::size_t j = 0; j < nf; ++j) {
    const double t = t0 + static_cast<double>(j) / fr;
    const double e = env(t), k = static_cast<double>(j);
    ImpactPadFastFrame& f = s.fast[j];
    f.time_s = t;
    const auto& hum = ap.at("hum");
    double v = hum.at(1).get<double>() * std::sin(two_pi * hum.at(0).get<double>() * t + hum.at(2).get<double>());
    v += num(ap, "noise_amp") * std::sin(k * k * num(ap, "noise_mult") + num(ap, "noise_phase"));
    v += Tones(ap.at("rest_tones"), t, two_pi);
    v += RampTones(ap.at("ramp_tones"), t, t0, two_pi);
    v += e * Tones(ap.at("contact_tones"), t, two_pi);
    v += e * num(ap, "burst_amp") * std::sin(k * k * num(ap, "burst_mult") + num(ap, "burst_phase"));
    f.acoustic = static_cast<float>(v);
    const auto& mains = cp.at("mains");
    v = num(cp, "base") + num(cp, "drift_per_s") * (t - t0);
    v += mains.at(1).get<double>() * std::sin(two_pi * mains.at(0).get<double>() * t + mains.at(2).get<double>());
    v += num(cp, "noise_amp") * std::sin(k * k * num(cp, "noise_mult") + num(cp, "noise_phase"));
    v += Tones(cp.at("rest_tones"), t, two_pi);
    v += e * (num(cp, "contact_step") + Tones(cp.at("contact_tones"), t, two_pi));
    f.capacitive = static_cast<float>(v);
  }
  return s;
}

// Tolerance of feature `name` against the numpy value `want`.
//  - zcr, dzcr: a count / (n - 1). Every deviation from the mean in the fixture is >= 8e-7 (the
//    generator records the margins in "notes"), against differences of ~1e-16 between the C++ and
//    scipy pre-processing, so the counts are equal; only the division rounds.
//  - t80: a difference of two frame times, the same doubles on both sides.
//  - band energies: log10 of sums of a Welch density the C++ computes through KissFFT in float
//    (float window product, float FFT: relative errors ~ 1e-7 * log2(nfft) per bin), numpy in
//    double. Measured worst: see kBandTolerance.
//  - everything else (moments, extremes, sums): double arithmetic on the same float samples, in a
//    different order (np.polyfit vs centred sums, lfilter vs a direct-form biquad, two-pass
//    moments): relative 1e-9, with a floor of the sensor's natural unit (1 kPa, 1 g, full scale 1)
//    for values that may be near 0, and 1 for skewness and kurtosis.
constexpr double kMomentRel = 1e-9;
constexpr double kCountTol = 1e-12;
// Measured worst |C++ - numpy| on the log10 band energies (the printed summary): acoustic 2.3e-8
// (main) and 1.7e-8 (short_contact), capacitive 9.2e-8 (main) and 5.9e-7 (short_contact, the
// 3584-4608 Hz band of a single 431-sample segment). 1e-5 leaves a margin of 17 over the worst;
// the readings this fixture must tell apart move the bands by far more (a plain average of the
// two rest spectra instead of the segment-weighted one: 9e-3; Welch over the concatenated rest:
// 9e-4; detrend="constant" in the capacitive Welch: 2.5 on the 0-1024 Hz band).
constexpr double kBandTolerance = 1e-5;

bool EndsWith(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

bool IsBand(std::string_view name) { return name.find(".band_") != std::string_view::npos; }

double Tolerance(std::string_view name, double want) {
  if (EndsWith(name, "zcr")) return kCountTol;  // acoustic.zcr, accel.*.dzcr
  if (EndsWith(name, "t80_s")) return 1e-12;
  if (IsBand(name)) return kBandTolerance;
  if (EndsWith(name, ".skew") || EndsWith(name, ".kurt")) return kMomentRel * std::max(std::fabs(want), 1.0);
  if (EndsWith(name, ".var")) return kMomentRel * std::fabs(want);
  return kMomentRel * std::max(std::fabs(want), 1.0);
}

// ---------------------------------------------------------------------------------------------

TEST(ImpactPadFeatures, NamesAreTheFixtureNames) {
  const auto& names = ImpactPadFeatureNames();
  const auto& want = Fixture().at("names");
  ASSERT_EQ(want.size(), kImpactPadFeatureCount);
  for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) EXPECT_EQ(names[k], want.at(k).get<std::string>()) << k;
  // The blocks: tactile [0, 45), acoustic [45, 52), accelerometer [52, 70), capacitive [70, 81).
  EXPECT_EQ(names[0], "tactile.heel1.max");
  EXPECT_EQ(names[44], "tactile.sum.t80_s");
  EXPECT_EQ(names[45], "acoustic.zcr");
  EXPECT_EQ(names[52], "accel.x.dzcr");
  EXPECT_EQ(names[70], "cap.mean");
  EXPECT_EQ(names[80], "cap.band_16384_20480");
  for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) {
    const std::string_view n = names[k];
    const auto sensor = ImpactFeatureSensor(k);
    const std::string_view prefix = sensor == ImpactSensor::kTactile         ? "tactile."
                                    : sensor == ImpactSensor::kAcoustic      ? "acoustic."
                                    : sensor == ImpactSensor::kAccelerometer ? "accel."
                                                                             : "cap.";
    EXPECT_EQ(n.substr(0, prefix.size()), prefix) << n;
  }
  EXPECT_THROW(ImpactFeatureSensor(kImpactPadFeatureCount), std::out_of_range);
}

TEST(ImpactPadFeatures, FixtureConfigIsValidAndSegmentsAreRebuiltBitForBit) {
  EXPECT_NO_THROW(ValidateImpactPadFeatureConfig(FixtureConfig()));
  for (const auto& fc : Fixture().at("cases")) {
    const std::string name = fc.at("name").get<std::string>();
    const Segment s = Generate(fc);
    const auto& g = fc.at("generation_check");
    const auto& view = fc.at("view");
    EXPECT_EQ(s.start_s, view.at("start_s").get<double>()) << name;
    EXPECT_EQ(s.onset_s, view.at("onset_s").get<double>()) << name;
    EXPECT_EQ(s.offset_s, view.at("offset_s").get<double>()) << name;
    EXPECT_EQ(s.end_s, view.at("end_s").get<double>()) << name;
    ASSERT_EQ(s.slow.size(), g.at("slow_frames").get<std::size_t>()) << name;
    ASSERT_EQ(s.fast.size(), g.at("fast_frames").get<std::size_t>()) << name;
    EXPECT_LE(s.fast.back().time_s, s.end_s);
    for (const auto& smp : g.at("slow_samples")) {
      const auto i = smp.at("i").get<std::size_t>();
      for (std::size_t c = 0; c < core::kImpactPadTactileCells; ++c)
        EXPECT_EQ(static_cast<double>(s.slow[i].tactile_kpa[c]), smp.at("tactile_kpa").at(c).get<double>())
            << name << " slow " << i;
      for (std::size_t a = 0; a < 3; ++a)
        EXPECT_EQ(static_cast<double>(s.slow[i].accel_g[a]), smp.at("accel_g").at(a).get<double>())
            << name << " slow " << i;
    }
    for (const auto& smp : g.at("fast_samples")) {
      const auto j = smp.at("j").get<std::size_t>();
      EXPECT_EQ(static_cast<double>(s.fast[j].acoustic), smp.at("acoustic").get<double>()) << name << " fast " << j;
      EXPECT_EQ(static_cast<double>(s.fast[j].capacitive), smp.at("capacitive").get<double>()) << name << " fast " << j;
    }
    // Sums over every sample: numpy's pairwise sum vs this plain loop differ by ~1e-16 * n * the
    // sum's size (<= 1e-11 here), so these are a guard on all frames; the sampled frames above
    // are the exact check.
    double tactile = 0, accel = 0, acoustic = 0, abs_acoustic = 0, capacitive = 0;
    for (const auto& f : s.slow) {
      for (const float v : f.tactile_kpa) tactile += v;
      for (const float v : f.accel_g) accel += v;
    }
    for (const auto& f : s.fast) {
      acoustic += f.acoustic;
      abs_acoustic += std::fabs(static_cast<double>(f.acoustic));
      capacitive += f.capacitive;
    }
    EXPECT_NEAR(tactile, g.at("sum_tactile").get<double>(), 1e-9) << name;
    EXPECT_NEAR(accel, g.at("sum_accel").get<double>(), 1e-12) << name;
    EXPECT_NEAR(acoustic, g.at("sum_acoustic").get<double>(), 1e-9) << name;
    EXPECT_NEAR(abs_acoustic, g.at("sum_abs_acoustic").get<double>(), 1e-9) << name;
    EXPECT_NEAR(capacitive, g.at("sum_capacitive").get<double>(), 1e-9) << name;
  }
}

TEST(ImpactPadFeatures, EveryFeatureMatchesNumpyScipy) {
  const auto& names = ImpactPadFeatureNames();
  ImpactFeatureComputer computer(FixtureConfig());
  std::array<double, kImpactPadFeatureCount> first_main{};
  for (const auto& fc : Fixture().at("cases")) {
    const std::string case_name = fc.at("name").get<std::string>();
    const Segment s = Generate(fc);
    std::array<double, kImpactPadFeatureCount> got{};
    computer.Compute(s.View(), got);
    if (case_name == "main") first_main = got;
    const auto& want = fc.at("features");
    ASSERT_EQ(want.size(), kImpactPadFeatureCount);
    // Worst differences per block, printed for the record (absolute for bands and counts,
    // relative to the tolerance's scale otherwise).
    std::array<double, kImpactSensorCount> worst_abs{}, worst_rel{}, worst_band{}, worst_of_tol{};
    std::array<std::string, kImpactSensorCount> worst_of_tol_name{};
    for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) {
      const std::string& name = names[k];
      ASSERT_TRUE(want.contains(name)) << name;
      const double w = want.at(name).get<double>();
      const double tol = Tolerance(name, w);
      EXPECT_NEAR(got[k], w, tol) << case_name << " " << name;
      const auto b = static_cast<std::size_t>(ImpactFeatureSensor(k));
      const double diff = std::fabs(got[k] - w);
      if (diff / tol >= worst_of_tol[b]) worst_of_tol[b] = diff / tol, worst_of_tol_name[b] = name;
      if (IsBand(name)) {
        worst_band[b] = std::max(worst_band[b], diff);
      } else {
        worst_abs[b] = std::max(worst_abs[b], diff);
        if (w != 0) worst_rel[b] = std::max(worst_rel[b], diff / std::fabs(w));
      }
    }
    for (std::size_t b = 0; b < kImpactSensorCount; ++b)
      std::cout << "[impact-pad parity] " << case_name << " " << kImpactSensorNames[b] << ": worst |diff| "
                << worst_abs[b] << ", worst rel " << worst_rel[b] << ", worst band |diff log10| " << worst_band[b]
                << "; closest to its tolerance: " << worst_of_tol_name[b] << " at " << worst_of_tol[b] << " of it\n";
  }
  // The computer keeps no state between segments: the main case again gives the same bits.
  const Segment s = Generate(Case("main"));
  std::array<double, kImpactPadFeatureCount> again{};
  computer.Compute(s.View(), again);
  for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) EXPECT_EQ(again[k], first_main[k]) << names[k];
}

// ---------------------------------------------------------------------------------------------
// Corrupted sensors

constexpr double kSentinel = 7777.0;

std::span<const double> Block(const std::array<double, kImpactPadFeatureCount>& out, ImpactSensor sensor) {
  const auto b = kImpactSensorFeatureBegin[static_cast<std::size_t>(sensor)];
  const auto e = kImpactSensorFeatureBegin[static_cast<std::size_t>(sensor) + 1];
  return {out.data() + b, e - b};
}

void ExpectOnlyBlockWritten(const std::array<double, kImpactPadFeatureCount>& out, ImpactSensor sensor,
                            const char* what) {
  for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) {
    if (ImpactFeatureSensor(k) == sensor)
      EXPECT_NE(out[k], kSentinel) << what << " " << ImpactPadFeatureNames()[k];
    else
      EXPECT_EQ(out[k], kSentinel) << what << " " << ImpactPadFeatureNames()[k];
  }
}

constexpr std::array<ImpactSensor, kImpactSensorCount> kSensors = {
    ImpactSensor::kTactile, ImpactSensor::kAcoustic, ImpactSensor::kAccelerometer, ImpactSensor::kCapacitive};

TEST(ImpactPadCorruption, ZerosWriteOnlyTheirBlockWithTheZeroSignalValues) {
  const Segment s = Generate(Case("main"));
  ImpactFeatureComputer computer(FixtureConfig());
  const double floor_log = std::log10(FixtureConfig().band_floor);  // log10(0 + 1e-12) = -12
  EXPECT_NEAR(floor_log, -12.0, 1e-15);
  for (const ImpactSensor sensor : kSensors) {
    const auto name = kImpactSensorNames[static_cast<std::size_t>(sensor)];
    std::array<double, kImpactPadFeatureCount> out{};
    out.fill(kSentinel);
    computer.ComputeCorrupted(s.View(), sensor, SensorCorruption::kZeros, 1, out);
    for (std::size_t k = 0; k < kImpactPadFeatureCount; ++k) {
      const std::string& fname = ImpactPadFeatureNames()[k];
      if (ImpactFeatureSensor(k) != sensor) {
        EXPECT_EQ(out[k], kSentinel) << name << " zeroed, wrote " << fname;
        continue;
      }
      // A zero signal: detrending, zero alignment and the high-pass keep it 0; every moment,
      // extreme, sum, zcr and t80 is 0 (constant window convention, no sum maximum above 0);
      // the spectra are 0, so each band is log10(band_floor).
      const double want = IsBand(fname) ? floor_log : 0.0;
      EXPECT_EQ(out[k], want) << name << " zeroed: " << fname;
    }
  }
}

TEST(ImpactPadCorruption, WhiteNoiseWritesOnlyItsBlockAndFollowsTheSeed) {
  const auto& fc = Case("main");
  const Segment s = Generate(fc);
  ImpactFeatureComputer computer(FixtureConfig());
  std::array<double, kImpactPadFeatureCount> clean{};
  computer.Compute(s.View(), clean);
  for (const ImpactSensor sensor : kSensors) {
    const auto name = kImpactSensorNames[static_cast<std::size_t>(sensor)];
    std::array<double, kImpactPadFeatureCount> a{}, a_again{}, b{};
    a.fill(kSentinel);
    a_again.fill(kSentinel);
    b.fill(kSentinel);
    computer.ComputeCorrupted(s.View(), sensor, SensorCorruption::kWhiteNoise, 42, a);
    computer.ComputeCorrupted(s.View(), sensor, SensorCorruption::kWhiteNoise, 42, a_again);
    computer.ComputeCorrupted(s.View(), sensor, SensorCorruption::kWhiteNoise, 43, b);
    ExpectOnlyBlockWritten(a, sensor, "seed 42");
    ExpectOnlyBlockWritten(b, sensor, "seed 43");
    const auto ba = Block(a, sensor), ba2 = Block(a_again, sensor), bb = Block(b, sensor), bc = Block(clean, sensor);
    std::size_t differ_seed = 0, differ_clean = 0;
    for (std::size_t k = 0; k < ba.size(); ++k) {
      EXPECT_EQ(ba[k], ba2[k]) << name << " same seed, feature " << k;
      differ_seed += static_cast<std::size_t>(ba[k] != bb[k]);
      differ_clean += static_cast<std::size_t>(ba[k] != bc[k]);
    }
    EXPECT_EQ(differ_seed, ba.size()) << name << ": every feature should change with the seed";
    EXPECT_EQ(differ_clean, ba.size()) << name << ": every feature should differ from the clean signal";
  }

  // The noise has the standard deviation of the sensor's own samples in the segment, so the
  // variances come back near those of the raw samples (deterministic for the seed; the bounds
  // are ~3 standard errors of a variance estimate: sqrt(2 / n) = 16 % for 77 slow frames, 1.4 %
  // for ~10 700 fast contact samples).
  const auto& raw = fc.at("raw_var");
  const auto& names = ImpactPadFeatureNames();
  const auto index_of = [&](std::string_view n) {
    return static_cast<std::size_t>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  std::array<double, kImpactPadFeatureCount> out{};
  computer.ComputeCorrupted(s.View(), ImpactSensor::kAccelerometer, SensorCorruption::kWhiteNoise, 42, out);
  for (std::size_t a = 0; a < 3; ++a) {
    const std::string axis = std::string("accel.") + "xyz"[a] + ".";
    const double ratio = out[index_of(axis + "var")] / raw.at("accel").at(a).get<double>();
    EXPECT_GT(ratio, 0.5) << axis;
    EXPECT_LT(ratio, 1.5) << axis;
  }
  computer.ComputeCorrupted(s.View(), ImpactSensor::kTactile, SensorCorruption::kWhiteNoise, 42, out);
  for (std::size_t h = 0; h < 6; ++h) {
    const std::string cell = "tactile.heel" + std::to_string(h + 1) + ".";
    const double ratio = out[index_of(cell + "var")] / raw.at("tactile").at(h).get<double>();
    EXPECT_GT(ratio, 0.5) << cell;
    EXPECT_LT(ratio, 1.5) << cell;
  }
  computer.ComputeCorrupted(s.View(), ImpactSensor::kCapacitive, SensorCorruption::kWhiteNoise, 42, out);
  const double cap_ratio = out[index_of("cap.var")] / raw.at("capacitive").get<double>();
  EXPECT_GT(cap_ratio, 0.95);
  EXPECT_LT(cap_ratio, 1.05);
  EXPECT_NEAR(out[index_of("cap.mean")], 0.0, 5 * std::sqrt(raw.at("capacitive").get<double>() / 10000.0));
  // High-passed white noise crosses its mean about every other sample (Rice: arccos(rho1) / pi,
  // rho1 slightly negative after a 500 Hz high-pass at 16 kHz).
  computer.ComputeCorrupted(s.View(), ImpactSensor::kAcoustic, SensorCorruption::kWhiteNoise, 42, out);
  EXPECT_GT(out[index_of("acoustic.zcr")], 0.48);
  EXPECT_LT(out[index_of("acoustic.zcr")], 0.58);
}

// ---------------------------------------------------------------------------------------------
// Configuration checks

std::string ValidationMessage(const ImpactPadFeatureConfig& c) {
  try {
    ValidateImpactPadFeatureConfig(c);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(ImpactPadConfig, RefusesBandsAboveNyquistAndNonPowerOfTwoNfftNamingTheField) {
  EXPECT_EQ(ValidationMessage(ImpactPadFeatureConfig{}), "");
  EXPECT_EQ(ValidationMessage(FixtureConfig()), "");

  // The default bands (up to 18432 Hz acoustic, 20480 Hz capacitive) at a 16384 Hz clock.
  ImpactPadFeatureConfig c;
  c.fast_rate_hz = 16384.0;
  std::string m = ValidationMessage(c);
  EXPECT_NE(m.find("acoustic_first_band_hz"), std::string::npos) << m;
  EXPECT_NE(m.find("Nyquist"), std::string::npos) << m;
  EXPECT_THROW(ImpactFeatureComputer{c}, std::invalid_argument);

  // Acoustic bands fit (1024 + 5 * 1024 + 1024 = 7168 Hz), the ninth capacitive band does not
  // (8 * 1024 + 1024 = 9216 > 8192 Hz).
  c = FixtureConfig();
  c.band_hop_hz = 1024.0;
  m = ValidationMessage(c);
  EXPECT_NE(m.find("band_width_hz"), std::string::npos) << m;
  EXPECT_NE(m.find("Nyquist"), std::string::npos) << m;

  // A last band ending exactly at the Nyquist frequency is not above it: 4608 + 5 * 512 + 1024.
  c = FixtureConfig();
  c.acoustic_first_band_hz = 4608.0;
  EXPECT_EQ(ValidationMessage(c), "");
  c.acoustic_first_band_hz = 4609.0;
  EXPECT_NE(ValidationMessage(c).find("acoustic_first_band_hz"), std::string::npos);

  for (const std::size_t nfft : {std::size_t{500}, std::size_t{0}, std::size_t{8}, std::size_t{3000}}) {
    c = FixtureConfig();
    c.nfft = nfft;
    m = ValidationMessage(c);
    EXPECT_NE(m.find("nfft"), std::string::npos) << nfft << ": " << m;
    EXPECT_NE(m.find("power of two"), std::string::npos) << nfft << ": " << m;
    EXPECT_THROW(ImpactFeatureComputer{c}, std::invalid_argument) << nfft;
  }
  c = FixtureConfig();
  c.nfft = 1024;
  EXPECT_EQ(ValidationMessage(c), "");

  c = FixtureConfig();
  c.acoustic_highpass_hz = 8192.0;
  EXPECT_NE(ValidationMessage(c).find("acoustic_highpass_hz"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Tactile detrending

TEST(ImpactPadFeatures, TactileLinearDriftAloneDetrendsToZero) {
  // The cells of the main case with their drift (up to 0.11 kPa/s, 101-103 kPa) but no load and
  // no noise; the other sensors unchanged. What is left after the least-squares line is the float
  // rounding of the stored readings: half an ulp of 101 kPa is 3.8e-6 kPa.
  const Segment s = Generate(Case("main"), /*tactile_load=*/false, /*tactile_noise=*/false);
  ImpactFeatureComputer computer(FixtureConfig());
  std::array<double, kImpactPadFeatureCount> out{};
  computer.Compute(s.View(), out);
  const auto& names = ImpactPadFeatureNames();
  constexpr double kCell = 6e-6, kSum = 6 * kCell, kVar = kCell * kCell;
  for (std::size_t k = 0; k < 45; ++k) {
    const std::string& n = names[k];
    if (EndsWith(n, ".skew") || EndsWith(n, ".kurt") || EndsWith(n, "t80_s")) continue;
    const double bound = EndsWith(n, ".var") ? kVar : n.starts_with("tactile.sum") ? kSum : kCell;
    EXPECT_LE(std::fabs(out[k]), bound) << n;
  }
  // Compare with the loaded case: these are ~1e-6 of the real features.
  std::array<double, kImpactPadFeatureCount> loaded{};
  computer.Compute(Generate(Case("main")).View(), loaded);
  EXPECT_GT(loaded[static_cast<std::size_t>(std::find(names.begin(), names.end(), "tactile.sum.max") - names.begin())],
            10.0);

  // Skewness, kurtosis and t80 of the rounding residue are shape statistics of noise (not 0: only
  // an exactly constant window gets the 0 convention); they still agree with scipy on the same
  // float readings (relative 1e-6: the residues are ~4e-6 kPa, the double arithmetic ~1e-14).
  const auto& want = Fixture().at("tactile_drift_only").at("features");
  for (std::size_t k = 0; k < 45; ++k) {
    const std::string& n = names[k];
    const double w = want.at(n).get<double>();
    const double tol = EndsWith(n, "t80_s") ? 1e-12 : 1e-6 * std::max(std::fabs(w), EndsWith(n, ".var") ? 0.0 : 1e-5);
    EXPECT_NEAR(out[k], w, tol) << n;
  }
}

}  // namespace
}  // namespace underfoot::features
