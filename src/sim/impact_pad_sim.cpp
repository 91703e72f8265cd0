// Impact-pad simulator: a soft sensorised foot pad struck onto one of ten terrains by a cyclic rig.
//
// Per run (see docs/sim_impact_pad.md):
//   1. rig: position-controlled descent at 50 mm/s until the load cell reads the target force
//      (250 N), hold 0.5 s, lift back to the start height at 50 mm/s, pause 0.5 s; 25 cycles;
//   2. contact: the rig drives the top of a soft silicone pad; the pad sole (a small mass) is
//      squeezed between the pad (Hunt-Crossley spring-damper) and the terrain (Hunt-Crossley
//      contact on a creeping / compacting / collapsing surface), integrated at contact_substeps x fast_rate_hz (2 x
//      44100 Hz);
//   3. sound: modal synthesis of the terrain struck at contact onset and release (tap), granular
//      collapse events as band-limited noise bursts (crunch), stationary machine noise;
//   4. capacitance: RC discharge time of the electrode = R (C0 + C_terrain), the terrain term from
//      a CRIM permittivity of solid, water and air, the electrode-terrain distance and the sink;
//   5. tactile: the load split heel/front, a pressure profile over each strip whose length grows
//      with the sink (a soft terrain spreads the load, partly beside the cells), per-cell load
//      factors (a granular bed loads unevenly and shifts between impacts), rubber lag, then
//      barometric readings with offsets, linear drift, temperature coefficient and noise;
//   6. accelerometer: the sole's acceleration plus lateral kicks from collapses, the sensor's
//      low-pass, mounting tilt and bias per set, sampled at 38 Hz.
#include "underfoot/sim/impact_pad_sim.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "underfoot/core/random.hpp"

