// Foot-force simulator: a small servo humanoid walking on one of five flat surfaces, one
// piezo-resistive membrane sensor (FSR) under each foot, read by a 10-bit ADC at 20 Hz.
//
// Pipeline per walk (see docs/sim_foot_force.md):
//   1. gait timing: stride periods with jitter, left heel strike opens each stride, right strike
//      about half a stride later, stance ~60 % of the stride (two short double-support phases);
//   2. per stance: a weight-transfer load profile pushes an effective foot mass that landed with a
//      random velocity onto the surface, modelled as a Hunt-Crossley contact (10 kHz integration);
//   3. the force on the sensor pad = load share (pad protrudes, soft surfaces spread the load over
//      the sole) x per-foot gain x contact-area factor x texture ripple x stick-slip dips (1 kHz);
//   4. FSR + voltage divider -> 10-bit counts, offset drift, gaussian noise, sampled instantaneously
//      at the ADC rate (no anti-aliasing), quantised and clamped to 0..1023.
#include "underfoot/sim/foot_force_sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <stdexcept>
#include <string>

namespace underfoot::sim {
namespace {

// ---- Per-surface contact, friction and texture parameters: the ONE table to tune. ----------------
struct SurfaceParams {
  // Hunt-Crossley contact stiffness k (N/m^n) of the surface layer plus the robot's rubber sole
  // pads, F = k d^n + c d^n d_dot. Includes the layer thickness: a thinner layer is stiffer.
  double stiffness_k;
  // Hunt-Crossley exponent n (1.5 = Hertzian, ~1.1-1.3 for open-cell foam and pile).
  double exponent_n;
  // Hunt-Crossley damping c (N s/m^(n+1)); c/k (s/m) ~ 1.5 (1 - e) / v_impact for restitution e.
  double damping_c;
  // Relative standard deviation of the local layer thickness along the track (stride to stride);
  // local stiffness scales as 1 / local thickness.
  double thickness_cv;
  // Coulomb friction coefficient sole / surface. Push-off needs a tangential/normal ratio of
  // ~0.3-0.5, so low-friction surfaces show stick-slip dips.
  double friction_mu;
  // Texture: relative pressure ripple amplitude under the sensor pad (RMS of the ripple / load)
  // while the centre of pressure rolls heel to toe over the surface relief.
  double roughness;
  // Texture: dominant spatial wavelength of the relief (mm); the actual relief is a random mix of
  // wavelengths 0.6-1.6x this value, drawn per stride.
  double texture_wavelength_mm;
  // Relative stride-to-stride variation of the sensor pad's real contact area (pressure reading):
  // large on rough surfaces where the pad lands on peaks or valleys.
  double area_cv;
};

// Index order = kFootForceSurfaces. Foams: same material, differ mainly by the relief (the rough,
// egg-crate foam is slightly softer at the tips). Carpets: differ mainly by pile thickness
// (stiffness) and loop texture. Wood: hard, smooth, slippery.
constexpr std::array<SurfaceParams, 5> kSurfaces = {{
    //  k      n     c       thick_cv mu    rough  lambda_mm area_cv   e = restitution set by c/k
    // Static indentation under the body weight: foams ~6-7 mm, thick carpet ~3 mm, thin ~0.7 mm,
    // wood (sole pads) ~0.4 mm; the pad's load share follows from it (see SimulateStance).
    {8.0e3, 1.20, 8.0e4, 0.10, 0.75, 0.015, 20.0, 0.03},  // 0 soft_smooth_foam (~20 mm sheet), e~0.2
    {6.5e3, 1.20, 6.5e4, 0.12, 0.80, 0.080, 25.0, 0.08},  // 1 soft_rough_foam (egg-crate), e~0.2
    {2.0e6, 1.50, 2.5e7, 0.02, 0.38, 0.008, 10.0, 0.02},  // 2 hard_smooth_wood (varnished), e~0.2
    {2.5e4, 1.25, 2.2e5, 0.12, 0.60, 0.060, 6.0, 0.07},   // 3 soft_rough_carpet (~8 mm pile), e~0.3
    {1.8e5, 1.30, 1.6e6, 0.08, 0.48, 0.020, 4.0, 0.03},   // 4 soft_smooth_thin_carpet (~3 mm), e~0.3
}};

// ---- Robot, gait and sensor constants (shared by every surface). -------------------------------
constexpr double kBodyWeightN = 1.7 * 9.81;  // ~1.7 kg Bioloid-like humanoid
constexpr double kFootMassKg = 0.45;         // effective mass decelerated at landing
constexpr double kLandingVelocity = 0.12;    // mean vertical foot velocity at heel strike (m/s)
constexpr double kLandingVelocityCv = 0.25;  // relative stride-to-stride spread
constexpr double kLoadAmplitudeCv = 0.03;    // stride-to-stride spread of the stance load
constexpr double kPreloadFraction = 0.12;    // leg weight + servo preload present at heel strike
constexpr double kLegDamping = 80.0;         // servo holding the foot down against rebound (N s/m)
constexpr double kStanceDuty = 0.60;         // stance / stride
constexpr double kRightPhase = 0.50;         // right heel strike, fraction of the stride
constexpr double kPhaseJitter = 0.010;       // std of the right phase and the duty (fraction)
constexpr double kFootLengthMm = 100.0;      // heel-to-toe travel of the centre of pressure
constexpr double kPadProtrusionMm = 0.4;     // sensor pad stands proud of the sole
constexpr double kPadMinShare = 0.30;        // pad's share of the load when fully embedded
constexpr double kFootGainCv = 0.08;         // per-foot sensor gain spread (fixed per seed)
constexpr double kReseatGainCv = 0.08;       // per-walk spread when the sensor is re-seated
constexpr double kWarmupTimingFactor = 3.0;  // timing jitter multiplier during warm-up
constexpr double kWarmupStartLoad = 0.75;    // load scale of the first warm-up stride
constexpr double kLeadInS = 0.6;             // left foot in swing before the first heel strike
constexpr double kTailS = 0.6;               // recorded after the closing left heel strike
// FSR through a voltage divider: ADC = 1023 R_fix / (R_fix + R0 (F0/F)^alpha).
constexpr double kFixedResistorOhm = 3.3e3;
constexpr double kFsrR0Ohm = 10.0e3;
constexpr double kFsrF0N = 1.0;
constexpr double kFsrAlpha = 0.90;
constexpr double kAdcMax = 1023.0;
constexpr double kOffsetDriftStep = 0.08;   // counts per sample, random walk of the offset
constexpr double kOffsetReversion = 0.995;  // AR(1) pull of the drift towards zero
// Internal rates: the force signal at 1 kHz, the contact dynamics sub-stepped 10x.
constexpr double kInternalRateHz = 1000.0;
constexpr int kContactSubsteps = 10;

// ---- Deterministic random numbers (identical on every standard library). -----------------------
constexpr std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27U)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31U);
}

