// Skin-vibration simulator: an object held between two skin-covered forearms (Kaboli et al. 2015).
//
// Per record (see docs/sim_skin_slide.md):
//   1. contact law: per arm, the closure delta (mm) compresses the skin cover and the object in
//      series, delta = F / k_skin + F / k_core + layer (1 - exp(-F / F_layer)) (a compliant surface
//      layer that densifies over a stiff core), with viscoelastic relaxation of a fraction of F;
//   2. sliding: the object starts at rest under static friction; the arms open at a constant speed,
//      the normal force falls, slip starts when m g > 2 mu_s N and the object then obeys
//      m dv/dt = m g - 2 mu_k N - c v (c: the skin cover's viscous sliding drag), until its top
//      edge passes the contact and it drops out; grip: an admittance controller closes the arms
//      (speed-limited) until the normal force reaches the least force that holds the object,
//      m g / (2 mu_s) times a margin, through a 12 Hz arm servo;
//   3. contact geometry: the flat face meets a curved forearm (radius 45 mm) over a half-width
//      a = sqrt(2 R delta), the pressure profile (1 - u^2 / a^2)^gamma flattening with the object's
//      indentation; each cell row takes the load inside its extent, the face's length along the
//      forearm and its placement decide which cells it covers;
//   4. vibration: every contacting cell reads the object's surface at xi = u_cell + s(t) (s = slide
//      distance): a relief (normal displacement) and a friction roughness (tangential force
//      fluctuation mu_k N rho(xi)) from each lane's own spatial profile (band-limited gaussian, or
//      the bubble lattice's bump train), glass's stick-slip events, all through the material's own
//      low-pass (a soft object smooths the excitation) and the cell's mount resonance (~180 Hz),
//      differentiated twice to acceleration, projected on each cell's tilted, rotated axes;
//   5. sensors: internal rate 8 x 250 Hz, the sensor's two-stage linear-phase FIR decimator
//      (2 kHz -> 500 Hz -> 250 Hz, >= 60 dB stop above 125 Hz), noise added before the last stage;
//      gravity through the arm's pose and slow wander, bias, gain, 10-bit +-2 g quantisation; force sensors: the cell's
//      load over 3 supports by the load centroid, 8 ms elastomer lag, gain, noise, clamped at 0.
#include "underfoot/sim/skin_slide_sim.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

#include "underfoot/core/random.hpp"

namespace underfoot::sim {
namespace {

// ---- Per-texture parameters: the ONE table to tune. ----------------------------------------------
struct TextureParams {
  // Friction of the skin's elastomer cover on the surface: static coefficient, kinetic / static.
  double mu_static;
  double kinetic_ratio;
  double drag_factor;  // multiplies the skin's viscous sliding drag
  // Relief: the cell's effective normal displacement, RMS (um) of a band-limited gaussian profile
  // between spatial wavelengths [lambda_short, lambda_long] (mm); with bump_pitch_mm > 0, the peak
  // height (um) of a bump train at that pitch instead.
  double relief_um;
  double relief_lambda_short_mm;
  double relief_lambda_long_mm;
  double bump_pitch_mm;
  // Friction roughness: RMS of the relative fluctuation of the kinetic friction, its band (mm), and
  // the lateral / sliding-direction ratio of the fluctuating friction force.
  double friction_rough;
  double friction_lambda_short_mm;
  double friction_lambda_long_mm;
  double lateral_ratio;
  // Soft material's temporal low-pass of the excitation (Hz, 2 poles; 0 = none).
  double material_lp_hz;
  // Stick-slip events per metre slid, each releasing this fraction (at most) of (mu_s - mu_k) N.
  double stick_slip_per_m;
  double stick_slip_drop;
  // Compliance: surface layer (mm of usable indentation, characteristic force N), stiff core (N/mm),
  // relaxing fraction of the force and its time constant (s).
  double layer_mm;
  double layer_force_n;
  double core_n_per_mm;
  double relax_fraction;
  double relax_tau_s;
};

// Index order = kSkinTextures.
constexpr std::array<TextureParams, 5> kTextures = {{
    // mu_s  k/s   drag  relief  l_s   l_l  pitch  rough  l_s   l_l  lat  lp   stick drop  layer F_L  core relax tau
    {1.00, 0.80, 1.00, 4.0, 0.25, 2.0, 0.0, 0.080, 0.25, 2.0, 0.70, 0, 0, 0, 0.30, 3.0, 10, 0.02, 0.20},    // sand
    {0.95, 0.58, 0.90, 0.02, 0.5, 5.0, 0.0, 0.004, 0.5, 5.0, 0.30, 0, 30, 0.15, 0.0, 1.0, 50, 0.00, 0.20},  // glass
    {1.10, 0.82, 1.50, 30.0, 1.0, 6.0, 0.0, 0.100, 1.0, 6.0, 0.60, 12, 0, 0, 6.0, 6.0, 10, 0.15, 0.25},     // sponge
    {0.55, 0.76, 1.00, 1.0, 0.10, 1.0, 0.0, 0.035, 0.10, 1.0, 0.40, 400, 0, 0, 0.15, 2.0, 10, 0.02, 0.20},  // paper
    {0.75, 0.80, 1.10, 800.0, 0.0, 0.0, 10.0, 0.020, 0.5, 5.0, 0.30, 60, 0, 0, 1.5, 1.5, 10, 0.05, 0.15},   // bubble
}};

// ---- Robot, skin and sensor constants (shared by every texture). ---------------------------------
constexpr double kGravity = 9.81;
constexpr double kForearmRadiusMm = 45.0;   // curvature of the forearm across the slide
constexpr double kRowOffsetMm = 20.0;       // upper / lower cell rows from the centre row
constexpr double kCellHalfHeightMm = 10.0;  // a cell's extent along the slide
constexpr double kCellWidthMm = 23.0;       // cell pitch along the forearm
constexpr double kSkinNPerMm = 4.0;         // skin cover under one arm's contact
constexpr double kCellShearNPerMm = 8.0;    // one cell's tangential mount stiffness
constexpr double kCellNormalNPerMm = 0.5;   // relief -> force modulation of one cell
constexpr double kCellResonanceHz = 180.0;  // cell mass on the skin foam
constexpr double kCellDamping = 0.3;
constexpr double kFrictionToNormal = 0.25;
constexpr double kArmShearNPerMm = 60.0;     // one arm's skin patch + cover in shear
constexpr double kObjectShearDamping = 0.2;  // rocking: tangential fluctuation seen normally
constexpr double kSensorRadiusMm = 7.0;      // 3 force sensors on a circle, 120 deg apart
constexpr double kForceLagS = 0.008;         // elastomer over the force sensors
constexpr double kAdmittanceNSPerMm = 0.1;   // grip controller: speed = (F_target - F) / b
constexpr double kArmServoHz = 12.0;
constexpr double kArmServoDamping = 0.7;
constexpr double kAccelRangeG = 2.0;  // 10-bit, +-2 g
constexpr double kAccelLsb = 2.0 * kAccelRangeG * kGravity / 1024.0;
constexpr double kForceRangeN = 40.0;
constexpr double kDecimatorStopDb = 60.0;
constexpr int kIntegrationPoints = 8;

// Cell layout of one patch (hexagonal): row offset u along the slide (mm, + up), x along the
// forearm (mm), and the lane (track on the object's face) it reads.
struct CellPlace {
  double u;
  double x;
  int lane;
};
constexpr std::array<CellPlace, kSkinCellsPerArm> kCellPlaces = {{{kRowOffsetMm, -11.5, 1},
                                                                  {kRowOffsetMm, 11.5, 3},
                                                                  {0.0, -23.0, 0},
                                                                  {0.0, 0.0, 2},
                                                                  {0.0, 23.0, 4},
                                                                  {-kRowOffsetMm, -11.5, 1},
                                                                  {-kRowOffsetMm, 11.5, 3}}};
constexpr int kLanes = 5;
constexpr std::array<double, 3> kRowU = {kRowOffsetMm, 0.0, -kRowOffsetMm};
int RowOf(double u) { return u > 1.0 ? 0 : (u < -1.0 ? 2 : 1); }

// ---- Deterministic random numbers: core SplitMix64 + Box-Muller. ---------------------------------
std::uint64_t Mix(std::uint64_t x) {
  core::SplitMix64 g(x);
  return g.Next();
}
std::uint64_t HashCombine(std::uint64_t h, std::uint64_t v) { return Mix(h ^ Mix(v + 0x2545F4914F6CDD1DULL)); }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double Uniform() { return gen_.Uniform(); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * gen_.Uniform(); }
  std::size_t Index(std::size_t n) { return gen_.UniformIndex(n); }
  double Gaussian() { return normal_.Next(gen_); }
  double Clipped() { return std::clamp(Gaussian(), -3.0, 3.0); }
  double Factor(double sigma) { return std::exp(sigma * Clipped()); }  // log-normal, median 1
  double Exponential(double mean) { return -mean * std::log(1.0 - gen_.Uniform()); }