namespace underfoot::sim {
namespace {

// ---- Per-terrain parameters: the ONE table to tune. ----------------------------------------------
struct TerrainParams {
  // Hunt-Crossley contact F = k d^n (1 + alpha d_dot) (Hunt & Crossley 1975, "Coefficient of
  // restitution interpreted as damping in vibroimpact"; lambda = alpha k). k is given through the
  // static indentation of the fresh terrain under 250 N: k = 250 N / d250^n.
  double indentation_250_mm;
  double exponent_n;     // 1.5 Hertzian (hard, grains), ~1.2-1.3 foams, pile, fibre beds
  double damping_alpha;  // s/m, of the dry material; moisture raises it (see MoistureDamping)
  // Creep under load (viscoelastic relaxation of foam / pile, settling of a granular bed) at 250 N
  // on an uncompacted bed (mm/s); the plastic fraction stays, the rest recovers (tau 0.3 s).
  double creep_mm_s;
  double plastic_fraction;
  // Granular compaction over consecutive impacts: c <- c + rate (1 - c) after each impact; the
  // stiffness grows by (1 + stiffening c), creep and collapse events shrink by (1 - c).
  double compaction_rate;
  double compaction_stiffening;
  // Load under the 6 cells of a strip: log-normal factor per cell (sigma) and its impact-to-impact
  // correlation (1 = static surface relief, < 1 = grains shift between impacts).
  double unevenness_sigma;
  double shift_correlation;
  // Permittivity by the complex refractive index model (CRIM, Birchak et al. 1974):
  // sqrt(eps) = (1 - phi) sqrt(eps_solid) + theta sqrt(eps_water) + (phi - theta) sqrt(eps_air).
  // The metal plate (a conductor) is given an equivalent eps_solid with porosity 0.
  double eps_solid;
  double porosity;  // phi
  double moisture;  // theta, volumetric water content
  // Impact sound: tap amplitude (full scale, at 50 mm/s) exciting `modes` damped resonances with
  // frequencies log-uniform in [f_lo, f_hi] and decay times log-uniform in [tau_lo, tau_hi].
  double tap_gain;
  int modes;
  double mode_f_lo_hz;
  double mode_f_hi_hz;
  double mode_tau_lo_s;
  double mode_tau_hi_s;
  // Granular collapse events per press on a fresh bed; each drops the surface by an exponential
  // amount (mean drop_mm), kicks the pad sideways and emits a noise burst of `crunch_amp` through
  // one of 3 band-pass filters centred log-uniform in [f_lo, f_hi], decaying over `crunch_ms`.
  double collapse_events;
  double collapse_drop_mm;
  double crunch_amp;
  double crunch_f_lo_hz;
  double crunch_f_hi_hz;
  double crunch_ms;
};

// Index order = kImpactPadTerrains. Wet mulch / wet seeds are the dry materials plus water: the
// moisture raises damping and permittivity and quietens taps and crunch (see the Moisture* helpers).
constexpr std::array<TerrainParams, 10> kTerrains = {{
    // d250  n    alpha creep pl   comp  stiff sigma rho  eps_s phi  theta tap    m  f_lo  f_hi   tau_lo  tau_hi  ev
    // drop  crunch f_lo  f_hi   ms
    {0.15,  1.5, 0.30, 0.00, 0.0,   0.00,  0.0, 0.05, 1.00, 4.0, 0.55, 0.05,
     0.200, 5,   500,  6000, 0.008, 0.025, 0,   0.0,  0.0,  1,   1,    1},  // wood
    {12.0,  1.2, 2.00, 1.50, 0.05,  0.00,  0.0, 0.05, 1.00, 2.5, 0.95, 0.00,
     0.004, 3,   150,  800,  0.002, 0.004, 0,   0.0,  0.0,  1,   1,    1},  // foam
    {3.5,   1.5, 1.00, 0.45, 0.90,  0.12,  0.5, 0.40,  0.55,  5.0,  0.40, 0.00,
     0.030, 4,   1500, 8000, 0.001, 0.002, 25,  0.015, 0.150, 2500, 9000, 1.5},  // gravel
    {4.0,   1.3, 1.50, 0.50, 0.20,  0.05,  0.1, 0.10,  0.90,  3.0,  0.85, 0.01,
     0.005, 3,   200,  1000, 0.002, 0.004, 3,   0.005, 0.006, 2000, 6000, 2.0},  // rug
    {0.02,  1.5, 0.05, 0.00,  0.0,   0.00,  0.0, 0.04, 1.00, 25.0, 0.00, 0.00,
     0.220, 6,   2000, 10500, 0.060, 0.250, 0,   0.0,  0.0,  1,    1,    1},  // metal
    {0.04,  1.5, 0.10, 0.00,  0.0,   0.00,  0.0, 0.10, 1.00, 6.0, 0.15, 0.03,
     0.500, 12,  800,  10500, 0.001, 0.003, 0,   0.0,  0.0,  1,   1,    1},  // concrete
    {5.0,   1.3, 1.30, 0.60, 0.80,  0.10,  0.6, 0.38,  0.50,  3.5,  0.75, 0.06,
     0.025, 4,   1000, 7000, 0.001, 0.002, 30,  0.018, 0.140, 2000, 8500, 2.0},  // dry mulch
    {5.0,   1.3, 1.30, 0.60, 0.80,  0.10,  0.6, 0.38,  0.50,  3.5,  0.75, 0.35,
     0.025, 4,   1000, 7000, 0.001, 0.002, 30,  0.018, 0.140, 2000, 8500, 2.0},  // wet mulch
    {3.0,   1.2, 1.20, 0.35, 0.90,   0.15,   0.4, 0.10,  0.70,  3.0,  0.40,  0.04,
     0.020, 3,   1000, 6000, 0.0008, 0.0015, 60,  0.006, 0.080, 4000, 10000, 0.8},  // dry seeds
    {3.0,   1.2, 1.20, 0.35, 0.90,   0.15,   0.4, 0.10,  0.70,  3.0,  0.40,  0.25,
     0.020, 3,   1000, 6000, 0.0008, 0.0015, 60,  0.006, 0.080, 4000, 10000, 0.8},  // wet seeds
}};

// Moisture: pore water adds viscous loss (damping), wets grain contacts (fewer, softer collapse
// events, much quieter crunch) and loads the struck surface (quieter tap).
double MoistureDamping(double theta) { return 1.0 + 4.0 * theta; }
double MoistureEvents(double theta) { return std::exp(-2.0 * theta); }
double MoistureCrunch(double theta) { return std::exp(-4.0 * theta); }
double MoistureTap(double theta) { return std::exp(-3.0 * theta); }

// ---- Rig, pad and sensor constants (shared by every terrain). ----------------------------------
constexpr double kReferenceForceN = 250.0;
constexpr double kPadIndentation250Mm = 4.0;    // silicone pad compression at 250 N
constexpr double kPadAlpha = 0.5;               // pad Hunt-Crossley damping (s/m)
constexpr double kPadLinearDamping = 60.0;      // rubber internal loss (N s/m)
constexpr double kPadTensionStiffness = 2.0e5;  // sole hanging on the pad (N/m)
constexpr double kPadTensionDamping = 150.0;    // ~critical for the sole mass
constexpr double kSoleMassKg = 0.03;            // pad sole + sensor board
constexpr double kPadThicknessMm = 10.0;
constexpr double kStartGapLoMm = 3.5;  // start height above the (re-placed) surface
constexpr double kStartGapHiMm = 5.0;
constexpr double kMaxPressS = 3.0;        // safety: hold anyway if the target is never met
constexpr double kRecoveryTauS = 0.3;     // recoverable creep relaxes back
constexpr double kCollapseRampS = 0.001;  // a collapse drops the surface over 1 ms
constexpr double kHoldEventRate = 0.15;   // collapse events per second of hold / per press
constexpr double kContactOnN = 1.0;       // ground-truth contact threshold
// Tactile strips: 6 cells at 7 mm pitch (42 mm strip), 8 mm wide; pad curvature radii.
constexpr double kCellPitchMm = 7.0;
constexpr double kCellWidthMm = 8.0;
constexpr double kPadRadiusLongMm = 150.0;
constexpr double kPadRadiusTransMm = 25.0;
constexpr double kKpaPerN = 0.8;  // cell reading per newton on the cell
constexpr double kRubberLagS = 0.025;
constexpr double kCellNoiseKpa = 0.015;
constexpr double kCellResolutionKpa = 0.01;
constexpr double kCellTempCoefKpa = 0.03;  // per deg C
constexpr double kCellDriftKpaS = 0.006;   // std of the per-cell drift slope
constexpr double kCommonDriftKpaS = 0.004;
// Accelerometer: two one-pole low-passes at 16 Hz (the sensor's digital filter), noise, 1 mg LSB.
constexpr double kAccelCutoffHz = 16.0;
constexpr double kAccelNoiseG = 0.004;
constexpr double kAccelResolutionG = 0.001;
constexpr double kGravity = 9.81;
constexpr double kLateralHz = 40.0;  // lateral pad mode driven by collapse kicks
// Capacitive electrode: tau = R (C0 + C1 (eps - 1) coupling), square drive with 20 % charge.
constexpr double kCapR = 5.0e6;
constexpr double kCapC0 = 10.0e-12;
constexpr double kCapC1 = 1.5e-12;
constexpr double kCapChargeTauS = 3.0e-6;
constexpr double kCapDriveHz = 1000.0;
constexpr double kCapChargeDuty = 0.2;
constexpr double kElectrodeDepthMm = 2.0;
constexpr double kElectrodeH0Mm = 1.5;
constexpr double kCapTempCoef = 0.002;  // relative C0 change per deg C
constexpr double kCapNoise = 0.004;
constexpr double kCapMains = 0.006;
constexpr double kCapResolution = 1.0 / 4096.0;
// Microphone ambient (full scale): white floor, low rumble, motor hum harmonics, gear whine.
constexpr double kMicWhite = 0.0025;
constexpr double kMicRumble = 0.008;
constexpr double kMicHum = 0.004;
constexpr double kMicWhine = 0.0015;
constexpr double kReleaseTapFraction = 0.25;
constexpr double kReferenceSpeed = 0.050;

// ---- Deterministic random numbers: core SplitMix64 + our own Box-Muller. ------------------------
std::uint64_t Mix(std::uint64_t x) {
  core::SplitMix64 g(x);
  return g.Next();
}
std::uint64_t HashCombine(std::uint64_t h, std::uint64_t v) { return Mix(h ^ Mix(v + 0x632BE59BD9B4E019ULL)); }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double Uniform() { return gen_.Uniform(); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * gen_.Uniform(); }
  double LogUniform(double lo, double hi) { return lo * std::exp(std::log(hi / lo) * gen_.Uniform()); }
  double Gaussian() { return normal_.Next(gen_); }
  double Clipped() { return std::clamp(Gaussian(), -3.0, 3.0); }
  // Log-normal factor with median 1.
  double Factor(double sigma) { return std::exp(sigma * Clipped()); }
  double Exponential(double mean) { return -mean * std::log(1.0 - gen_.Uniform()); }

