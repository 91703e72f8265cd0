// Omni-wheel simulator: a holonomic robot on three omni-wheels at 120 degrees rolling over a floor.
//
// Per run (see docs/sim_omni_wheel.md):
//   1. commands: a set velocity (vx, vy, omega) in the robot frame every sample (30 Hz), turned
//      into wheel speed set-points by the inverse kinematics w_set = (G / r) K q_set;
//   2. drive: per motor a proportional speed loop u = k_p (V_batt / V_nom) (w_set - w), clipped to
//      the battery, into L dI/dt = u - R I - C_e w;
//   3. mechanics: the three motors and the body are one system (no-slip kinematics q = (r/G) K^-1 w):
//      (J + J_body) dw/dt = k_t I - b w - M_coulomb - M_surface, J_body = (r/G)^2 K^-T M_b K^-1;
//   4. surface: at each wheel's contact point a rolling resistance along the wheel's rolling
//      direction, a (larger) roller resistance across it, a viscous pile drag, all scaled by the
//      wheel's normal load, a direction anisotropy (weave) and a travelled-distance texture noise;
//      the resistive wrench reaches the motors as M_surface = -(r/G) K^-T W_res; a small
//      longitudinal slip (tractive force / slip stiffness) slows the body;
//   5. sensors at 30 Hz: current with noise and ADC steps, encoder speed from count differences.
// Integrated with RK4 at substeps_per_sample x sample_rate_hz.
#include "underfoot/sim/omni_wheel_sim.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "underfoot/core/random.hpp"

namespace underfoot::sim {
namespace {

// ---- Per-surface parameters: the ONE table to tune. ----------------------------------------------
struct SurfaceParams {
  // Rolling-resistance coefficient of the wheel along its rolling direction (force / normal load).
  double rolling;
  // Coefficient across it: the free rollers rolling (small diameter, so larger) and scrubbing.
  double roller;
  // Viscous pile drag per unit normal load (1 / (m/s)): F = -c N v at the contact point.
  double pile_damping;
  // Direction anisotropy (weave, pile lean, plank grain): every coefficient x
  // (1 + a cos 2 (phi - weave)), phi the world direction of the contact velocity.
  double anisotropy;
  double weave_deg;
  // Longitudinal slip stiffness per unit load (1 / (m/s)): slip speed = tractive force / (C_s N).
  double slip_stiffness;
  // Texture: relative sd of the instantaneous resistance, correlation length along the path.
  double roughness;
  double roughness_length_m;
  // Per-session (trial) log-normal variation of the coefficients: patch, wear, dust.
  double patch_sd;
};

// Index order = kOmniWheelSurfaces. The two linoleums differ by ~6 % in resistance (less than the
// patch variation); grass is the unknown one.
constexpr std::array<SurfaceParams, 5> kSurfaces = {{
    // roll   roller pile  aniso weave slip  rough  len    patch
    {0.0160, 0.034, 0.00, 0.00, 0.0, 60.0, 0.05, 0.010, 0.06},   // gray_linoleum
    {0.0168, 0.036, 0.00, 0.02, 20.0, 60.0, 0.05, 0.010, 0.06},  // green_linoleum
    {0.0350, 0.075, 0.06, 0.10, 30.0, 40.0, 0.10, 0.005, 0.07},  // needle_felt_carpet
    {0.0100, 0.022, 0.00, 0.05, 0.0, 80.0, 0.04, 0.020, 0.06},   // laminate
    {0.0450, 0.100, 0.12, 0.12, 70.0, 25.0, 0.15, 0.008, 0.08},  // artificial_grass (unknown)
}};

// ---- Robot, drive and session constants (shared by every surface). ------------------------------
constexpr double kGravity = 9.81;
constexpr double kWheelAngle0Deg = 90.0;     // wheel i at 90 + 120 i deg
constexpr double kContactSmoothing = 0.005;  // m/s: dry friction smoothed by tanh(v / this)
constexpr double kCoulombSmoothing = 0.5;    // rad/s, drivetrain dry friction
constexpr double kTempCoefR = 0.0039;        // copper, per deg C
constexpr double kTempCoefB = -0.010;        // gearbox grease thins, per deg C
constexpr double kTempCoefCoulomb = -0.005;
constexpr double kReferenceTempC = 20.0;
// Per seed (the robot): motor-to-motor tolerances.
constexpr double kMotorConstantSd = 0.02;  // k_t = C_e together
constexpr double kResistanceSd = 0.02;
constexpr double kViscousSd = 0.08;
constexpr double kCoulombSd = 0.15;
// Per session: room temperature, battery, placement, the weave re-laid, patch factors.
constexpr double kTempLoC = 18.0;
constexpr double kTempHiC = 28.0;
constexpr double kBatteryLoFraction = 0.95;
constexpr double kBatteryHiFraction = 1.05;
constexpr double kHeadingSdRad = 0.025;  // ~1.4 deg
constexpr double kWeaveSdDeg = 5.0;
constexpr double kCoefficientSd = 0.03;  // independent part per coefficient, on top of the patch factor

// ---- Deterministic random numbers: core SplitMix64 + our own Box-Muller. ------------------------
std::uint64_t Mix(std::uint64_t x) {
  core::SplitMix64 g(x);
  return g.Next();
}
std::uint64_t HashCombine(std::uint64_t h, std::uint64_t v) { return Mix(h ^ Mix(v + 0x632BE59BD9B4E019ULL)); }
std::uint64_t HashDouble(std::uint64_t h, double v) { return HashCombine(h, std::bit_cast<std::uint64_t>(v)); }

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}
  double Uniform() { return gen_.Uniform(); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * gen_.Uniform(); }
  double Gaussian() { return normal_.Next(gen_); }
  double Clipped() { return std::clamp(Gaussian(), -3.0, 3.0); }
  double Factor(double sigma) { return std::exp(sigma * Clipped()); }