 private:
  core::SplitMix64 gen_;
  core::BoxMuller normal_;
};

// RBJ biquad (direct form I): low-pass (unit DC gain) or high-pass.
struct Biquad {
  double b0 = 1, b1 = 0, b2 = 0, a1 = 0, a2 = 0;
  double x1 = 0, x2 = 0, y1 = 0, y2 = 0;
  void Design(double f, double q, double fs, bool high_pass) {
    const double w = 2.0 * std::numbers::pi * f / fs;
    const double alpha = std::sin(w) / (2.0 * q);
    const double c = std::cos(w);
    const double a0 = 1.0 + alpha;
    const double k = high_pass ? (1.0 + c) / 2.0 : (1.0 - c) / 2.0;
    b0 = k / a0;
    b1 = (high_pass ? -2.0 * k : 2.0 * k) / a0;
    b2 = k / a0;
    a1 = -2.0 * c / a0;
    a2 = (1.0 - alpha) / a0;
  }
  void Prime(double x) {  // steady state under a constant input (low-pass)
    x1 = x2 = x;
    y1 = y2 = x;
  }
  double Step(double x) {
    const double y = b0 * x + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = x;
    y2 = y1;
    y1 = y;
    return y;
  }
};

// Band-limited gaussian profile on a grid of step dx (mm): white noise through 2nd-order
// Butterworth high-pass (1 / lambda_long) and low-pass (1 / lambda_short), unit RMS.
std::vector<double> BandNoiseProfile(Rng& rng, std::size_t n, double dx, double lambda_short, double lambda_long) {
  Biquad hp, lp;
  const double fs = 1.0 / dx;
  hp.Design(1.0 / lambda_long, std::numbers::sqrt2 / 2.0, fs, true);
  lp.Design(std::min(1.0 / lambda_short, 0.4 * fs), std::numbers::sqrt2 / 2.0, fs, false);
  const std::size_t warm = static_cast<std::size_t>(std::ceil(4.0 * lambda_long / dx));
  std::vector<double> out(n);
  double ss = 0.0;
  for (std::size_t i = 0; i < n + warm; ++i) {
    const double y = lp.Step(hp.Step(rng.Gaussian()));
    if (i >= warm) {
      out[i - warm] = y;
      ss += y * y;
    }
  }
  const double rms = std::sqrt(ss / static_cast<double>(n));
  if (rms > 0.0)
    for (double& y : out) y /= rms;
  return out;
}

// Bubble row under a cell: raised-cosine bumps (width 0.8 pitch) at the pitch with 4 % position and
// 12 % height jitter, peak 1, mean removed. `phase` in [0, pitch).
std::vector<double> BumpProfile(Rng& rng, std::size_t n, double dx, double pitch, double phase) {
  std::vector<double> out(n, 0.0);
  const double half_width = 0.4 * pitch;
  const double length = static_cast<double>(n) * dx;
  for (double c = phase - pitch; c < length + pitch; c += pitch) {
    const double centre = c + 0.04 * pitch * rng.Clipped();
    const double h = std::max(0.3, 1.0 + 0.12 * rng.Clipped());
    const double lo = std::max(0.0, std::ceil((centre - half_width) / dx));
    const double hi = std::min(static_cast<double>(n) - 1.0, std::floor((centre + half_width) / dx));
    for (double i = lo; i <= hi; i += 1.0) {
      const double d = (i * dx - centre) / half_width;
      out[static_cast<std::size_t>(i)] += h * 0.5 * (1.0 + std::cos(std::numbers::pi * d));
    }
  }
  double mean = 0.0;
  for (double y : out) mean += y;
  mean /= static_cast<double>(n);
  for (double& y : out) y -= mean;
  return out;
}

double Interp(const std::vector<double>& p, double pos) {
  const double maxpos = static_cast<double>(p.size()) - 1.001;
  const double q = std::clamp(pos, 0.0, maxpos);
  const double fl = std::floor(q);
  const std::size_t i = static_cast<std::size_t>(fl);
  const double f = q - fl;
  return p[i] + f * (p[i + 1] - p[i]);
}

// Series contact of the skin cover and the object: closure D(F) (mm) for normal force F (N).
struct ContactLaw {
  double compliance;  // mm/N: skin + core
  double core_compliance;
  double layer_mm;
  double layer_force;
  double Closure(double f) const { return f * compliance + layer_mm * (1.0 - std::exp(-f / layer_force)); }
  double ObjectIndentation(double f) const {
    return f * core_compliance + layer_mm * (1.0 - std::exp(-f / layer_force));
  }
  double dClosure(double f) const { return compliance + layer_mm / layer_force * std::exp(-f / layer_force); }
  // Inverse of the closure (D is increasing and concave: Newton from a warm start).
  double Force(double delta, double guess) const {
    if (delta <= 0.0) return 0.0;
    double f = std::max(0.0, guess);
    for (int it = 0; it < 30; ++it) {
      const double step = (Closure(f) - delta) / dClosure(f);
      f = std::max(0.0, f - step);
      if (std::abs(step) < 1e-9 * (1.0 + f)) break;
    }
    return f;
  }
};

// Kaiser-windowed sinc low-pass (linear phase, odd length, unit DC gain) at rate fs: gain 1 below
// pass_hz, >= 60 dB attenuation above stop_hz.
std::vector<double> DesignLowPass(double fs, double pass_hz, double stop_hz) {
  const double cutoff = 0.5 * (pass_hz + stop_hz);
  const double transition = stop_hz - pass_hz;
  const double beta = 0.1102 * (kDecimatorStopDb - 8.7);
  auto i0 = [](double x) {
    double sum = 1.0, term = 1.0;
    for (int k = 1; k < 60; ++k) {
      term *= (x / (2.0 * k)) * (x / (2.0 * k));
      sum += term;
      if (term < 1e-17 * sum) break;
    }
    return sum;
  };
  int taps =
      static_cast<int>(std::ceil((kDecimatorStopDb - 8.0) / (2.285 * 2.0 * std::numbers::pi * transition / fs))) + 1;
  if (taps % 2 == 0) ++taps;
  const double m = (taps - 1) / 2.0;
  std::vector<double> h(static_cast<std::size_t>(taps));
  double sum = 0.0;
  for (int i = 0; i < taps; ++i) {
    const double t = i - m;
    const double x = 2.0 * cutoff / fs * t;
    const double sinc = t == 0.0 ? 1.0 : std::sin(std::numbers::pi * x) / (std::numbers::pi * x);
    const double r = t / m;
    const double w = i0(beta * std::sqrt(std::max(0.0, 1.0 - r * r))) / i0(beta);
    h[static_cast<std::size_t>(i)] = 2.0 * cutoff / fs * sinc * w;
    sum += h[static_cast<std::size_t>(i)];
  }
  for (double& v : h) v /= sum;
  return h;
}

// y[k] = sum_j h[j] x[k * step + j], k < count.
void FirDecimate(const std::vector<double>& h, const double* x, std::size_t step, std::size_t count, double* y) {
  const double* hp = h.data();
  const std::size_t taps = h.size();
  const std::size_t quads = taps / 4 * 4;
  for (std::size_t k = 0; k < count; ++k) {
    const double* xk = x + k * step;
    double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
    for (std::size_t j = 0; j < quads; j += 4) {
      a0 += hp[j] * xk[j];
      a1 += hp[j + 1] * xk[j + 1];
      a2 += hp[j + 2] * xk[j + 2];
      a3 += hp[j + 3] * xk[j + 3];
    }
    for (std::size_t j = quads; j < taps; ++j) a0 += hp[j] * xk[j];
    y[k] = (a0 + a1) + (a2 + a3);
  }
}

struct Vec3 {
  double x = 0, y = 0, z = 0;
};
Vec3 operator*(double a, const Vec3& v) { return {a * v.x, a * v.y, a * v.z}; }
Vec3 operator+(const Vec3& a, const Vec3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
double Dot(const Vec3& a, const Vec3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

// Load of one arm over the three cell rows: the flat face meets the curved forearm over the
// half-width a = sqrt(2 R delta) around u0, with the pressure profile (1 - (u - u0)^2 / a^2)^gamma,
// gamma = 0.5 (hard, Hertz-like) flattening as the object's indentation grows (a soft object wraps
// the arm). The object's top edge (sliding) cuts the profile off: the part above it carries nothing.
// Per row: its share of the untruncated contact's load, the load centroid relative to the row
// centre (mm), and the covered fraction of its height; `kept` = the truncated / untruncated load.
struct RowGeometry {
  std::array<double, 3> share{}, centroid{}, area{};
  double kept = 0.0;
};
double ContactHalfWidth(double closure_mm) { return std::sqrt(2.0 * kForearmRadiusMm * std::max(0.0, closure_mm)); }
double ProfileGamma(double indentation_mm) { return 0.5 / (1.0 + indentation_mm / 2.0); }
double ProfileIntegral(double lo, double hi, double u0, double a_mm, double gamma, double* moment_about = nullptr,
                       double centre = 0.0) {
  if (hi <= lo) return 0.0;
  constexpr int kPoints = 2 * kIntegrationPoints;
  const double h = (hi - lo) / kPoints;
  double sum = 0.0, moment = 0.0;
  for (int k = 0; k < kPoints; ++k) {
    const double u = lo + (k + 0.5) * h;
    const double r = (u - u0) / a_mm;
    const double pu = std::pow(std::max(0.0, 1.0 - r * r), gamma);
    sum += pu;
    moment += pu * (u - centre);
  }
  if (moment_about != nullptr) *moment_about = sum > 0.0 ? moment / sum : 0.0;
  return sum * h;
}
// Truncated / untruncated load of one arm (1 when the top edge is above the contact).
double KeptFraction(double closure_mm, double indentation_mm, double u0, double top_edge) {
  const double a_mm = ContactHalfWidth(closure_mm);
  if (a_mm <= 1e-6) return 0.0;
  if (top_edge >= u0 + a_mm) return 1.0;
  if (top_edge <= u0 - a_mm) return 0.0;
  const double gamma = ProfileGamma(indentation_mm);
  return ProfileIntegral(u0 - a_mm, top_edge, u0, a_mm, gamma) / ProfileIntegral(u0 - a_mm, u0 + a_mm, u0, a_mm, gamma);
}
RowGeometry ContactRows(double closure_mm, double indentation_mm, double u0, double top_edge) {
  RowGeometry g;
  const double a_mm = ContactHalfWidth(closure_mm);
  const double lo = u0 - a_mm;
  const double hi = std::min(u0 + a_mm, top_edge);
  if (a_mm <= 1e-6 || hi <= lo) return g;
  const double gamma = ProfileGamma(indentation_mm);
  const double total = ProfileIntegral(lo, u0 + a_mm, u0, a_mm, gamma);
  if (total <= 0.0) return g;
  g.kept = ProfileIntegral(lo, hi, u0, a_mm, gamma) / total;
  for (std::size_t r = 0; r < 3; ++r) {
    const double rlo = std::max(lo, kRowU[r] - kCellHalfHeightMm);
    const double rhi = std::min(hi, kRowU[r] + kCellHalfHeightMm);
    if (rhi <= rlo) continue;
    g.share[r] = ProfileIntegral(rlo, rhi, u0, a_mm, gamma, &g.centroid[r], kRowU[r]) / total;
    g.area[r] = (rhi - rlo) / (2.0 * kCellHalfHeightMm);
  }
  return g;
}

double Quantise(double x, double step) { return std::round(x / step) * step; }

void Validate(const SkinSlideConfig& c) {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("SkinSlideConfig." + field + ": " + why);
  };
  if (!(c.rate_hz >= 50.0 && c.rate_hz <= 5000.0)) fail("rate_hz", "must be in [50, 5000] Hz");
  if (!(c.duration_s > 0.0 && c.duration_s <= 60.0)) fail("duration_s", "must be in (0, 60] s");
  if (std::lround(c.duration_s * c.rate_hz) < 16) fail("duration_s", "must give at least 16 samples");
  if (!(c.noise_scale >= 0.0 && c.noise_scale <= 100.0)) fail("noise_scale", "must be in [0, 100]");
  if (c.internal_oversampling < 4 || c.internal_oversampling > 32 || c.internal_oversampling % 2 != 0)
    fail("internal_oversampling", "must be an even number in 4..32");
  if (c.duration_s * c.rate_hz * c.internal_oversampling > 2.0e5)
    fail("duration_s", "x rate_hz x internal_oversampling must be <= 200000 internal steps");
  if (!(c.open_speed_mm_s > 0.0 && c.open_speed_mm_s <= 20.0)) fail("open_speed_mm_s", "must be in (0, 20] mm/s");
  if (!(c.close_speed_mm_s >= 1.0 && c.close_speed_mm_s <= 200.0)) fail("close_speed_mm_s", "must be in [1, 200] mm/s");
  if (!(c.skin_drag_n_s_m >= 1.0 && c.skin_drag_n_s_m <= 1000.0)) fail("skin_drag_n_s_m", "must be in [1, 1000] N s/m");
  if (!(c.accel_noise_mg >= 0.0 && c.accel_noise_mg <= 1000.0)) fail("accel_noise_mg", "must be in [0, 1000] mg");
  if (!(c.force_noise_n >= 0.0 && c.force_noise_n <= 10.0)) fail("force_noise_n", "must be in [0, 10] N");
}

// Per-arm state of the trial.
struct ArmTrial {
  double roll = 0, pitch = 0;  // pose (rad)
  double wander_amp_roll = 0, wander_amp_pitch = 0, wander_hz = 0, wander_phase = 0;
  double contact_centre_mm = 0;  // of the pressure profile, along the slide
  double face_length_mm = 100;   // contact line length along the forearm
  double face_centre_mm = 0;     // along the forearm
  double stick_tau_s = 0.04;
};

}  // namespace

std::span<const double> SkinRecording::Accel(int cell, int axis) const {
  if (cell < 0 || cell >= kSkinCells || axis < 0 || axis >= kSkinAxes)
    throw std::out_of_range("SkinRecording::Accel: cell " + std::to_string(cell) + " axis " + std::to_string(axis));
  const std::size_t ch = static_cast<std::size_t>(cell * kSkinAxes + axis);
  return std::span<const double>(accel).subspan(ch * samples, samples);
}

std::span<const double> SkinRecording::Force(int cell, int sensor) const {
  if (cell < 0 || cell >= kSkinCells || sensor < 0 || sensor >= kSkinForceSensorsPerCell)
    throw std::out_of_range("SkinRecording::Force: cell " + std::to_string(cell) + " sensor " + std::to_string(sensor));
  const std::size_t ch = static_cast<std::size_t>(cell * kSkinForceSensorsPerCell + sensor);
  return std::span<const double>(force).subspan(ch * samples, samples);
}

SkinSlideSimulator::SkinSlideSimulator(const SkinSlideConfig& config) : config_(config) {
  Validate(config_);
  // Stage 1 (internal rate -> 2 x rate): flat to 0.36 rate, stopped from 1.5 rate (what would fold
  // below 0.5 rate). Stage 2 (2 x rate -> rate): flat to 0.36 rate, stopped from 0.5 rate.
  const double rate = config_.rate_hz;
  stage1_ = DesignLowPass(rate * config_.internal_oversampling, 0.36 * rate, 1.5 * rate);
  stage2_ = DesignLowPass(2.0 * rate, 0.36 * rate, 0.5 * rate);
}

SkinRecording SkinSlideSimulator::Run(int texture, double weight_kg, int trial, SkinBehaviour behaviour) const {
  if (texture < 0 || texture >= static_cast<int>(kTextures.size()))
    throw std::invalid_argument("SkinSlideSimulator::Run: texture " + std::to_string(texture) + " out of range 0.." +
                                std::to_string(kTextures.size() - 1));
  if (!(weight_kg > 0.0 && weight_kg <= 5.0))
    throw std::invalid_argument("SkinSlideSimulator::Run: weight_kg " + std::to_string(weight_kg) +
                                " out of range (0, 5]");
  if (trial < 0) throw std::invalid_argument("SkinSlideSimulator::Run: trial " + std::to_string(trial) + " < 0");
  if (behaviour != SkinBehaviour::kSliding && behaviour != SkinBehaviour::kGrip)
    throw std::invalid_argument("SkinSlideSimulator::Run: behaviour " + std::to_string(static_cast<int>(behaviour)) +
                                " unknown");
  const SkinSlideConfig& cfg = config_;
  const TextureParams& tp = kTextures[static_cast<std::size_t>(texture)];
  const bool sliding_behaviour = behaviour == SkinBehaviour::kSliding;
  const double m = weight_kg;
  const int os = cfg.internal_oversampling;
  const double fs = cfg.rate_hz * os;
  const double dt = 1.0 / fs;
  const std::size_t samples = static_cast<std::size_t>(std::lround(cfg.duration_s * cfg.rate_hz));
  // Output k sits at the centre of stage 2's window over 2k..2k+taps2-1, each of which sits at the
  // centre of stage 1's window over the internal samples: internal index half <-> t = 0.
  const std::size_t step1 = static_cast<std::size_t>(os / 2);
  const std::size_t taps1 = stage1_.size(), taps2 = stage2_.size();
  const std::size_t n_mid = 2 * (samples - 1) + taps2;
  const std::size_t n_int = (n_mid - 1) * step1 + taps1;
  const std::size_t half = (taps2 - 1) / 2 * step1 + (taps1 - 1) / 2;
  auto time_of = [&](std::size_t n) { return (static_cast<double>(n) - static_cast<double>(half)) * dt; };
  const double t_first = time_of(0);

  // ---- Seeds: the robot (per seed), the record (seed, texture, weight, trial, behaviour). -------
  const std::uint64_t base = HashCombine(0x5C1D'E5EEDULL, cfg.seed);
  std::uint64_t run_seed = HashCombine(base, static_cast<std::uint64_t>(texture));
  run_seed = HashCombine(run_seed, std::bit_cast<std::uint64_t>(weight_kg));
  run_seed = HashCombine(run_seed, static_cast<std::uint64_t>(trial));
  run_seed = HashCombine(run_seed, static_cast<std::uint64_t>(behaviour) + 0xB0ULL);
  Rng robot_rng(HashCombine(base, 0x0B0DULL));
  Rng trial_rng(HashCombine(run_seed, 1));
  Rng profile_rng(HashCombine(run_seed, 2));
  Rng event_rng(HashCombine(run_seed, 3));
  Rng noise_rng(HashCombine(run_seed, 4));

  // ---- The robot's skin: fixed for the seed. --------------------------------------------------
  std::array<double, kSkinCells> mount_angle{}, cell_hz{}, cell_coupling{};
  std::array<std::array<double, kSkinAxes>, kSkinCells> accel_gain{}, accel_bias{};
  std::array<std::array<double, kSkinForceSensorsPerCell>, kSkinCells> sensor_gain{};
  std::array<double, kSkinArms> skin_stiffness{};
  for (std::size_t c = 0; c < kSkinCells; ++c) {
    mount_angle[c] = std::numbers::pi / 3.0 * static_cast<double>(robot_rng.Index(6)) + 0.05 * robot_rng.Clipped();
    cell_hz[c] = kCellResonanceHz * robot_rng.Factor(0.08);
    cell_coupling[c] = robot_rng.Factor(0.2);
    for (std::size_t a = 0; a < kSkinAxes; ++a) {
      accel_gain[c][a] = 1.0 + 0.02 * robot_rng.Clipped();
      accel_bias[c][a] = 0.02 * kGravity * robot_rng.Clipped();
    }
    for (double& g : sensor_gain[c]) g = robot_rng.Factor(0.10);
  }
  for (double& k : skin_stiffness) k = kSkinNPerMm * robot_rng.Factor(0.05);

  // ---- Trial: friction, the robot's motion, the object's placement, the texture batch. ----------
  const double mu_s = tp.mu_static * trial_rng.Factor(0.08);
  const double mu_k = mu_s * std::min(0.97, tp.kinetic_ratio * trial_rng.Factor(0.03));
  const double drag = cfg.skin_drag_n_s_m * tp.drag_factor * trial_rng.Factor(0.10);
  const double open_speed = cfg.open_speed_mm_s * trial_rng.Factor(0.15);  // mm/s
  const double close_speed = cfg.close_speed_mm_s * trial_rng.Uniform(0.6, 1.4);
  const double admittance = kAdmittanceNSPerMm * trial_rng.Factor(0.15);
  const double margin = trial_rng.Uniform(1.1, 1.4);
  const double pre_s = sliding_behaviour ? trial_rng.Uniform(0.08, 0.20) : trial_rng.Uniform(0.05, 0.15);
  const double pressure_gain = trial_rng.Factor(0.45);
  const double relief = tp.relief_um * 1e-3 * trial_rng.Factor(0.10);  // mm
  const double lambda_jitter = trial_rng.Factor(0.05);
  const double rough = tp.friction_rough * trial_rng.Factor(0.10);
  const double pitch = tp.bump_pitch_mm * trial_rng.Factor(0.04);
  const double material_hz = tp.material_lp_hz * trial_rng.Factor(0.10);
  const double stick_rate = tp.stick_slip_per_m * trial_rng.Factor(0.20);
  const double layer_mm = tp.layer_mm * trial_rng.Factor(0.08);
  const double layer_force = tp.layer_force_n * trial_rng.Factor(0.08);
  const double core = tp.core_n_per_mm * trial_rng.Factor(0.10);
  const double relax = tp.relax_fraction * trial_rng.Factor(0.15);
  const double relax_tau = tp.relax_tau_s * trial_rng.Factor(0.15);
  const double top_edge_mm = trial_rng.Uniform(60.0, 150.0);  // object's top edge above the patch centre
  std::array<ArmTrial, kSkinArms> arm{};
  for (ArmTrial& a : arm) {
    a.roll = 0.05 * trial_rng.Clipped();
    a.pitch = 0.05 * trial_rng.Clipped();
    a.wander_amp_roll = trial_rng.Uniform(0.002, 0.008);
    a.wander_amp_pitch = trial_rng.Uniform(0.002, 0.008);
    a.wander_hz = trial_rng.Uniform(0.3, 1.5);
    a.wander_phase = trial_rng.Uniform(0.0, 2.0 * std::numbers::pi);
    a.contact_centre_mm = 4.0 * trial_rng.Clipped();
    a.face_length_mm = trial_rng.Uniform(90.0, 160.0);
    a.face_centre_mm = 15.0 * trial_rng.Clipped();
    a.stick_tau_s = trial_rng.Uniform(0.02, 0.06);
  }
  std::array<double, kSkinCells> load_factor{}, vib_factor{}, centroid_x{};
  std::array<bool, kSkinCells> covered{};
  for (std::size_t c = 0; c < kSkinCells; ++c) {
    const ArmTrial& a = arm[c / kSkinCellsPerArm];
    const CellPlace& place = kCellPlaces[c % kSkinCellsPerArm];
    load_factor[c] = trial_rng.Factor(0.25);
    vib_factor[c] = trial_rng.Factor(0.25);
    centroid_x[c] = 2.0 * trial_rng.Clipped();
    const bool lifted = trial_rng.Uniform() < 0.05;  // cell sits slightly recessed this trial
    covered[c] = !lifted && std::abs(place.x - a.face_centre_mm) < 0.5 * a.face_length_mm - 5.0;
  }

  ContactLaw law{};
  {
    const double k_skin = 0.5 * (skin_stiffness[0] + skin_stiffness[1]);
    law.core_compliance = 1.0 / core;
    law.compliance = 1.0 / k_skin + law.core_compliance;
    law.layer_mm = layer_mm;
    law.layer_force = layer_force;
  }

  // ---- Pass 1: the motion. Per internal step: normal force per arm, closure, slide. ------------
  std::vector<double> normal(n_int), normal_full(n_int), closure(n_int), elastic(n_int), slide_mm(n_int, 0.0),
      speed(n_int, 0.0), shear(n_int, 0.0), arm_accel(n_int, 0.0);
  std::vector<char> attached(n_int, 1);
  double onset_s = -1.0;
  double slide_max = 0.0;
  if (sliding_behaviour) {
    const double n_onset = m * kGravity / (2.0 * mu_s);
    const double delta_onset = law.Closure(n_onset / (1.0 - relax));
    const double delta_start = delta_onset + open_speed * (pre_s - t_first);
    double f_el = law.Force(delta_start, n_onset);
    double q = relax * f_el;
    double v = 0.0, s = 0.0;
    bool slipping = false, released = false;
    Biquad shear_mode;  // the object on the skin's shear stiffness
    shear_mode.Design(
        std::min(0.2 * fs, std::sqrt(kArmShearNPerMm * 1000.0 * kSkinArms / m) / (2.0 * std::numbers::pi)),
        1.0 / (2.0 * kObjectShearDamping), fs, false);
    shear_mode.Prime(0.5 * m * kGravity);
    for (std::size_t n = 0; n < n_int; ++n) {
      const double t = time_of(n);
      const double delta = delta_start - open_speed * (t - t_first);
      f_el = law.Force(delta, f_el);
      q += dt * (relax * f_el - q) / relax_tau;
      const double f_full = std::max(0.0, f_el - q);
      // As the object's top edge passes down through the contact, the load it can take shrinks;
      // the object has left when nothing is left in contact (or the arms let go).
      double kept = 0.0;
      if (!released) {
        const double indent = law.ObjectIndentation(f_el);
        kept = 0.5 * (KeptFraction(delta, indent, arm[0].contact_centre_mm, top_edge_mm - s) +
                      KeptFraction(delta, indent, arm[1].contact_centre_mm, top_edge_mm - s));
        if (f_full <= 0.0 || kept <= 0.0) released = true;
      }
      const double f = released ? 0.0 : f_full * kept;
      const double v_prev = v;
      if (!slipping && m * kGravity > 2.0 * mu_s * f) {
        slipping = true;
        if (!released) onset_s = t;
      }
      if (slipping) {
        if (released) {
          v += kGravity * dt;
        } else {
          v = (v + dt * (kGravity - 2.0 * mu_k * f / m)) / (1.0 + dt * drag * kept / m);  // drag ~ contact
          if (v < 0.0) {
            v = 0.0;
            slipping = m * kGravity > 2.0 * mu_s * f;
          }
        }
      }
      if (!released) {
        s += v * dt * 1000.0;
        slide_max = std::max(slide_max, s);
      }
      normal[n] = f;
      normal_full[n] = released ? 0.0 : f_full;
      elastic[n] = f_el;
      closure[n] = released ? 0.0 : delta;
      slide_mm[n] = s;
      speed[n] = released ? 0.0 : v;
      attached[n] = released ? 0 : 1;
      // Friction carries the weight less the object's acceleration (per arm), through the object's
      // ringing on the skin's shear stiffness.
      const double carried = released ? 0.0 : 0.5 * m * (kGravity - (v - v_prev) / dt);
      shear[n] = shear_mode.Step(carried);
    }
  } else {
    const double target = margin * m * kGravity / (2.0 * mu_s);
    const double w = 2.0 * std::numbers::pi * kArmServoHz;
    double cmd = -close_speed * (pre_s - t_first);  // reaches the surface at t = pre_s
    double pos = cmd - 2.0 * kArmServoDamping / w * close_speed;
    double vel = close_speed;
    double f_el = 0.0, q = 0.0, f = 0.0;
    for (std::size_t n = 0; n < n_int; ++n) {
      const double cmd_speed = std::clamp((target - f) / admittance, -close_speed, close_speed);
      cmd += cmd_speed * dt;
      const double acc = w * w * (cmd - pos) - 2.0 * kArmServoDamping * w * vel;  // mm/s^2
      vel += acc * dt;
      pos += vel * dt;
      f_el = law.Force(pos, f_el);
      q += dt * (relax * f_el - q) / relax_tau;
      f = std::max(0.0, f_el - q);
      normal[n] = f;
      normal_full[n] = f;
      elastic[n] = f_el;
      closure[n] = std::max(0.0, pos);
      arm_accel[n] = acc * 1e-3;  // m/s^2, toward the object
      // The object is handed over: friction takes its weight as the grip builds up.
      shear[n] = std::min(0.5 * m * kGravity, mu_s * f);
    }
  }

  // ---- Surface profiles: per arm (two faces) and lane: relief, sliding and lateral roughness. ---
  const double xi_lo = -kRowOffsetMm - kCellHalfHeightMm - 2.0;
  const double xi_hi = kRowOffsetMm + kCellHalfHeightMm + slide_max + 2.0;
  const bool has_bumps = tp.bump_pitch_mm > 0.0;
  const double lambda_relief_short = tp.relief_lambda_short_mm * lambda_jitter;
  const double lambda_relief_long = tp.relief_lambda_long_mm * lambda_jitter;
  const double lambda_rough_short = tp.friction_lambda_short_mm * lambda_jitter;
  const double lambda_rough_long = tp.friction_lambda_long_mm * lambda_jitter;
  double dx = lambda_rough_short / 4.0;
  dx = has_bumps ? std::min(dx, pitch / 100.0) : std::min(dx, lambda_relief_short / 4.0);
  const std::size_t grid = sliding_behaviour ? static_cast<std::size_t>(std::ceil((xi_hi - xi_lo) / dx)) + 2 : 0;
  std::array<std::array<std::vector<double>, 3>, kSkinArms * kLanes> profiles{};
  if (sliding_behaviour) {
    for (auto& lane : profiles) {
      lane[0] = has_bumps ? BumpProfile(profile_rng, grid, dx, pitch, profile_rng.Uniform(0.0, pitch))
                          : BandNoiseProfile(profile_rng, grid, dx, lambda_relief_short, lambda_relief_long);
      lane[1] = BandNoiseProfile(profile_rng, grid, dx, lambda_rough_short, lambda_rough_long);
      lane[2] = BandNoiseProfile(profile_rng, grid, dx, lambda_rough_short, lambda_rough_long);
    }
  }
  // Stick-slip events (glass): per arm, positions along the slide (mm) and relative drops.
  std::array<std::vector<std::pair<double, double>>, kSkinArms> events{};
  if (sliding_behaviour && stick_rate > 0.0) {
    for (auto& ev : events) {
      double pos = event_rng.Exponential(1000.0 / stick_rate);
      while (pos < slide_max) {
        ev.emplace_back(pos, tp.stick_slip_drop * event_rng.Uniform(0.3, 1.0));
        pos += event_rng.Exponential(1000.0 / stick_rate);
      }
    }
  }

  // ---- Cell frames (arm coordinates: x forward along the forearm, y left, z up). ----------------
  struct CellFrame {
    Vec3 axis[kSkinAxes];
    Vec3 normal_dir;  // from the arm toward the object (the face normal)
    std::array<double, kSkinForceSensorsPerCell> sensor_x, sensor_u;  // in the cell plane (mm)
  };
  std::array<CellFrame, kSkinCells> frames{};
  for (std::size_t c = 0; c < kSkinCells; ++c) {
    const double side = c < kSkinCellsPerArm ? 1.0 : -1.0;  // arm 0 on the left (+y), faces -y
    const Vec3 n0{0.0, -side, 0.0}, up{0.0, 0.0, 1.0}, fwd{1.0, 0.0, 0.0};
    const double phi = kCellPlaces[c % kSkinCellsPerArm].u / kForearmRadiusMm;
    const Vec3 z = std::cos(phi) * n0 + std::sin(phi) * up;
    const Vec3 t_up = (-std::sin(phi)) * n0 + std::cos(phi) * up;
    const Vec3 x = std::cos(mount_angle[c]) * fwd + std::sin(mount_angle[c]) * t_up;
    frames[c].axis[0] = x;
    frames[c].axis[1] = Cross(z, x);
    frames[c].axis[2] = z;
    frames[c].normal_dir = n0;
    for (std::size_t k = 0; k < kSkinForceSensorsPerCell; ++k) {
      const double ang =
          mount_angle[c] + std::numbers::pi / 2.0 + 2.0 * std::numbers::pi / 3.0 * static_cast<double>(k);
      frames[c].sensor_x[k] = std::cos(ang);
      frames[c].sensor_u[k] = std::sin(ang);
    }
  }

  // ---- Pass 2: contact geometry, excitation, cell dynamics -> internal channels. ---------------
  const std::size_t accel_channels = kSkinCells * kSkinAxes;
  const std::size_t force_channels = kSkinCells * kSkinForceSensorsPerCell;
  std::vector<double> accel_int(accel_channels * n_int, 0.0), force_int(force_channels * n_int, 0.0);
  // (Plain arrays in the per-sample state: this loop dominates the run time of unoptimised builds.)
  struct CellState {
    double mat[3][2] = {};  // material low-pass states per axis
    Biquad mount[3];
    double y1[3] = {}, y2[3] = {};  // mount output history (mm)
    double lag[kSkinForceSensorsPerCell] = {};
    bool primed = false;
  };
  std::array<CellState, kSkinCells> state{};
  for (std::size_t c = 0; c < kSkinCells; ++c)
    for (Biquad& b : state[c].mount) b.Design(cell_hz[c], 1.0 / (2.0 * kCellDamping), fs, false);
  const double mat_alpha = material_hz > 0.0 ? 1.0 - std::exp(-2.0 * std::numbers::pi * material_hz * dt) : 1.0;
  const double lag_alpha = 1.0 - std::exp(-dt / kForceLagS);
  std::array<double, kSkinArms> stick_state{};
  std::array<std::size_t, kSkinArms> next_event{};
  std::array<bool, kSkinCells> touched{};
  const double stick_span = mu_s - mu_k;
  const double accel_scale = fs * fs * 1e-3;  // second difference of mm -> m/s^2
  std::array<double, kSkinArms> stick_decay{};
  for (std::size_t ai = 0; ai < kSkinArms; ++ai) stick_decay[ai] = std::exp(-dt / arm[ai].stick_tau_s);

  // Contact geometry on a coarse grid (every step1 internal steps), linearly interpolated.
  const std::size_t n_coarse = (n_int - 1) / step1 + 2;
  std::array<std::vector<RowGeometry>, kSkinArms> geometry{};
  for (std::size_t ai = 0; ai < kSkinArms; ++ai) {
    geometry[ai].resize(n_coarse);
    for (std::size_t j = 0; j < n_coarse; ++j) {
      const std::size_t n = std::min(j * step1, n_int - 1);
      const double top = sliding_behaviour ? top_edge_mm - slide_mm[n] : std::numeric_limits<double>::infinity();
      geometry[ai][j] = ContactRows(closure[n], law.ObjectIndentation(elastic[n]), arm[ai].contact_centre_mm, top);
    }
  }

  for (std::size_t n = 0; n < n_int; ++n) {
    const double f = normal_full[n];  // the shares below are of the untruncated contact's load
    const double s = slide_mm[n];
    const std::size_t j = n / step1;
    const double frac = static_cast<double>(n % step1) / static_cast<double>(step1);
    for (std::size_t ai = 0; ai < kSkinArms; ++ai) {
      const RowGeometry& g0 = geometry[ai][j];
      const RowGeometry& g1 = geometry[ai][j + 1];
      double row_share[3], row_centroid[3], row_area[3];
      for (std::size_t r = 0; r < 3; ++r) {
        row_share[r] = g0.share[r] + frac * (g1.share[r] - g0.share[r]);
        row_centroid[r] = g0.centroid[r] + frac * (g1.centroid[r] - g0.centroid[r]);
        row_area[r] = g0.area[r] + frac * (g1.area[r] - g0.area[r]);
      }
      // Stick-slip: a sudden partial release of the arm's shear, rebuilt over stick_tau.
      double& ss = stick_state[ai];
      ss *= stick_decay[ai];
      while (next_event[ai] < events[ai].size() && events[ai][next_event[ai]].first <= s) {
        ss -= events[ai][next_event[ai]].second;
        ++next_event[ai];
      }
      const double along = kCellWidthMm / arm[ai].face_length_mm;
      for (std::size_t ci = 0; ci < kSkinCellsPerArm; ++ci) {
        const std::size_t c = ai * kSkinCellsPerArm + ci;
        const CellPlace& place = kCellPlaces[ci];
        const std::size_t r = static_cast<std::size_t>(RowOf(place.u));
        const double load = covered[c] ? f * row_share[r] * along * load_factor[c] : 0.0;  // N
        if (load <= 0.0 && !touched[c]) continue;  // not touched yet: at rest, channels stay 0
        touched[c] = true;
        const double area = load > 0.0 ? row_area[r] : 0.0;
        CellState& st = state[c];
        // Excitation in the contact frame (mm): normal (+ into the arm), slide, lateral.
        double d[3] = {0.0, 0.0, 0.0};
        double relief_now = 0.0;
        if (load > 0.0 && sliding_behaviour) {
          const auto& lane = profiles[ai * kLanes + static_cast<std::size_t>(place.lane)];
          const double pos = (place.u + s - xi_lo) / dx;
          const double gain = pressure_gain * cell_coupling[c] * vib_factor[c];
          relief_now = gain * area * relief * Interp(lane[0], pos);
          const double fr_s = gain * mu_k * load * rough * Interp(lane[1], pos) + gain * stick_span * load * ss;  // N
          const double fr_l = gain * tp.lateral_ratio * mu_k * load * rough * Interp(lane[2], pos);
          d[0] = relief_now + kFrictionToNormal * fr_s / kCellShearNPerMm;
          d[1] = fr_s / kCellShearNPerMm;
          d[2] = fr_l / kCellShearNPerMm;
        }
        if (material_hz > 0.0) {
          for (std::size_t k = 0; k < 3; ++k) {
            st.mat[k][0] += mat_alpha * (d[k] - st.mat[k][0]);
            st.mat[k][1] += mat_alpha * (st.mat[k][0] - st.mat[k][1]);
            d[k] = st.mat[k][1];
          }
        }
        // The mean shear (the object's weight carried by friction) loads the cell tangentially.
        if (normal[n] > 1e-9) d[1] += shear[n] * (load / normal[n]) / kCellShearNPerMm;
        if (!st.primed) {  // start at rest under the initial load
          for (std::size_t k = 0; k < 3; ++k) {
            st.mount[k].Prime(d[k]);
            st.y1[k] = st.y2[k] = d[k];
            if (material_hz > 0.0) st.mat[k][0] = st.mat[k][1] = d[k];
          }
          st.primed = true;
        }
        double acc[3];
        for (std::size_t k = 0; k < 3; ++k) {
          const double y = st.mount[k].Step(d[k]);
          acc[k] = (y - 2.0 * st.y1[k] + st.y2[k]) * accel_scale;  // m/s^2
          st.y2[k] = st.y1[k];
          st.y1[k] = y;
        }
        // Contact frame -> arm frame: normal displacement is away from the object (-normal_dir),
        // sliding is downward (-z), lateral is along the forearm (+x).
        const CellFrame& fr = frames[c];
        const double vx = -acc[0] * fr.normal_dir.x + acc[2];
        const double vy = -acc[0] * fr.normal_dir.y;
        const double vz = -acc[0] * fr.normal_dir.z - acc[1];
        for (std::size_t k = 0; k < kSkinAxes; ++k)
          accel_int[(c * kSkinAxes + k) * n_int + n] = vx * fr.axis[k].x + vy * fr.axis[k].y + vz * fr.axis[k].z;
        // Normal load (plus the relief's push) over the 3 supports by the load centroid.
        const double cell_force = load > 0.0 ? std::max(0.0, load + kCellNormalNPerMm * relief_now) : 0.0;
        double wts[kSkinForceSensorsPerCell];
        double wsum = 0.0;
        for (std::size_t k = 0; k < kSkinForceSensorsPerCell; ++k) {
          const double proj = (centroid_x[c] * fr.sensor_x[k] + row_centroid[r] * fr.sensor_u[k]) / kSensorRadiusMm;
          wts[k] = std::max(0.0, 1.0 / 3.0 + 2.0 / 3.0 * proj);
          wsum += wts[k];
        }
        for (std::size_t k = 0; k < kSkinForceSensorsPerCell; ++k) {
          const double target = wsum > 0.0 ? cell_force * wts[k] / wsum : 0.0;
          st.lag[k] += lag_alpha * (target - st.lag[k]);
          force_int[(c * kSkinForceSensorsPerCell + k) * n_int + n] = st.lag[k];
        }
      }
    }
  }

  // ---- Sensors: FIR low-pass + decimation, gravity, gain, bias, noise, quantisation. ------------
  SkinRecording rec;
  rec.texture = texture;
  rec.weight_kg = weight_kg;
  rec.trial = trial;
  rec.behaviour = behaviour;
  rec.rate_hz = cfg.rate_hz;
  rec.samples = samples;
  rec.in_contact = touched;
  rec.accel.assign(accel_channels * samples, 0.0);
  rec.force.assign(force_channels * samples, 0.0);
  std::vector<double> mid(n_mid);
  // White noise added at the intermediate rate passes stage 2 like the sensor's own noise passes
  // its digital filter; scaled to the requested RMS at the output.
  double h2_energy = 0.0;
  for (double v : stage2_) h2_energy += v * v;
  const double noise_gain = 1.0 / std::sqrt(h2_energy);
  auto decimate = [&](const double* x, double sigma, double* out) {
    if (std::all_of(x, x + n_int, [](double v) { return v == 0.0; }))
      std::fill(mid.begin(), mid.end(), 0.0);  // an idle channel (no contact, arm at rest)
    else
      FirDecimate(stage1_, x, step1, n_mid, mid.data());
    if (sigma > 0.0)
      for (double& v : mid) v += sigma * noise_gain * noise_rng.Gaussian();
    FirDecimate(stage2_, mid.data(), 2, samples, out);
  };
  // The arm's rigid motion toward the object (grip closing), common to the arm's cells: decimated
  // once, projected on each cell's axes below (the filters are linear).
  std::vector<double> arm_out(samples, 0.0);
  FirDecimate(stage1_, arm_accel.data(), step1, n_mid, mid.data());
  FirDecimate(stage2_, mid.data(), 2, samples, arm_out.data());
  const double accel_sigma = cfg.accel_noise_mg * 1e-3 * kGravity * cfg.noise_scale;
  const double force_sigma = cfg.force_noise_n * cfg.noise_scale;
  const double range = kAccelRangeG * kGravity;
  for (std::size_t c = 0; c < kSkinCells; ++c) {
    const ArmTrial& a = arm[c / kSkinCellsPerArm];
    for (std::size_t k = 0; k < kSkinAxes; ++k) {
      double* out = rec.accel.data() + (c * kSkinAxes + k) * samples;
      decimate(accel_int.data() + (c * kSkinAxes + k) * n_int, accel_sigma, out);
      for (std::size_t i = 0; i < samples; ++i) {
        const double t = static_cast<double>(i) / cfg.rate_hz;
        const double wave = std::sin(2.0 * std::numbers::pi * a.wander_hz * t + a.wander_phase);
        const double roll = a.roll + a.wander_amp_roll * wave;
        const double pch = a.pitch + a.wander_amp_pitch * std::cos(2.0 * std::numbers::pi * 0.7 * a.wander_hz * t);
        const Vec3 g_arm{-std::sin(pch) * kGravity, std::sin(roll) * std::cos(pch) * kGravity,
                         std::cos(roll) * std::cos(pch) * kGravity};
        const double rigid = arm_out[i] * Dot(frames[c].normal_dir, frames[c].axis[k]);
        const double v = accel_gain[c][k] * (out[i] + rigid + Dot(g_arm, frames[c].axis[k])) + accel_bias[c][k];
        out[i] = std::clamp(Quantise(v, kAccelLsb), -range, range - kAccelLsb);
      }
    }
    for (std::size_t k = 0; k < kSkinForceSensorsPerCell; ++k) {
      double* out = rec.force.data() + (c * kSkinForceSensorsPerCell + k) * samples;
      decimate(force_int.data() + (c * kSkinForceSensorsPerCell + k) * n_int, force_sigma / sensor_gain[c][k], out);
      for (std::size_t i = 0; i < samples; ++i) out[i] = std::clamp(sensor_gain[c][k] * out[i], 0.0, kForceRangeN);
    }
  }

  // ---- Ground truth. ----------------------------------------------------------------------------
  rec.slip_onset_s = -1.0;
  if (sliding_behaviour && onset_s >= 0.0 && onset_s < cfg.duration_s) {
    rec.slip_onset_s = std::max(0.0, onset_s);
    double sum = 0.0;
    std::size_t count = 0;
    for (std::size_t n = half; n < half + (samples - 1) * static_cast<std::size_t>(os) + 1; ++n) {
      if (time_of(n) >= onset_s && attached[n]) {
        sum += speed[n];
        ++count;
      }
    }
    rec.sliding_speed_m_s = count > 0 ? sum / static_cast<double>(count) : 0.0;
  }
  return rec;
}

}  // namespace underfoot::sim