 private:
  core::SplitMix64 gen_;
  core::BoxMuller normal_;
};

// Two-pole resonator y[n] = 2 r cos(w) y[n-1] - r^2 y[n-2] + x[n]: one damped mode.
struct Mode {
  double a1 = 0.0;
  double a2 = 0.0;
  double gain = 0.0;  // impulse weight (sin w normalises the impulse response amplitude)
  double y1 = 0.0;
  double y2 = 0.0;
  double Step(double x) {
    const double y = a1 * y1 - a2 * y2 + x * gain;
    y2 = y1;
    y1 = y;
    return y;
  }
};

// RBJ band-pass biquad (0 dB peak), direct form I.
struct BandPass {
  double b0 = 0, b2 = 0, a1 = 0, a2 = 0;
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  void Design(double f_hz, double q, double fs) {
    const double w = 2.0 * std::numbers::pi * f_hz / fs;
    const double alpha = std::sin(w) / (2.0 * q);
    const double a0 = 1.0 + alpha;
    b0 = alpha / a0;
    b2 = -alpha / a0;
    a1 = -2.0 * std::cos(w) / a0;
    a2 = (1.0 - alpha) / a0;
  }
  double Step(double x) {
    const double y = b0 * x + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    return y;
  }
};

// Quadrature oscillator (rotation), renormalised now and then: a stationary tone without sin().
struct Oscillator {
  double c = 1.0, s = 0.0, cw = 1.0, sw = 0.0;
  void Init(double f_hz, double fs, double phase) {
    c = std::cos(phase);
    s = std::sin(phase);
    cw = std::cos(2.0 * std::numbers::pi * f_hz / fs);
    sw = std::sin(2.0 * std::numbers::pi * f_hz / fs);
  }
  double Step() {
    const double nc = c * cw - s * sw;
    s = c * sw + s * cw;
    c = nc;
    return s;
  }
  void Renormalise() {
    const double r = std::sqrt(c * c + s * s);
    c /= r;
    s /= r;
  }
};

struct Burst {
  double amp;
  double decay;  // per sample
  int remaining;
  int filter;
};

double Quantise(double x, double step) { return std::round(x / step) * step; }

double PowN(double d, double n) { return n == 1.5 ? d * std::sqrt(d) : std::pow(d, n); }

double CrimPermittivity(const TerrainParams& p, double theta) {
  constexpr double kEpsWater = 80.0;
  const double phi = p.porosity;
  const double t = std::min(theta, phi);
  const double root = (1.0 - phi) * std::sqrt(p.eps_solid) + t * std::sqrt(kEpsWater) + (phi - t) * 1.0;
  return root * root;
}

// Pressure under one strip of 6 cells. The pad's contact length grows with the total sink
// (a = sqrt(2 R sink), the geometry of a curved pad), the profile (1 - x^2/a^2)^gamma flattens on a
// compliant terrain; the strip covers 42 mm x 8 mm, so a wide, deep contact (foam) puts part of
// the load beside the cells. `factor` is the per-cell unevenness.
void StripCellForces(double force_n, double sink_mm, double terrain_sink_mm, double centre_mm,
                     const std::array<double, kImpactPadCellsPerStrip>& factor,
                     std::array<double, kImpactPadCellsPerStrip>& out) {
  out.fill(0.0);
  if (force_n <= 0.0 || sink_mm <= 1e-6) return;
  const double a = std::sqrt(2.0 * kPadRadiusLongMm * sink_mm);
  const double b = std::sqrt(2.0 * kPadRadiusTransMm * sink_mm);
  const double gamma = 0.5 / (1.0 + std::max(0.0, terrain_sink_mm) / 3.0);
  const double total = a * std::sqrt(std::numbers::pi) * std::tgamma(gamma + 1.0) / std::tgamma(gamma + 1.5);
  const double trans = std::min(1.0, kCellWidthMm / (2.0 * b));
  constexpr int kPoints = 8;
  for (std::size_t i = 0; i < kImpactPadCellsPerStrip; ++i) {
    const double xc = (static_cast<double>(i) - 2.5) * kCellPitchMm;
    const double lo = std::max(xc - 0.5 * kCellPitchMm, centre_mm - a);
    const double hi = std::min(xc + 0.5 * kCellPitchMm, centre_mm + a);
    if (hi <= lo) continue;
    const double h = (hi - lo) / kPoints;
    double sum = 0.0;
    for (int k = 0; k < kPoints; ++k) {
      const double u = (lo + (k + 0.5) * h - centre_mm) / a;
      sum += std::pow(std::max(0.0, 1.0 - u * u), gamma);
    }
    out[i] = force_n * (sum * h / total) * trans * factor[i];
  }
}

void Validate(const ImpactPadSimConfig& c) {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("ImpactPadSimConfig." + field + ": " + why);
  };
  if (c.impacts_per_run < 1) fail("impacts_per_run", "must be >= 1");
  if (!(c.slow_rate_hz > 0.0) || !std::isfinite(c.slow_rate_hz)) fail("slow_rate_hz", "must be > 0");
  if (!(c.fast_rate_hz >= 8000.0) || !std::isfinite(c.fast_rate_hz)) fail("fast_rate_hz", "must be >= 8000");
  if (c.slow_rate_hz >= c.fast_rate_hz) fail("slow_rate_hz", "must be below fast_rate_hz");
  if (c.contact_substeps < 1 || c.contact_substeps > 64) fail("contact_substeps", "must be in 1..64");
  if (!(c.rig_speed_m_s > 0.001 && c.rig_speed_m_s <= 1.0)) fail("rig_speed_m_s", "must be in (0.001, 1] m/s");
  if (!(c.peak_force_n >= 10.0 && c.peak_force_n <= 1000.0)) fail("peak_force_n", "must be in [10, 1000] N");
  if (!(c.hold_s >= 0.0 && c.hold_s <= 10.0)) fail("hold_s", "must be in [0, 10] s");
  if (!(c.pause_s >= 0.0 && c.pause_s <= 10.0)) fail("pause_s", "must be in [0, 10] s");
  if (!(c.lead_in_s >= 0.0 && c.lead_in_s <= 10.0)) fail("lead_in_s", "must be in [0, 10] s");
  if (!(c.tail_s >= 0.0 && c.tail_s <= 10.0)) fail("tail_s", "must be in [0, 10] s");
  if (!(c.ambient_noise_scale >= 0.0 && c.ambient_noise_scale <= 100.0))
    fail("ambient_noise_scale", "must be in [0, 100]");
}