 private:
  core::SplitMix64 gen_;
  core::BoxMuller normal_;
};

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;

Vec3 Mul(const Mat3& m, const Vec3& v) {
  Vec3 out{};
  for (std::size_t i = 0; i < 3; ++i) out[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
  return out;
}
Mat3 Mul(const Mat3& a, const Mat3& b) {
  Mat3 out{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
  return out;
}
Mat3 Transpose(const Mat3& m) {
  Mat3 out{};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j) out[i][j] = m[j][i];
  return out;
}
Mat3 Inverse(const Mat3& m) {
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  const double inv = 1.0 / det;
  Mat3 out{};
  out[0][0] = c00 * inv;
  out[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * inv;
  out[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * inv;
  out[1][0] = c01 * inv;
  out[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * inv;
  out[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * inv;
  out[2][0] = c02 * inv;
  out[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * inv;
  out[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * inv;
  return out;
}

double Quantise(double x, double step) { return step > 0.0 ? std::round(x / step) * step : x; }

double Deg(double rad) { return rad * 180.0 / std::numbers::pi; }
double Rad(double deg) { return deg * std::numbers::pi / 180.0; }
double WrapDeg(double deg) {
  double d = std::fmod(deg, 360.0);
  if (d < 0.0) d += 360.0;
  return d >= 360.0 ? 0.0 : d;
}

void Validate(const OmniWheelSimConfig& c) {
  auto fail = [](const std::string& field, const std::string& why) {
    throw std::invalid_argument("OmniWheelSimConfig." + field + ": " + why);
  };
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (!in(c.sample_rate_hz, 1.0, 1000.0)) fail("sample_rate_hz", "must be in [1, 1000] Hz");
  if (c.substeps_per_sample < 1 || c.substeps_per_sample > 10000) fail("substeps_per_sample", "must be in 1..10000");
  // RK4 must resolve the electrical pole -R/L: step below 2.5 L / R.
  if (c.inductance_h > 0.0 && c.resistance_ohm > 0.0 &&
      1.0 / (c.sample_rate_hz * c.substeps_per_sample) > 2.5 * c.inductance_h / c.resistance_ohm)
    fail("substeps_per_sample", "integration step exceeds 2.5 L / R (raise substeps_per_sample)");
  if (!in(c.wheel_radius_m, 0.005, 0.5)) fail("wheel_radius_m", "must be in [0.005, 0.5] m");
  if (!in(c.wheel_distance_m, 0.02, 2.0)) fail("wheel_distance_m", "must be in [0.02, 2] m");
  if (!in(c.gear_ratio, 1.0, 1000.0)) fail("gear_ratio", "must be in [1, 1000]");
  if (!in(c.robot_mass_kg, 0.05, 500.0)) fail("robot_mass_kg", "must be in [0.05, 500] kg");
  if (!in(c.robot_yaw_inertia_kg_m2, 1e-6, 100.0)) fail("robot_yaw_inertia_kg_m2", "must be in [1e-6, 100] kg m^2");
  if (!in(c.com_offset_m, 0.0, 0.4 * c.wheel_distance_m)) fail("com_offset_m", "must be in [0, 0.4 wheel_distance_m]");
  if (!in(c.rotor_inertia_kg_m2, 1e-9, 1.0)) fail("rotor_inertia_kg_m2", "must be in [1e-9, 1] kg m^2");
  if (!in(c.viscous_friction_nm_s, 0.0, 1.0)) fail("viscous_friction_nm_s", "must be in [0, 1] N m s");
  if (!in(c.inductance_h, 1e-6, 1.0)) fail("inductance_h", "must be in [1e-6, 1] H");
  if (!in(c.resistance_ohm, 0.01, 1000.0)) fail("resistance_ohm", "must be in [0.01, 1000] Ohm");
  if (!in(c.back_emf_v_s, 1e-4, 10.0)) fail("back_emf_v_s", "must be in [1e-4, 10] V s");
  if (!in(c.torque_constant_nm_a, 1e-4, 10.0)) fail("torque_constant_nm_a", "must be in [1e-4, 10] N m / A");
  if (!in(c.speed_gain_v_s, 1e-3, 1000.0)) fail("speed_gain_v_s", "must be in [1e-3, 1000] V s");
  if (!in(c.battery_nominal_v, 1.0, 100.0)) fail("battery_nominal_v", "must be in [1, 100] V");
  if (!in(c.coulomb_friction_nm, 0.0, 1.0)) fail("coulomb_friction_nm", "must be in [0, 1] N m");
  if (!in(c.current_noise_sd_a, 0.0, 10.0)) fail("current_noise_sd_a", "must be in [0, 10] A");
  if (!in(c.current_resolution_a, 0.0, 1.0)) fail("current_resolution_a", "must be in [0, 1] A (0 = none)");
  if (c.encoder_counts_per_rev < 0 || c.encoder_counts_per_rev > 100000000)
    fail("encoder_counts_per_rev", "must be in 0..1e8 (0 = ideal speed)");
  if (!in(c.speed_noise_sd_rad_s, 0.0, 100.0)) fail("speed_noise_sd_rad_s", "must be in [0, 100] rad/s");
}

void CheckSurface(const char* where, const char* name, int surface) {
  if (surface < 0 || surface >= static_cast<int>(kSurfaces.size()))
    throw std::invalid_argument(std::string(where) + ": " + name + " " + std::to_string(surface) + " out of range 0.." +
                                std::to_string(kSurfaces.size() - 1));
}
void CheckCommon(const char* where, double speed_m_s, int trial) {
  if (!(std::isfinite(speed_m_s) && speed_m_s > 0.0 && speed_m_s <= 1.0))
    throw std::invalid_argument(std::string(where) + ": speed_m_s " + std::to_string(speed_m_s) +
                                " outside (0, 1] m/s");
  if (trial < 0) throw std::invalid_argument(std::string(where) + ": trial " + std::to_string(trial) + " < 0");
}

// The robot of a seed: geometry, kinematics, inertia and its motors' tolerances.
struct Robot {
  std::array<Vec3, kOmniWheels> pos{};      // contact point (x, y) in the robot frame (z unused)
  std::array<Vec3, kOmniWheels> drive{};    // rolling direction d_i (unit)
  std::array<Vec3, kOmniWheels> lateral{};  // roller direction n_i (radial, unit)
  Mat3 k{};                                 // rim speeds = K q, rows (d_x, d_y, wheel distance)
  Mat3 k_inv{};                             // q = K^-1 rim speeds
  Mat3 k_inv_t{};                           // K^-T: body wrench -> rim forces
  Mat3 j_inv{};                             // (J I + J_body)^-1
  Vec3 normal{};                            // wheel loads (N)
  Vec3 kt{}, ce{}, r{}, b{}, coulomb{};
  double rim_per_motor = 0.0;  // r / G: motor rad/s -> rim m/s
};

Robot MakeRobot(const OmniWheelSimConfig& c) {
  Robot robot;
  const std::uint64_t base = HashCombine(0x0A1111EE1ULL, c.seed);
  Rng rng(HashCombine(base, 0xB0D7ULL));
  const double rb = c.wheel_distance_m;
  for (std::size_t i = 0; i < kOmniWheels; ++i) {
    const double th = Rad(kWheelAngle0Deg + 120.0 * static_cast<double>(i));
    robot.pos[i] = {rb * std::cos(th), rb * std::sin(th), 0.0};
    robot.drive[i] = {-std::sin(th), std::cos(th), 0.0};
    robot.lateral[i] = {std::cos(th), std::sin(th), 0.0};
    robot.k[i] = {robot.drive[i][0], robot.drive[i][1], rb};
  }
  robot.k_inv = Inverse(robot.k);
  robot.k_inv_t = Transpose(robot.k_inv);
  robot.rim_per_motor = c.wheel_radius_m / c.gear_ratio;
  const Mat3 body{{{c.robot_mass_kg, 0.0, 0.0}, {0.0, c.robot_mass_kg, 0.0}, {0.0, 0.0, c.robot_yaw_inertia_kg_m2}}};
  Mat3 j = Mul(Mul(robot.k_inv_t, body), robot.k_inv);
  const double s2 = robot.rim_per_motor * robot.rim_per_motor;
  for (std::size_t i = 0; i < 3; ++i) {
    for (std::size_t jj = 0; jj < 3; ++jj) j[i][jj] *= s2;
    j[i][i] += c.rotor_inertia_kg_m2;
  }
  robot.j_inv = Inverse(j);
  // Wheel loads with the centre of mass offset e: N_i = m g / 3 (1 + 2 e . u_i / rb) (moment balance
  // of three supports at 120 deg).
  const double e_dir = rng.Uniform(0.0, 2.0 * std::numbers::pi);
  const double ex = c.com_offset_m * std::cos(e_dir), ey = c.com_offset_m * std::sin(e_dir);
  for (std::size_t i = 0; i < kOmniWheels; ++i) {
    const double dot = (ex * robot.lateral[i][0] + ey * robot.lateral[i][1]) / rb;
    robot.normal[i] = c.robot_mass_kg * kGravity / 3.0 * (1.0 + 2.0 * dot);
    const double motor_constant = rng.Factor(kMotorConstantSd);
    robot.kt[i] = c.torque_constant_nm_a * motor_constant;
    robot.ce[i] = c.back_emf_v_s * motor_constant;
    robot.r[i] = c.resistance_ohm * rng.Factor(kResistanceSd);
    robot.b[i] = c.viscous_friction_nm_s * rng.Factor(kViscousSd);
    robot.coulomb[i] = c.coulomb_friction_nm * rng.Factor(kCoulombSd);
  }
  return robot;
}

// One surface as laid in a session: coefficients with the patch factors, weave direction.
struct LaidSurface {
  double rolling, roller, pile, anisotropy, weave_x, weave_y, slip, roughness, length;
};

LaidSurface Lay(std::uint64_t base, int surface, int trial) {
  const SurfaceParams& p = kSurfaces[static_cast<std::size_t>(surface)];
  Rng rng(HashCombine(HashCombine(HashCombine(base, 0x5A7C4ULL), static_cast<std::uint64_t>(surface)),
                      static_cast<std::uint64_t>(trial)));
  const double patch = rng.Factor(p.patch_sd);
  LaidSurface s{};
  s.rolling = p.rolling * patch * rng.Factor(kCoefficientSd);
  s.roller = p.roller * patch * rng.Factor(kCoefficientSd);
  s.pile = p.pile_damping * patch * rng.Factor(kCoefficientSd);
  s.anisotropy = p.anisotropy;
  const double weave = Rad(p.weave_deg + kWeaveSdDeg * rng.Clipped());
  s.weave_x = std::cos(weave);
  s.weave_y = std::sin(weave);
  s.slip = p.slip_stiffness * rng.Factor(0.1);
  s.roughness = p.roughness;
  s.length = p.roughness_length_m;
  return s;
}

// The robot in a session: temperature, battery, placement heading.
struct Session {
  double temperature_c;
  double battery_v;
  double heading_rad;
};

Session MakeSession(const OmniWheelSimConfig& c, std::uint64_t base, std::uint64_t key, int trial) {
  Rng rng(HashCombine(HashCombine(HashCombine(base, 0x5E5510ULL), key), static_cast<std::uint64_t>(trial)));
  Session s{};
  s.temperature_c = rng.Uniform(kTempLoC, kTempHiC);
  s.battery_v = c.battery_nominal_v * rng.Uniform(kBatteryLoFraction, kBatteryHiFraction);
  s.heading_rad = kHeadingSdRad * rng.Clipped();
  return s;
}

struct Command {
  Vec3 q;  // vx, vy, omega (robot frame)
  double direction_deg;
};

// The generic run: commands from `command(n)` at each sample, the robot starting at rest at
// (x0, y0) with the session heading; surface_a on x < 0, surface_b on x >= 0.
template <typename CommandFn>
OmniWheelRun Simulate(const OmniWheelSimConfig& cfg, OmniWheelExperiment experiment, int surface_a, int surface_b,
                      int trial, std::size_t samples, double x0, double y0, std::uint64_t experiment_key,
                      CommandFn command) {
  const Robot robot = MakeRobot(cfg);
  const std::uint64_t base = HashCombine(0x0A1111EE1ULL, cfg.seed);
  const std::array<LaidSurface, 2> laid{Lay(base, surface_a, trial), Lay(base, surface_b, trial)};
  const std::uint64_t session_key = static_cast<std::uint64_t>(experiment) * 4096U +
                                    static_cast<std::uint64_t>(surface_a) * 64U + static_cast<std::uint64_t>(surface_b);
  const Session session = MakeSession(cfg, base, session_key, trial);
  // Texture (physics, depends on the surface) and sensor noise (the same stream on every surface).
  const std::uint64_t run_key = HashCombine(HashCombine(base, experiment_key), static_cast<std::uint64_t>(trial));
  Rng texture_rng(HashCombine(HashCombine(run_key, 0x7E47ULL), session_key));
  Rng noise_rng(HashCombine(run_key, 0x5E75ULL));

  const double dt_sample = 1.0 / cfg.sample_rate_hz;
  const double h = dt_sample / cfg.substeps_per_sample;
  const double dtemp = session.temperature_c - kReferenceTempC;
  Vec3 res{}, visc{}, coul{};
  for (std::size_t i = 0; i < 3; ++i) {
    res[i] = robot.r[i] * (1.0 + kTempCoefR * dtemp);
    visc[i] = robot.b[i] * std::max(0.2, 1.0 + kTempCoefB * dtemp);
    coul[i] = robot.coulomb[i] * std::max(0.2, 1.0 + kTempCoefCoulomb * dtemp);
  }
  const double vbatt = session.battery_v;
  const double kp = cfg.speed_gain_v_s * vbatt / cfg.battery_nominal_v;
  const double inv_l = 1.0 / cfg.inductance_h;
  const double rpm = robot.rim_per_motor;
  const double motor_per_rim = 1.0 / rpm;
  const double counts_per_rad = cfg.encoder_counts_per_rev * cfg.gear_ratio / (2.0 * std::numbers::pi);

  // State.
  Vec3 current{}, speed{}, angle{};
  Vec3 w_set{};
  Vec3 slip{};                           // motor rad/s lost to longitudinal slip (from the last sub-step)
  Vec3 texture{};                        // relative resistance change per wheel
  std::array<int, kOmniWheels> under{};  // 0 = surface a, 1 = surface b
  double x = x0, y = y0, psi = session.heading_rad;
  double cpsi = std::cos(psi), spsi = std::sin(psi);

  auto locate = [&] {
    for (std::size_t i = 0; i < kOmniWheels; ++i) {
      const double wx = x + cpsi * robot.pos[i][0] - spsi * robot.pos[i][1];
      under[i] = wx < 0.0 ? 0 : 1;
    }
  };

  // Surface load on each motor (N m) for motor speeds w; also the rim tractive forces.
  auto surface_load = [&](const Vec3& w, Vec3& load, Vec3* rim_force) {
    Vec3 rim{};
    for (std::size_t i = 0; i < 3; ++i) rim[i] = (w[i] - slip[i]) * rpm;
    const Vec3 q = Mul(robot.k_inv, rim);
    Vec3 wrench{};
    for (std::size_t i = 0; i < kOmniWheels; ++i) {
      const LaidSurface& s = laid[static_cast<std::size_t>(under[i])];
      const double cx = q[0] - q[2] * robot.pos[i][1];
      const double cy = q[1] + q[2] * robot.pos[i][0];
      const double vd = cx * robot.drive[i][0] + cy * robot.drive[i][1];
      const double vl = cx * robot.lateral[i][0] + cy * robot.lateral[i][1];
      // cos 2 (phi - weave) with the weave in the robot frame; fades to 0 as the contact stops.
      const double wx = cpsi * s.weave_x + spsi * s.weave_y;
      const double wy = -spsi * s.weave_x + cpsi * s.weave_y;
      const double along = cx * wx + cy * wy, across = cx * wy - cy * wx;
      const double cos2 =
          (along * along - across * across) / (cx * cx + cy * cy + kContactSmoothing * kContactSmoothing);
      const double scale = robot.normal[i] * (1.0 + s.anisotropy * cos2) * (1.0 + texture[i]);
      const double fd = -scale * (s.rolling * std::tanh(vd / kContactSmoothing) + s.pile * vd);
      const double fl = -scale * (s.roller * std::tanh(vl / kContactSmoothing) + s.pile * vl);
      const double fx = fd * robot.drive[i][0] + fl * robot.lateral[i][0];
      const double fy = fd * robot.drive[i][1] + fl * robot.lateral[i][1];
      wrench[0] += fx;
      wrench[1] += fy;
      wrench[2] += robot.pos[i][0] * fy - robot.pos[i][1] * fx;
    }
    const Vec3 f = Mul(robot.k_inv_t, wrench);  // rim forces balancing the resistance: -f
    for (std::size_t i = 0; i < 3; ++i) load[i] = -f[i] * rpm;
    if (rim_force != nullptr)
      for (std::size_t i = 0; i < 3; ++i) (*rim_force)[i] = -f[i];
  };

  struct Deriv {
    Vec3 di, dw;
  };
  auto deriv = [&](const Vec3& cur, const Vec3& w) {
    Deriv d{};
    Vec3 load{};
    surface_load(w, load, nullptr);
    Vec3 torque{};
    for (std::size_t i = 0; i < 3; ++i) {
      const double u = std::clamp(kp * (w_set[i] - w[i]), -vbatt, vbatt);
      d.di[i] = (u - res[i] * cur[i] - robot.ce[i] * w[i]) * inv_l;
      torque[i] = robot.kt[i] * cur[i] - visc[i] * w[i] - coul[i] * std::tanh(w[i] / kCoulombSmoothing) - load[i];
    }
    d.dw = Mul(robot.j_inv, torque);
    return d;
  };

  OmniWheelRun run;
  run.experiment = experiment;
  run.surface_a = surface_a;
  run.surface_b = surface_b;
  run.trial = trial;
  run.sample_rate_hz = cfg.sample_rate_hz;
  run.samples.reserve(samples);
  Vec3 last_count{};
  locate();

  for (std::size_t n = 0; n < samples; ++n) {
    const double t = static_cast<double>(n) * dt_sample;
    const Command cmd = command(n, t);
    const Vec3 rim_set = Mul(robot.k, cmd.q);
    for (std::size_t i = 0; i < 3; ++i) w_set[i] = rim_set[i] * motor_per_rim;

    // ---- Frame at t_n: measurements of the state now, the set-point applied over [t_n, t_n+1).
    locate();
    OmniWheelSample s;
    s.time_s = t;
    Vec3 load{};
    surface_load(speed, load, nullptr);
    for (std::size_t i = 0; i < kOmniWheels; ++i) {
      s.true_current_a[i] = current[i];
      s.current_a[i] = Quantise(current[i] + cfg.current_noise_sd_a * noise_rng.Gaussian(), cfg.current_resolution_a);
      double measured = 0.0;
      if (cfg.encoder_counts_per_rev > 0) {
        const double count = std::floor(angle[i] * counts_per_rad);
        measured = n == 0 ? 0.0 : (count - last_count[i]) / (counts_per_rad * dt_sample);
        last_count[i] = count;
      } else {
        measured = speed[i];
      }
      s.speed_rad_s[i] = measured + cfg.speed_noise_sd_rad_s * noise_rng.Gaussian();
      s.speed_setpoint_rad_s[i] = w_set[i];
      s.load_torque_nm[i] = load[i] + coul[i] * std::tanh(speed[i] / kCoulombSmoothing);
      s.wheel_surface[i] = under[i] == 0 ? surface_a : surface_b;
    }
    s.surface = (s.wheel_surface[0] == s.wheel_surface[1] && s.wheel_surface[1] == s.wheel_surface[2])
                    ? s.wheel_surface[0]
                    : -1;
    s.set_vx_m_s = cmd.q[0];
    s.set_vy_m_s = cmd.q[1];
    s.set_omega_rad_s = cmd.q[2];
    s.direction_deg = cmd.direction_deg;
    s.x_m = x;
    s.y_m = y;
    s.heading_rad = psi;
    run.samples.push_back(s);

    // ---- Integrate to t_n+1.
    for (int sub = 0; sub < cfg.substeps_per_sample; ++sub) {
      // Frozen over the sub-step: which surface each wheel is on, heading, texture, slip.
      locate();
      Vec3 rim_force{};
      surface_load(speed, load, &rim_force);
      Vec3 rim_now{};
      for (std::size_t i = 0; i < 3; ++i) rim_now[i] = speed[i] * rpm;
      const Vec3 q_now = Mul(robot.k_inv, rim_now);
      // Every contact point travels at about the body speed (rolling or on its rollers).
      const double travel = (std::hypot(q_now[0], q_now[1]) + std::abs(q_now[2]) * cfg.wheel_distance_m + 1e-4) * h;
      for (std::size_t i = 0; i < kOmniWheels; ++i) {
        const LaidSurface& ls = laid[static_cast<std::size_t>(under[i])];
        slip[i] = rim_force[i] / (ls.slip * robot.normal[i]) * motor_per_rim;
        const double rho = std::exp(-travel / ls.length);
        texture[i] = rho * texture[i] + std::sqrt(1.0 - rho * rho) * ls.roughness * texture_rng.Gaussian();
        texture[i] = std::clamp(texture[i], -0.6, 0.6);
      }
      const Deriv k1 = deriv(current, speed);
      Vec3 c2{}, w2{}, c3{}, w3{}, c4{}, w4{};
      for (std::size_t i = 0; i < 3; ++i) {
        c2[i] = current[i] + 0.5 * h * k1.di[i];
        w2[i] = speed[i] + 0.5 * h * k1.dw[i];
      }
      const Deriv k2 = deriv(c2, w2);
      for (std::size_t i = 0; i < 3; ++i) {
        c3[i] = current[i] + 0.5 * h * k2.di[i];
        w3[i] = speed[i] + 0.5 * h * k2.dw[i];
      }
      const Deriv k3 = deriv(c3, w3);
      for (std::size_t i = 0; i < 3; ++i) {
        c4[i] = current[i] + h * k3.di[i];
        w4[i] = speed[i] + h * k3.dw[i];
      }
      const Deriv k4 = deriv(c4, w4);
      Vec3 rim{};
      for (std::size_t i = 0; i < 3; ++i) {
        const double w_new = speed[i] + h / 6.0 * (k1.dw[i] + 2.0 * k2.dw[i] + 2.0 * k3.dw[i] + k4.dw[i]);
        angle[i] += 0.5 * h * (speed[i] + w_new);
        current[i] += h / 6.0 * (k1.di[i] + 2.0 * k2.di[i] + 2.0 * k3.di[i] + k4.di[i]);
        speed[i] = w_new;
        rim[i] = (speed[i] - slip[i]) * rpm;
      }
      // Body pose from the wheels (robot-frame velocity rotated into the world).
      const Vec3 q = Mul(robot.k_inv, rim);
      x += h * (cpsi * q[0] - spsi * q[1]);
      y += h * (spsi * q[0] + cpsi * q[1]);
      psi += h * q[2];
      cpsi = std::cos(psi);
      spsi = std::sin(psi);
    }
  }
  return run;
}

std::size_t SampleCount(double duration_s, double rate_hz) {
  return static_cast<std::size_t>(std::llround(duration_s * rate_hz));
}

}  // namespace

OmniWheelSimulator::OmniWheelSimulator(const OmniWheelSimConfig& config) : config_(config) { Validate(config_); }

OmniWheelRun OmniWheelSimulator::Linear(int surface, double direction_deg, double speed_m_s, double duration_s,
                                        int trial) const {
  CheckSurface("OmniWheelSimulator::Linear", "surface", surface);
  CheckCommon("OmniWheelSimulator::Linear", speed_m_s, trial);
  if (!std::isfinite(direction_deg))
    throw std::invalid_argument("OmniWheelSimulator::Linear: direction_deg must be finite");
  if (!(std::isfinite(duration_s) && duration_s > 0.0 && duration_s <= 600.0))
    throw std::invalid_argument("OmniWheelSimulator::Linear: duration_s " + std::to_string(duration_s) +
                                " outside (0, 600] s");
  const double dir = WrapDeg(direction_deg);
  const Command cmd{{speed_m_s * std::cos(Rad(dir)), speed_m_s * std::sin(Rad(dir)), 0.0}, dir};
  std::uint64_t key = HashCombine(0x11EEA4ULL, 1);
  key = HashDouble(HashDouble(HashDouble(key, dir), speed_m_s), duration_s);
  return Simulate(config_, OmniWheelExperiment::kLinear, surface, surface, trial,
                  std::max<std::size_t>(1, SampleCount(duration_s, config_.sample_rate_hz)), 0.0, 0.0, key,
                  [&](std::size_t, double) { return cmd; });
}

std::vector<OmniWheelRun> OmniWheelSimulator::LinearSweep(int surface, double duration_s, int trial) const {
  std::vector<OmniWheelRun> runs;
  runs.reserve(kOmniWheelSweepDirections * kOmniWheelSweepSpeeds.size());
  for (int d = 0; d < kOmniWheelSweepDirections; ++d)
    for (double v : kOmniWheelSweepSpeeds)
      runs.push_back(Linear(surface, kOmniWheelSweepStepDeg * d, v, duration_s, trial));
  return runs;
}

OmniWheelRun OmniWheelSimulator::Circle(int surface_a, int surface_b, double radius_m, double speed_m_s, int laps,
                                        int trial) const {
  CheckSurface("OmniWheelSimulator::Circle", "surface_a", surface_a);
  CheckSurface("OmniWheelSimulator::Circle", "surface_b", surface_b);
  CheckCommon("OmniWheelSimulator::Circle", speed_m_s, trial);
  if (!(std::isfinite(radius_m) && radius_m >= 0.3 && radius_m <= 20.0))
    throw std::invalid_argument("OmniWheelSimulator::Circle: radius_m " + std::to_string(radius_m) +
                                " outside [0.3, 20] m");
  if (laps < 1) throw std::invalid_argument("OmniWheelSimulator::Circle: laps " + std::to_string(laps) + " < 1");
  const double duration = laps * 2.0 * std::numbers::pi * radius_m / speed_m_s;
  std::uint64_t key = HashCombine(0x11EEA4ULL, 2);
  key = HashCombine(HashDouble(HashDouble(key, radius_m), speed_m_s), static_cast<std::uint64_t>(laps));
  // Counter-clockwise from (-R, 0): the position angle is pi + v t / R, the tangent 90 deg ahead.
  return Simulate(config_, OmniWheelExperiment::kCircle, surface_a, surface_b, trial,
                  SampleCount(duration, config_.sample_rate_hz), -radius_m, 0.0, key, [&](std::size_t, double t) {
                    const double dir = WrapDeg(Deg(std::numbers::pi + speed_m_s * t / radius_m) + 90.0);
                    return Command{{speed_m_s * std::cos(Rad(dir)), speed_m_s * std::sin(Rad(dir)), 0.0}, dir};
                  });
}

OmniWheelRun OmniWheelSimulator::Square(int surface_a, int surface_b, double side_m, double speed_m_s, int laps,
                                        int trial) const {
  CheckSurface("OmniWheelSimulator::Square", "surface_a", surface_a);
  CheckSurface("OmniWheelSimulator::Square", "surface_b", surface_b);
  CheckCommon("OmniWheelSimulator::Square", speed_m_s, trial);
  if (!(std::isfinite(side_m) && side_m >= 0.6 && side_m <= 40.0))
    throw std::invalid_argument("OmniWheelSimulator::Square: side_m " + std::to_string(side_m) +
                                " outside [0.6, 40] m");
  if (laps < 1) throw std::invalid_argument("OmniWheelSimulator::Square: laps " + std::to_string(laps) + " < 1");
  const double side_s = side_m / speed_m_s;
  const std::size_t per_side = std::max<std::size_t>(1, SampleCount(side_s, config_.sample_rate_hz));
  std::uint64_t key = HashCombine(0x11EEA4ULL, 3);
  key = HashCombine(HashDouble(HashDouble(key, side_m), speed_m_s), static_cast<std::uint64_t>(laps));
  return Simulate(config_, OmniWheelExperiment::kSquare, surface_a, surface_b, trial,
                  per_side * 4U * static_cast<std::size_t>(laps), -0.5 * side_m, -0.5 * side_m, key,
                  [&](std::size_t n, double) {
                    const double dir = 90.0 * static_cast<double>((n / per_side) % 4U);
                    return Command{{speed_m_s * std::cos(Rad(dir)), speed_m_s * std::sin(Rad(dir)), 0.0}, dir};
                  });
}

}  // namespace underfoot::sim