constexpr std::uint64_t HashCombine(std::uint64_t h, std::uint64_t v) { return SplitMix64(h ^ SplitMix64(v)); }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  std::uint64_t Next() {
    state_ += 0x9E3779B97F4A7C15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31U);
  }
  // Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11U) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal by Box-Muller on our own uniforms.
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }
  // Normal clipped to +-3 sigma (keeps rare draws physical).
  double ClippedGaussian() { return std::clamp(Gaussian(), -3.0, 3.0); }

 private:
  std::uint64_t state_;
  double spare_ = 0.0;
  bool has_spare_ = false;
};

double SmoothStep(double x) {
  const double t = std::clamp(x, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double Bump(double x, double centre, double width) {
  const double z = (x - centre) / width;
  return std::exp(-z * z);
}

// One foot's ground contact.
struct Stance {
  double strike_s;          // heel strike time
  double duration_s;        // stance duration
  double double_support_s;  // weight-transfer time at each end
  double load_scale;        // body-weight multiplier (warm-up ramp x stride variation)
  double heel_hump;         // relative heel-strike load peak
  double mid_dip;           // relative mid-stance dip
  double toe_hump;          // relative push-off peak
  double landing_velocity;  // m/s
  double local_thickness;   // relative to nominal (surface heterogeneity)
  double area_factor;       // pad contact area factor
  double tangential_max;    // peak tangential / normal load ratio during push-off
  double mu_local;          // local friction coefficient
};

// Weight-transfer load on the foot (N) at time `t` since heel strike.
double StanceLoad(const Stance& s, double t) {
  if (t < 0.0 || t > s.duration_s) return 0.0;
  const double phi = t / s.duration_s;
  const double up = kPreloadFraction + (1.0 - kPreloadFraction) * SmoothStep(t / s.double_support_s);
  const double down = 1.0 - SmoothStep((t - (s.duration_s - s.double_support_s)) / s.double_support_s);
  const double shape = 1.0 + s.heel_hump * Bump(phi, 0.25, 0.10) - s.mid_dip * Bump(phi, 0.50, 0.12) +
                       s.toe_hump * Bump(phi, 0.76, 0.10);
  return kBodyWeightN * s.load_scale * up * down * shape;
}

// Relief under the pad as the centre of pressure moves: a random mix of wavelengths, unit RMS.
struct Texture {
  std::array<double, 4> wavenumber{};  // rad/mm
  std::array<double, 4> phase{};
  std::array<double, 4> weight{};
  double Value(double x_mm) const {
    double v = 0.0;
    for (std::size_t j = 0; j < wavenumber.size(); ++j) v += weight[j] * std::sin(wavenumber[j] * x_mm + phase[j]);
    return v;
  }
};

Texture MakeTexture(const SurfaceParams& p, Rng& rng) {
  Texture tex;
  double sum_sq = 0.0;
  for (std::size_t j = 0; j < tex.wavenumber.size(); ++j) {
    const double lambda = p.texture_wavelength_mm * rng.Uniform(0.6, 1.6);
    tex.wavenumber[j] = 2.0 * std::numbers::pi / lambda;
    tex.phase[j] = rng.Uniform(0.0, 2.0 * std::numbers::pi);
    tex.weight[j] = rng.Uniform(0.3, 1.0);
    sum_sq += tex.weight[j] * tex.weight[j];
  }
  const double norm = std::sqrt(2.0 / sum_sq);  // unit RMS for independent sinusoids
  for (double& w : tex.weight) w *= norm;
  return tex;
}

// Simulates one stance and adds the force on the sensor pad (N) into `pad_force` (1 kHz ticks).
void SimulateStance(const Stance& s, const SurfaceParams& p, double foot_gain, Rng& rng,
                    std::vector<double>& pad_force) {
  const double dt = 1.0 / (kInternalRateHz * kContactSubsteps);
  const double k = p.stiffness_k / s.local_thickness;
  const double c = p.damping_c / s.local_thickness;
  const Texture tex = MakeTexture(p, rng);
  const double tex_offset_mm = rng.Uniform(0.0, 1000.0);

  // Contact dynamics: foot mass pushed by the load, decelerated by the Hunt-Crossley contact.
  double d = 0.0;                 // indentation (m), < 0 = foot above the surface
  double v = s.landing_velocity;  // indentation rate (m/s)
  // Stick-slip state during push-off.
  double next_slip_s = 0.0;
  double slip_start_s = -1.0;
  double slip_length_s = 0.0;
  double slip_depth = 0.0;

  const double end_s = s.duration_s + 0.05;
  const long first_sub = static_cast<long>(std::ceil(s.strike_s / dt));
  const long last_sub = static_cast<long>(std::floor((s.strike_s + end_s) / dt));
  for (long sub = first_sub; sub <= last_sub; ++sub) {
    const double t = static_cast<double>(sub) * dt - s.strike_s;
    const double load = StanceLoad(s, t);
    const double dn = d > 0.0 ? std::pow(d, p.exponent_n) : 0.0;
    const double contact = std::max(0.0, k * dn + c * dn * v);
    // The position-controlled leg resists the foot being thrown back up (no bouncing foot).
    const double leg = kLegDamping * std::min(v, 0.0);
    v += dt * (load - contact - leg) / kFootMassKg;
    if (t > s.duration_s) v = std::min(v, -0.05);  // the leg lifts the foot after toe-off
    d += dt * v;

    if (sub % kContactSubsteps != 0) continue;
    const long tick = sub / kContactSubsteps;
    if (tick < 0 || tick >= static_cast<long>(pad_force.size())) continue;
    if (contact <= 0.0) continue;

    // Pad share: the protruding pad carries everything on a hard floor, the surrounding sole takes
    // over as the foot sinks into a soft layer.
    const double d_mm = std::max(0.0, d) * 1000.0;
    const double share = kPadMinShare + (1.0 - kPadMinShare) * kPadProtrusionMm / (kPadProtrusionMm + d_mm);
    // Texture ripple as the centre of pressure rolls heel to toe.
    const double phi = std::clamp(t / s.duration_s, 0.0, 1.0);
    const double x_cop = kFootLengthMm * SmoothStep(phi);
    const double ripple = 1.0 + p.roughness * tex.Value(x_cop + tex_offset_mm);
    // Stick-slip: tangential demand during push-off versus friction.
    double slip_factor = 1.0;
    const double tangential = s.tangential_max * Bump(phi, 0.80, 0.09);
    if (slip_start_s >= 0.0 && t < slip_start_s + slip_length_s) {
      slip_factor = 1.0 - slip_depth * std::sin(std::numbers::pi * (t - slip_start_s) / slip_length_s);
    } else if (tangential > s.mu_local && t >= next_slip_s) {
      slip_start_s = t;
      slip_length_s = rng.Uniform(0.015, 0.040);
      slip_depth = std::min(0.25, 1.5 * (tangential - s.mu_local) + rng.Uniform(0.02, 0.06));
      next_slip_s = t + slip_length_s + rng.Uniform(0.05, 0.14);
    }
    pad_force[static_cast<std::size_t>(tick)] +=
        contact * share * foot_gain * s.area_factor * std::max(0.0, ripple) * slip_factor;
  }
}

// Voltage-divider FSR reading (counts, continuous) for a pad force in N.
double FsrCounts(double force_n) {
  if (force_n <= 1e-6) return 0.0;
  const double r_fsr = kFsrR0Ohm * std::pow(kFsrF0N / force_n, kFsrAlpha);
  return kAdcMax * kFixedResistorOhm / (kFixedResistorOhm + r_fsr);
}

void Require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("SimulateFootForceWalk: " + message);
}

void Validate(const FootForceSimConfig& config, int surface, int strides) {
  Require(surface >= 0 && surface < static_cast<int>(kSurfaces.size()),
          "surface must be in 0..4, got " + std::to_string(surface));
  Require(strides > 0 && strides <= 100000, "strides must be in 1..100000, got " + std::to_string(strides));
  Require(
      std::isfinite(config.sample_rate_hz) && config.sample_rate_hz > 0.0 && config.sample_rate_hz <= kInternalRateHz,
      "config.sample_rate_hz must be in (0, 1000]");
  Require(config.motor_frames_per_stride > 0, "config.motor_frames_per_stride must be > 0");
  Require(std::isfinite(config.frame_period_s) && config.frame_period_s > 0.0, "config.frame_period_s must be > 0");
  const double period = config.motor_frames_per_stride * config.frame_period_s;
  Require(period >= 0.5 && period <= 30.0,
          "config.motor_frames_per_stride * config.frame_period_s (stride period) must be in [0.5, 30] s");
  Require(std::isfinite(config.stride_period_jitter) && config.stride_period_jitter >= 0.0 &&
              config.stride_period_jitter < 0.5,
          "config.stride_period_jitter must be in [0, 0.5)");
  Require(config.warmup_strides >= 0 && config.warmup_strides <= 1000, "config.warmup_strides must be in 0..1000");
  Require(std::isfinite(config.sensor_noise_counts) && config.sensor_noise_counts >= 0.0,
          "config.sensor_noise_counts must be >= 0");
}

}  // namespace