enum class RigPhase { kPause, kPress, kHold, kLift };

}  // namespace

ImpactPadSimulator::ImpactPadSimulator(const ImpactPadSimConfig& config) : config_(config) { Validate(config_); }

ImpactPadRecording ImpactPadSimulator::Run(int terrain, int trial, int set) const {
  if (terrain < 0 || terrain >= static_cast<int>(kTerrains.size()))
    throw std::invalid_argument("ImpactPadSimulator::Run: terrain " + std::to_string(terrain) + " out of range 0.." +
                                std::to_string(kTerrains.size() - 1));
  if (trial < 0) throw std::invalid_argument("ImpactPadSimulator::Run: trial " + std::to_string(trial) + " < 0");
  if (set < 0) throw std::invalid_argument("ImpactPadSimulator::Run: set " + std::to_string(set) + " < 0");
  const ImpactPadSimConfig& cfg = config_;
  const TerrainParams& p = kTerrains[static_cast<std::size_t>(terrain)];
  const double fs = cfg.fast_rate_hz;
  const double dt_fast = 1.0 / fs;
  const double dt = dt_fast / cfg.contact_substeps;

  // ---- Seeds: the pad (same for every run of a seed), the trial, the set, the run. -------------
  const std::uint64_t base = HashCombine(0x1A9AC7'FADULL, cfg.seed);
  const std::uint64_t trial_seed =
      HashCombine(HashCombine(base, static_cast<std::uint64_t>(terrain)), static_cast<std::uint64_t>(trial));
  const std::uint64_t set_seed = HashCombine(trial_seed, 0x5E7000ULL + static_cast<std::uint64_t>(set));
  Rng pad_rng(HashCombine(base, 0xBADULL));
  Rng trial_rng(HashCombine(trial_seed, 1));
  Rng set_rng(HashCombine(set_seed, 2));
  Rng impact_rng(HashCombine(set_seed, 3));
  Rng event_rng(HashCombine(set_seed, 4));
  Rng fast_noise(HashCombine(set_seed, 5));
  Rng slow_noise(HashCombine(set_seed, 6));

  // The pad: per-cell gain and offset (manufacturing), fixed for the seed.
  std::array<double, kImpactPadTactileCells> cell_gain{};
  std::array<double, kImpactPadTactileCells> cell_offset{};
  for (std::size_t i = 0; i < kImpactPadTactileCells; ++i) {
    cell_gain[i] = pad_rng.Factor(0.08);
    cell_offset[i] = 0.6 * pad_rng.Clipped();
  }

  // ---- Trial: material batch, moisture, room (pressure, temperature), electronics tolerance. ---
  const double k_trial = trial_rng.Factor(0.08);
  const double alpha_trial = trial_rng.Factor(0.10);
  const double theta = std::max(0.0, p.moisture * (1.0 + 0.15 * trial_rng.Clipped()));
  const double tap_trial = trial_rng.Factor(0.12);
  const double crunch_trial = trial_rng.Factor(0.15);
  const double ambient_trial = trial_rng.Factor(0.20);
  const double hum_hz = trial_rng.Uniform(95.0, 105.0);
  const double whine_hz = trial_rng.Uniform(2600.0, 3400.0);
  const double temp_trial = trial_rng.Uniform(20.5, 24.5);
  const double atm_kpa = trial_rng.Uniform(99.5, 102.5);
  const double r_trial = trial_rng.Factor(0.03);
  const double c0_trial = trial_rng.Factor(0.03);
  const double drive_hz = kCapDriveHz * (1.0 + 0.002 * trial_rng.Clipped());
  const double eps_trial = CrimPermittivity(p, theta) * trial_rng.Factor(0.06);
  std::array<double, kImpactPadTactileCells> gain_trial{};
  for (double& g : gain_trial) g = trial_rng.Factor(0.03);

  // ---- Set: the terrain re-placed, the pad re-positioned, a different ambient level. ------------
  const double k_set = set_rng.Factor(0.06);
  const double start_gap = set_rng.Uniform(kStartGapLoMm, kStartGapHiMm) * 1e-3;
  const double heel_share_set = 0.58 + 0.04 * set_rng.Clipped();
  const double centre_heel = 2.5 * set_rng.Clipped();
  const double centre_front = centre_heel + 1.0 * set_rng.Clipped();
  const double tilt_x = 0.035 * set_rng.Clipped();  // rad
  const double tilt_y = 0.035 * set_rng.Clipped();
  const std::array<double, 3> accel_bias{0.015 * set_rng.Clipped(), 0.015 * set_rng.Clipped(),
                                         0.015 * set_rng.Clipped()};
  const double cross_x = 0.05 * set_rng.Clipped();
  const double cross_y = 0.05 * set_rng.Clipped();
  const double mic_set = set_rng.Factor(0.15);
  const double ambient = cfg.ambient_noise_scale * ambient_trial * set_rng.Factor(0.25);
  const double cap_gain_set = set_rng.Factor(0.05);
  const double temp_set = temp_trial + 0.3 * set_rng.Clipped();
  const double temp_slope = 0.4 / 60.0 * set_rng.Clipped();  // deg C per s
  double compaction = p.compaction_rate > 0.0 ? set_rng.Uniform(0.0, 0.15) : 0.0;
  std::array<Mode, 12> modes{};
  const int mode_count = std::min<int>(p.modes, static_cast<int>(modes.size()));
  {
    double weight_sum = 0.0;
    std::array<double, 12> w{};
    for (int j = 0; j < mode_count; ++j) {
      w[static_cast<std::size_t>(j)] = set_rng.Uniform(0.3, 1.0);
      weight_sum += w[static_cast<std::size_t>(j)];
    }
    for (int j = 0; j < mode_count; ++j) {
      Mode& m = modes[static_cast<std::size_t>(j)];
      const double f = std::min(set_rng.LogUniform(p.mode_f_lo_hz, p.mode_f_hi_hz), 0.45 * fs);
      const double tau = set_rng.LogUniform(p.mode_tau_lo_s, p.mode_tau_hi_s);
      const double r = std::exp(-1.0 / (tau * fs));
      const double w0 = 2.0 * std::numbers::pi * f / fs;
      m.a1 = 2.0 * r * std::cos(w0);
      m.a2 = r * r;
      m.gain = std::sin(w0) * w[static_cast<std::size_t>(j)] / weight_sum * 1.6;
    }
  }
  std::array<BandPass, 3> crunch_filters{};
  for (BandPass& f : crunch_filters) f.Design(set_rng.LogUniform(p.crunch_f_lo_hz, p.crunch_f_hi_hz), 1.2, fs);
  // Per-cell drift slopes (kPa/s) for this run, with a common part.
  const double common_drift = kCommonDriftKpaS * set_rng.Clipped();
  std::array<double, kImpactPadTactileCells> drift{};
  std::array<double, kImpactPadTactileCells> reseat{};
  for (std::size_t i = 0; i < kImpactPadTactileCells; ++i) {
    drift[i] = common_drift + kCellDriftKpaS * set_rng.Clipped();
    reseat[i] = 0.1 * set_rng.Clipped();
  }
  std::array<double, kImpactPadTactileCells> uneven_z{};
  for (double& z : uneven_z) z = set_rng.Gaussian();

  // Ambient oscillators.
  std::array<Oscillator, 5> tones{};
  const std::array<double, 5> tone_hz{hum_hz, 2.0 * hum_hz, 3.0 * hum_hz, whine_hz, 2.0 * whine_hz};
  const std::array<double, 5> tone_amp{kMicHum, 0.5 * kMicHum, 0.25 * kMicHum, kMicWhine, 0.5 * kMicWhine};
  for (std::size_t j = 0; j < tones.size(); ++j)
    tones[j].Init(std::min(tone_hz[j], 0.45 * fs), fs, set_rng.Uniform(0.0, 2.0 * std::numbers::pi));
  Oscillator mains;
  mains.Init(50.0, fs, set_rng.Uniform(0.0, 2.0 * std::numbers::pi));
  const double drive_phase0 = set_rng.Uniform();
  const double slow_phase = set_rng.Uniform() / cfg.slow_rate_hz;

  // ---- Terrain mechanics. ----------------------------------------------------------------------
  const double d250 = p.indentation_250_mm * 1e-3;
  const double k0 = kReferenceForceN / std::pow(d250, p.exponent_n) * k_trial * k_set;
  const double alpha = p.damping_alpha * alpha_trial * MoistureDamping(theta);
  const double k_pad = kReferenceForceN / std::pow(kPadIndentation250Mm * 1e-3, 1.5);
  const double events_per_press = p.collapse_events * MoistureEvents(theta);
  const double crunch_amp = p.crunch_amp * MoistureCrunch(theta) * crunch_trial * mic_set;
  const double tap_amp = p.tap_gain * MoistureTap(theta) * tap_trial * mic_set;

  // ---- State. ----------------------------------------------------------------------------------
  ImpactPadRecording rec;
  rec.terrain = terrain;
  rec.trial = trial;
  rec.set = set;
  rec.slow_rate_hz = cfg.slow_rate_hz;
  rec.fast_rate_hz = fs;
  const double cycle_estimate = 2.0 * start_gap / cfg.rig_speed_m_s + cfg.hold_s + cfg.pause_s + 0.8;
  const double duration_estimate = cfg.lead_in_s + cfg.tail_s + cfg.impacts_per_run * cycle_estimate;
  rec.fast.reserve(static_cast<std::size_t>(duration_estimate * fs));
  rec.slow.reserve(static_cast<std::size_t>(duration_estimate * cfg.slow_rate_hz) + 4);
  rec.contacts.reserve(static_cast<std::size_t>(cfg.impacts_per_run));

  double z_rig = -start_gap;  // rig reference (free sole position), down positive, 0 = fresh surface
  double z = z_rig;           // sole
  double v = 0.0;
  double u_plastic = 0.0;      // surface sink that stays
  double u_elastic = 0.0;      // recoverable creep
  double collapse_left = 0.0;  // surface drop still to apply (m)
  double collapse_rate = 0.0;  // m/s while dropping
  double f_terrain = 0.0;
  double f_pad = 0.0;
  double f_lag = 0.0;
  double accel_lp1 = 0.0;
  double accel_lp2 = 0.0;
  double lat_x = 0.0, lat_vx = 0.0, lat_y = 0.0, lat_vy = 0.0;  // lateral mode state
  double lat_ax_lp1 = 0.0, lat_ax_lp2 = 0.0, lat_ay_lp1 = 0.0, lat_ay_lp2 = 0.0;
  double rumble = 0.0;
  std::vector<Burst> bursts;
  bursts.reserve(64);

  RigPhase phase = RigPhase::kPause;
  double phase_end_s = cfg.lead_in_s;  // end of the current pause / hold
  double phase_start_s = 0.0;
  int impact = -1;  // impact whose cycle is running
  double target_n = 0.0;
  double speed = cfg.rig_speed_m_s;
  bool finished = false;
  bool contact_open = false;
  bool tapped = false;
  ImpactContactInterval current{};
  std::array<double, kImpactPadTactileCells> cell_factor{};
  cell_factor.fill(1.0);
  double impact_centre_jitter = 0.0;
  double heel_share_impact = heel_share_set;

  const double accel_a = 1.0 - std::exp(-2.0 * std::numbers::pi * kAccelCutoffHz * dt_fast);
  const double lag_a = 1.0 - std::exp(-dt_fast / kRubberLagS);
  const double rumble_a = std::exp(-2.0 * std::numbers::pi * 150.0 * dt_fast);
  const double rumble_gain = kMicRumble * std::sqrt(1.0 - rumble_a * rumble_a);
  const double lat_w = 2.0 * std::numbers::pi * kLateralHz;
  const double drive_period = 1.0 / drive_hz;
  double temperature = Quantise(temp_set, 0.0625);
  double next_temp_update = 0.0;
  std::size_t next_slow = 0;

  auto begin_impact = [&](double t) {
    ++impact;
    phase = RigPhase::kPress;
    phase_start_s = t;
    target_n = cfg.peak_force_n * (1.0 + 0.012 * impact_rng.Clipped());
    speed = cfg.rig_speed_m_s * (1.0 + 0.01 * impact_rng.Clipped());
    tapped = false;
    // Grains shift between impacts: AR(1) of the unevenness pattern.
    const double rho = p.shift_correlation;
    const double innov = std::sqrt(std::max(0.0, 1.0 - rho * rho));
    for (std::size_t i = 0; i < kImpactPadTactileCells; ++i) {
      uneven_z[i] = rho * uneven_z[i] + innov * impact_rng.Gaussian();
      const double s = p.unevenness_sigma;
      cell_factor[i] = std::exp(s * uneven_z[i] - 0.5 * s * s);
    }
    impact_centre_jitter = (0.4 + 3.0 * p.unevenness_sigma) * impact_rng.Clipped();
    heel_share_impact = heel_share_set + 0.02 * impact_rng.Clipped();
  };

  for (std::size_t m = 0; !finished; ++m) {
    const double t = static_cast<double>(m) * dt_fast;
    // ---- Rig state machine (evaluated once per fast sample). ----
    switch (phase) {
      case RigPhase::kPause:
        if (t >= phase_end_s) {
          if (impact + 1 >= cfg.impacts_per_run) {
            finished = true;
          } else {
            begin_impact(t);
          }
        }
        break;
      case RigPhase::kHold:
        if (t >= phase_end_s) phase = RigPhase::kLift;
        break;
      case RigPhase::kPress:
      case RigPhase::kLift:
        break;
    }
    if (finished) break;

    // ---- Contact dynamics, sub-stepped. ----
    double accel_sum = 0.0;
    const double k_now = k0 * (1.0 + p.compaction_stiffening * compaction);
    const double loose = 1.0 - compaction;
    for (int sub = 0; sub < cfg.contact_substeps; ++sub) {
      double v_rig = 0.0;
      if (phase == RigPhase::kPress) {
        v_rig = speed;
      } else if (phase == RigPhase::kLift) {
        v_rig = -speed;
      }
      z_rig += v_rig * dt;
      if (phase == RigPhase::kLift && z_rig <= -start_gap) {
        z_rig = -start_gap;
        v_rig = 0.0;
        phase = RigPhase::kPause;
        phase_end_s = t + cfg.pause_s + (impact + 1 >= cfg.impacts_per_run ? cfg.tail_s : 0.0);
      }
      // Surface: creep (plastic + recoverable) and collapse drops.
      const double creep = p.creep_mm_s * 1e-3 * (f_terrain / kReferenceForceN) * loose;
      double surface_rate = creep;
      u_plastic += p.plastic_fraction * creep * dt;
      u_elastic += ((1.0 - p.plastic_fraction) * creep - u_elastic / kRecoveryTauS) * dt;
      surface_rate -= u_elastic / kRecoveryTauS;
      if (collapse_left > 0.0) {
        const double step = std::min(collapse_left, collapse_rate * dt);
        u_plastic += step;
        collapse_left -= step;
        surface_rate += step / dt;
      }
      const double surface = u_plastic + u_elastic;
      const double d = z - surface;
      const double d_dot = v - surface_rate;
      double ft = 0.0;
      if (d > 0.0) ft = std::max(0.0, k_now * PowN(d, p.exponent_n) * (1.0 + alpha * d_dot));
      const double pc = z_rig - z;
      const double pc_dot = v_rig - v;
      double fp = 0.0;
      if (pc > 0.0) {
        fp = std::max(0.0, k_pad * pc * std::sqrt(pc) * (1.0 + kPadAlpha * pc_dot)) + kPadLinearDamping * pc_dot;
      } else {
        fp = kPadTensionStiffness * pc + kPadTensionDamping * pc_dot;
      }
      const double a = (fp - ft) / kSoleMassKg;
      v += a * dt;
      z += v * dt;
      accel_sum += a;

      // Collapse events while the load rises (and slowly during the hold).
      if (events_per_press > 0.0 && ft > 5.0) {
        double hazard = 0.0;
        const double rise = ft - f_terrain;
        if (rise > 0.0) hazard += events_per_press * loose * rise / kReferenceForceN;
        if (phase == RigPhase::kHold)
          hazard += kHoldEventRate * events_per_press * loose * (ft / kReferenceForceN) * dt;
        if (hazard > 0.0 && event_rng.Uniform() < hazard) {
          const double drop = event_rng.Exponential(p.collapse_drop_mm * 1e-3);
          collapse_left += drop;
          collapse_rate = std::max(collapse_rate, drop / kCollapseRampS);
          // Sideways kick of the sole: a fraction of the drop velocity in a random direction.
          const double kick = event_rng.Uniform(0.2, 0.8) * drop / kCollapseRampS;
          const double dir = event_rng.Uniform(0.0, 2.0 * std::numbers::pi);
          lat_vx += kick * std::cos(dir);
          lat_vy += kick * std::sin(dir);
          if (bursts.size() < 64) {
            const double tau_samples = std::max(1.0, p.crunch_ms * 1e-3 / 3.0 * fs);
            bursts.push_back(
                Burst{crunch_amp * event_rng.Factor(0.5) * std::sqrt(drop / (p.collapse_drop_mm * 1e-3) + 0.2),
                      std::exp(-1.0 / tau_samples), static_cast<int>(5.0 * tau_samples),
                      static_cast<int>(event_rng.Uniform() * 3.0) % 3});
          }
        }
      }
      // Tap at contact onset and release (the terrain's modes struck through the pad).
      if (!tapped && d > 0.0 && (phase == RigPhase::kPress)) {
        tapped = true;
        const double amp = tap_amp * std::max(0.0, d_dot) / kReferenceSpeed * impact_rng.Factor(0.25);
        for (int j = 0; j < mode_count; ++j)
          modes[static_cast<std::size_t>(j)].y1 += amp * modes[static_cast<std::size_t>(j)].gain;
      }
      f_terrain = ft;
      f_pad = fp;
      if (phase == RigPhase::kPress && fp >= target_n) {
        phase = RigPhase::kHold;
        phase_end_s = t + cfg.hold_s;
        v_rig = 0.0;
      } else if (phase == RigPhase::kPress && t - phase_start_s > kMaxPressS) {
        phase = RigPhase::kHold;
        phase_end_s = t + cfg.hold_s;
      }
    }
    collapse_rate = collapse_left > 0.0 ? collapse_rate : 0.0;

    // ---- Ground-truth contact interval. ----
    if (impact >= 0) {
      if (!contact_open && f_terrain > kContactOnN && phase == RigPhase::kPress) {
        contact_open = true;
        current = ImpactContactInterval{t, t, t, 0.0};
      }
      if (contact_open) {
        if (f_pad > current.peak_force_n) {
          current.peak_force_n = f_pad;
          current.peak_time_s = t;
        }
        if (f_terrain > kContactOnN) current.end_s = t;
        if ((phase == RigPhase::kLift || phase == RigPhase::kPause) && f_terrain <= kContactOnN * 0.5 &&
            t - current.end_s > 0.02) {
          contact_open = false;
          rec.contacts.push_back(current);
          current = ImpactContactInterval{};
          // Release tap, then the bed compacts a little more.
          const double amp = kReleaseTapFraction * tap_amp * speed / kReferenceSpeed * impact_rng.Factor(0.25);
          for (int j = 0; j < mode_count; ++j)
            modes[static_cast<std::size_t>(j)].y1 -= amp * modes[static_cast<std::size_t>(j)].gain;
          compaction += p.compaction_rate * (1.0 - compaction);
        }
      }
    }

    // ---- Lateral mode (collapse kicks) and accelerometer low-pass at the fast rate. ----
    const double lat_ax = -lat_w * lat_w * lat_x - 2.0 * 0.7 * lat_w * lat_vx;
    const double lat_ay = -lat_w * lat_w * lat_y - 2.0 * 0.7 * lat_w * lat_vy;
    lat_vx += lat_ax * dt_fast;
    lat_vy += lat_ay * dt_fast;
    lat_x += lat_vx * dt_fast;
    lat_y += lat_vy * dt_fast;
    const double a_down = accel_sum / cfg.contact_substeps;
    accel_lp1 += accel_a * (a_down - accel_lp1);
    accel_lp2 += accel_a * (accel_lp1 - accel_lp2);
    lat_ax_lp1 += accel_a * (lat_ax - lat_ax_lp1);
    lat_ax_lp2 += accel_a * (lat_ax_lp1 - lat_ax_lp2);
    lat_ay_lp1 += accel_a * (lat_ay - lat_ay_lp1);
    lat_ay_lp2 += accel_a * (lat_ay_lp1 - lat_ay_lp2);
    f_lag += lag_a * (f_pad - f_lag);

    // ---- Microphone. ----
    double sound = 0.0;
    for (int j = 0; j < mode_count; ++j) sound += modes[static_cast<std::size_t>(j)].Step(0.0);
    if (!bursts.empty()) {
      // Independent gaussian bursts into one filter sum to one gaussian of variance sum(amp^2).
      std::array<double, 3> var{};
      for (Burst& b : bursts) {
        var[static_cast<std::size_t>(b.filter)] += b.amp * b.amp;
        b.amp *= b.decay;
        --b.remaining;
      }
      std::erase_if(bursts, [](const Burst& b) { return b.remaining <= 0; });
      for (std::size_t j = 0; j < 3; ++j)
        sound += crunch_filters[j].Step(var[j] > 0.0 ? std::sqrt(var[j]) * fast_noise.Gaussian() : 0.0);
    } else {
      for (BandPass& f : crunch_filters) sound += f.Step(0.0);
    }
    rumble = rumble_a * rumble + rumble_gain * fast_noise.Gaussian();
    double amb = kMicWhite * fast_noise.Gaussian() + rumble;
    for (std::size_t j = 0; j < tones.size(); ++j) amb += tone_amp[j] * tones[j].Step();
    const double mic = std::clamp(sound + ambient * amb, -1.0, 1.0);

    // ---- Capacitive electrode. ----
    const double surface = u_plastic + u_elastic;
    const double gap_mm = std::max(0.0, surface - z) * 1e3;
    const double pad_comp_mm = std::clamp((z_rig - z) * 1e3, 0.0, 0.8 * kPadThicknessMm);
    const double sink_mm = std::max(0.0, z - surface) * 1e3;
    const double h_mm = kElectrodeDepthMm * (1.0 - pad_comp_mm / kPadThicknessMm) + gap_mm;
    const double coupling = (1.0 + sink_mm / 5.0) / (1.0 + h_mm / kElectrodeH0Mm);
    const double temp_now = temp_set + temp_slope * t;
    const double cap = kCapC0 * c0_trial * (1.0 + kCapTempCoef * (temp_now - 22.0)) +
                       kCapC1 * cap_gain_set * (eps_trial - 1.0) * coupling;
    const double tau = kCapR * r_trial * cap;
    const double ph = std::fmod(t * drive_hz + drive_phase0, 1.0);
    const double t_discharge = (1.0 - kCapChargeDuty) * drive_period;
    double vcap = 0.0;
    if (ph < kCapChargeDuty) {
      const double low = std::exp(-t_discharge / tau);
      vcap = 1.0 - (1.0 - low) * std::exp(-ph * drive_period / kCapChargeTauS);
    } else {
      vcap = std::exp(-(ph - kCapChargeDuty) * drive_period / tau);
    }
    vcap += ambient * (kCapNoise * fast_noise.Gaussian() + kCapMains * mains.Step());
    vcap = Quantise(std::clamp(vcap, 0.0, 1.0), kCapResolution);
    if ((m & 1023U) == 0) {
      for (Oscillator& o : tones) o.Renormalise();
      mains.Renormalise();
    }
    rec.fast.push_back(ImpactPadFastFrame{t, static_cast<float>(mic), static_cast<float>(vcap)});

    // ---- 38 Hz frames at their own clock. ----
    while (slow_phase + static_cast<double>(next_slow) / cfg.slow_rate_hz <= t) {
      const double ts = slow_phase + static_cast<double>(next_slow) / cfg.slow_rate_hz;
      ++next_slow;
      if (ts >= next_temp_update) {
        temperature = Quantise(temp_now + 0.03 * slow_noise.Gaussian(), 0.0625);
        next_temp_update += 1.0;
      }
      ImpactPadSlowFrame frame{};
      frame.time_s = ts;
      frame.temperature_c = static_cast<float>(temperature);
      const double total_sink = std::max(0.0, z_rig - z) * 1e3 + sink_mm;
      const double heel = 0.5 + (heel_share_impact - 0.5) / (1.0 + sink_mm / 6.0);
      std::array<double, kImpactPadCellsPerStrip> fac{};
      std::array<double, kImpactPadCellsPerStrip> out{};
      for (int strip = 0; strip < 2; ++strip) {
        const std::size_t first = static_cast<std::size_t>(strip) * kImpactPadCellsPerStrip;
        for (std::size_t i = 0; i < kImpactPadCellsPerStrip; ++i) fac[i] = cell_factor[first + i];
        const double share = strip == 1 ? heel : 1.0 - heel;
        const double centre = (strip == 1 ? centre_heel : centre_front) + impact_centre_jitter;
        StripCellForces(std::max(0.0, f_lag) * share, total_sink, sink_mm, centre, fac, out);
        for (std::size_t i = 0; i < kImpactPadCellsPerStrip; ++i) {
          const std::size_t c = first + i;
          const double kpa = atm_kpa + cell_offset[c] + reseat[c] + drift[c] * ts +
                             kCellTempCoefKpa * (temp_now - 22.0) + cell_gain[c] * gain_trial[c] * kKpaPerN * out[i] +
                             kCellNoiseKpa * slow_noise.Gaussian();
          frame.tactile_kpa[c] = static_cast<float>(Quantise(kpa, kCellResolutionKpa));
        }
      }
      // Proper acceleration: z up (away from the terrain) = gravity reaction - downward acceleration.
      const double az = (kGravity - accel_lp2) / kGravity;
      const double ax = lat_ax_lp2 / kGravity;
      const double ay = lat_ay_lp2 / kGravity;
      const std::array<double, 3> g_axes{ax + std::sin(tilt_x) + cross_x * (az - 1.0),
                                         ay + std::sin(tilt_y) + cross_y * (az - 1.0),
                                         az * std::cos(tilt_x) * std::cos(tilt_y)};
      for (std::size_t j = 0; j < 3; ++j)
        frame.accel_g[j] = static_cast<float>(
            Quantise(g_axes[j] + accel_bias[j] + kAccelNoiseG * slow_noise.Gaussian(), kAccelResolutionG));
      rec.slow.push_back(frame);
    }
  }
  if (contact_open) rec.contacts.push_back(current);
  return rec;
}

}  // namespace underfoot::sim