FootForceWalk SimulateFootForceWalk(const FootForceSimConfig& config, int surface, int trial, int strides) {
  Validate(config, surface, strides);
  const SurfaceParams& p = kSurfaces[static_cast<std::size_t>(surface)];

  const std::uint64_t walk_seed =
      HashCombine(HashCombine(HashCombine(0x5EED'F007ULL, config.seed), static_cast<std::uint64_t>(surface)),
                  static_cast<std::uint64_t>(static_cast<std::uint32_t>(trial)));
  // Independent streams, so tuning one aspect does not reshuffle the others.
  Rng timing_rng(HashCombine(walk_seed, 1));
  Rng stance_rng(HashCombine(walk_seed, 2));
  Rng contact_rng(HashCombine(walk_seed, 3));
  Rng noise_rng(HashCombine(walk_seed, 4));
  // The same two physical sensors for every walk of a seed; re-seated (slightly changed) per walk.
  Rng sensor_rng(HashCombine(HashCombine(0xF5A'0000ULL, config.seed), 5));
  std::array<double, 2> foot_gain{};
  for (double& g : foot_gain) g = 1.0 + kFootGainCv * sensor_rng.ClippedGaussian();
  for (double& g : foot_gain) g *= 1.0 + kReseatGainCv * timing_rng.ClippedGaussian();

  const double nominal_period = config.motor_frames_per_stride * config.frame_period_s;
  const int total_strides = config.warmup_strides + strides;

  // Builds the stance parameters of one foot contact.
  auto make_stance = [&](double strike, double period, double load_ramp, bool warm) {
    const double jitter_scale = warm ? kWarmupTimingFactor : 1.0;
    Stance s{};
    s.strike_s = strike;
    s.duration_s =
        period * std::clamp(kStanceDuty + kPhaseJitter * jitter_scale * stance_rng.ClippedGaussian(), 0.5, 0.7);
    s.double_support_s = 0.1 * period;
    s.load_scale = load_ramp * (1.0 + kLoadAmplitudeCv * stance_rng.ClippedGaussian());
    s.heel_hump = 0.10 + 0.04 * stance_rng.ClippedGaussian();
    s.mid_dip = 0.08 + 0.03 * stance_rng.ClippedGaussian();
    s.toe_hump = 0.12 + 0.04 * stance_rng.ClippedGaussian();
    s.landing_velocity = std::max(
        0.02, kLandingVelocity * (1.0 + kLandingVelocityCv * (warm ? 2.0 : 1.0) * stance_rng.ClippedGaussian()));
    s.local_thickness = std::max(0.5, 1.0 + p.thickness_cv * stance_rng.ClippedGaussian());
    s.area_factor = std::max(0.5, 1.0 + p.area_cv * stance_rng.ClippedGaussian());
    s.tangential_max = stance_rng.Uniform(0.28, 0.50);
    s.mu_local = p.friction_mu * (1.0 + 0.05 * stance_rng.ClippedGaussian());
    return s;
  };

  // Gait timing: left heel strikes open the strides; the closing strike ends the walk.
  std::vector<double> left_strikes;
  std::vector<double> periods;
  double t = kLeadInS;
  for (int i = 0; i < total_strides; ++i) {
    const bool warm = i < config.warmup_strides;
    const double jitter = config.stride_period_jitter * (warm ? kWarmupTimingFactor : 1.0);
    const double period = nominal_period * std::clamp(1.0 + jitter * timing_rng.ClippedGaussian(), 0.6, 1.4);
    left_strikes.push_back(t);
    periods.push_back(period);
    t += period;
  }
  left_strikes.push_back(t);  // closing heel strike (its stance is in the tail)
  periods.push_back(nominal_period);
  const double end_s = t + kTailS;

  const std::size_t ticks = static_cast<std::size_t>(std::ceil(end_s * kInternalRateHz)) + 2;
  std::vector<double> pad_left(ticks, 0.0);
  std::vector<double> pad_right(ticks, 0.0);

  auto load_ramp = [&](int i) {
    if (i >= config.warmup_strides) return 1.0;
    return kWarmupStartLoad +
           (1.0 - kWarmupStartLoad) * static_cast<double>(i) / static_cast<double>(config.warmup_strides);
  };
  // The right foot is in stance while the left foot swings in before the first strike.
  {
    const bool warm = config.warmup_strides > 0;
    const double period = nominal_period;
    const Stance s = make_stance(kLeadInS - (1.0 - kRightPhase) * period, period, load_ramp(0), warm);
    SimulateStance(s, p, foot_gain[1], contact_rng, pad_right);
  }
  for (std::size_t i = 0; i < left_strikes.size(); ++i) {
    const int stride = static_cast<int>(i);
    const bool warm = stride < config.warmup_strides;
    const double period = periods[i];
    const double ramp = load_ramp(std::min(stride, total_strides));
    const Stance left = make_stance(left_strikes[i], period, ramp, warm);
    SimulateStance(left, p, foot_gain[0], contact_rng, pad_left);
    if (i + 1 < left_strikes.size()) {
      const double jitter_scale = warm ? kWarmupTimingFactor : 1.0;
      const double phase = kRightPhase + kPhaseJitter * jitter_scale * timing_rng.ClippedGaussian();
      const Stance right = make_stance(left_strikes[i] + phase * period, period, ramp, warm);
      SimulateStance(right, p, foot_gain[1], contact_rng, pad_right);
    }
  }

  // ADC: instantaneous samples of the 1 kHz signal, offset drift, noise, quantisation, clamping.
  FootForceWalk walk;
  walk.surface = surface;
  walk.trial = trial;
  const std::size_t samples = static_cast<std::size_t>(std::floor(end_s * config.sample_rate_hz)) + 1;
  walk.samples.reserve(samples);
  std::array<double, 2> offset_base{noise_rng.Uniform(1.0, 4.0), noise_rng.Uniform(1.0, 4.0)};
  std::array<double, 2> drift{0.0, 0.0};
  auto to_counts = [](double x) { return static_cast<std::uint16_t>(std::clamp(std::round(x), 0.0, kAdcMax)); };
  for (std::size_t n = 0; n < samples; ++n) {
    const double time_s = static_cast<double>(n) / config.sample_rate_hz;
    const std::size_t tick = std::min(ticks - 1, static_cast<std::size_t>(std::llround(time_s * kInternalRateHz)));
    std::array<double, 2> counts{FsrCounts(pad_left[tick]), FsrCounts(pad_right[tick])};
    for (std::size_t f = 0; f < 2; ++f) {
      drift[f] = kOffsetReversion * drift[f] + kOffsetDriftStep * noise_rng.Gaussian();
      counts[f] += offset_base[f] + drift[f] + config.sensor_noise_counts * noise_rng.Gaussian();
    }
    walk.samples.push_back(FootForceSample{time_s, to_counts(counts[0]), to_counts(counts[1])});
  }
  return walk;
}

}  // namespace underfoot::sim
