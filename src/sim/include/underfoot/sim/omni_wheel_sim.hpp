#pragma once
/// Seeded simulator of the wheel-energy setup (issue 5): a holonomic robot on three omni-wheels at
/// 120 degrees, each driven by a DC motor under a proportional speed loop, rolling over one of five
/// floor coverings (or over two laid side by side). Per motor at 30 Hz: measured current, encoder
/// speed and speed set-point; the robot's set velocity and its direction. Physics, the surface
/// table and the honest-difficulty design: docs/sim_omni_wheel.md.
///
/// Motor model (the method's, per motor): L dI/dt = u - R I - C_e w, J dw/dt = k_t I - b w - M_load,
/// with the drive's speed loop u = k_p (w_set - w) (clipped to the battery voltage). The robot's
/// body inertia and the surface's resistance reach each motor through the wheel kinematics.
///
/// Runs are generated one at a time on demand, each deterministic in (seed, experiment parameters,
/// trial); `Linear`, `Circle` and `Square` are const and thread-safe.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

namespace underfoot::sim {

/// The five floor coverings, in this (label index) order. gray_linoleum and green_linoleum are the
/// confusable pair (two linoleums of nearly the same rolling resistance, like the published
/// gray/green ones); artificial_grass (kOmniWheelUnknownSurface) is kept out of training and serves
/// as the unknown surface of the novelty experiments.
inline constexpr std::array<std::string_view, 5> kOmniWheelSurfaces = {
    "gray_linoleum", "green_linoleum", "needle_felt_carpet", "laminate", "artificial_grass"};
inline constexpr int kOmniWheelUnknownSurface = 4;

/// Number of wheels (and motors).
inline constexpr std::size_t kOmniWheels = 3;

/// The linear sweep of the method: 72 directions 0..355 deg in 5 deg steps x 3 speeds.
inline constexpr int kOmniWheelSweepDirections = 72;
inline constexpr double kOmniWheelSweepStepDeg = 5.0;
inline constexpr std::array<double, 3> kOmniWheelSweepSpeeds = {0.1, 0.2, 0.3};

struct OmniWheelSimConfig {
  std::uint64_t seed = 1;
  /// Output rate of the drive (current, speed, set-point frames) and of the velocity commands (Hz).
  double sample_rate_hz = 30.0;
  /// Integration sub-steps per output sample (RK4); 32 at 30 Hz = 1.04 ms, well inside the
  /// electrical time constant L / R = 1.7 ms's stability range.
  int substeps_per_sample = 32;

  // ---- Robot geometry and body.
  double wheel_radius_m = 0.04;
  /// Distance from the robot centre to each wheel's contact point (m). Wheels at 90, 210, 330 deg.
  double wheel_distance_m = 0.15;
  /// Motor turns per wheel turn. 1: the method's parameters are lumped at the wheel shaft (the
  /// drive reports wheel speed); > 1 refers everything to a geared motor shaft (speed x G,
  /// load torque / G).
  double gear_ratio = 1.0;
  double robot_mass_kg = 2.0;
  /// Yaw inertia of the body (kg m^2).
  double robot_yaw_inertia_kg_m2 = 0.023;
  /// Centre-of-mass offset from the geometric centre (m, per-seed direction): unequal wheel loads,
  /// the robot's own source of a 2-alpha harmonic in K_e.
  double com_offset_m = 0.008;

  // ---- Motor and drive (the method's published parameters as defaults, SI units).
  double rotor_inertia_kg_m2 = 7.1e-6;   ///< J
  double viscous_friction_nm_s = 1e-3;   ///< b (N m s / rad)
  double inductance_h = 8.9e-3;          ///< L
  double resistance_ohm = 5.3351;        ///< R (at 20 deg C)
  double back_emf_v_s = 0.0501;          ///< C_e (V s / rad)
  double torque_constant_nm_a = 0.0501;  ///< k_t (= C_e for a DC motor in SI units)
  /// Proportional speed loop of the drive, u = k_p (w_set - w) at the nominal battery voltage.
  double speed_gain_v_s = 20.0;  ///< k_p (V s / rad)
  double battery_nominal_v = 12.0;
  /// Gearbox / bearing dry friction per motor (N m), smoothed over 0.5 rad/s.
  double coulomb_friction_nm = 0.002;

  // ---- Sensors.
  double current_noise_sd_a = 0.01;
  double current_resolution_a = 0.002;  ///< ADC step of the current reading
  /// Encoder lines x 4 (quadrature) per wheel-shaft turn x gear ratio = counts per motor turn.
  int encoder_counts_per_rev = 4096;
  /// Timing jitter of the speed estimate, as additive noise (rad/s).
  double speed_noise_sd_rad_s = 0.02;
};

/// One 30 Hz frame. The first block is what the robot measures and commands (feature inputs);
/// the ground-truth block is for testing and scoring only, never for features.
struct OmniWheelSample {
  double time_s = 0.0;
  std::array<double, kOmniWheels> current_a{};             ///< measured motor current
  std::array<double, kOmniWheels> speed_rad_s{};           ///< measured (encoder) speed
  std::array<double, kOmniWheels> speed_setpoint_rad_s{};  ///< the drive's set-point
  /// Set velocity of the robot in its own frame (m/s, m/s, rad/s) and its direction
  /// alpha = atan2(vy, vx) in degrees, in [0, 360).
  double set_vx_m_s = 0.0;
  double set_vy_m_s = 0.0;
  double set_omega_rad_s = 0.0;
  double direction_deg = 0.0;

  // ---- Ground truth.
  /// Surface under all three wheels, or -1 (undefined) while they stand on different surfaces.
  int surface = -1;
  std::array<int, kOmniWheels> wheel_surface{};
  std::array<double, kOmniWheels> load_torque_nm{};  ///< true surface load on each motor
  std::array<double, kOmniWheels> true_current_a{};  ///< current before noise and quantisation
  double x_m = 0.0;  ///< robot centre in the world (the surface boundary is the line x = 0)
  double y_m = 0.0;
  double heading_rad = 0.0;
};

enum class OmniWheelExperiment { kLinear, kCircle, kSquare };

struct OmniWheelRun {
  OmniWheelExperiment experiment = OmniWheelExperiment::kLinear;
  /// Surface on x < 0 and on x >= 0 (equal for a linear run).
  int surface_a = 0;
  int surface_b = 0;
  int trial = 0;
  double sample_rate_hz = 30.0;
  std::vector<OmniWheelSample> samples;  ///< time_s = n / sample_rate_hz
};

/// Generator of omni-wheel runs. Cheap to construct; every experiment is const and thread-safe.
/// A trial is one session: the surface patch, the room temperature, the battery and the robot's
/// placement are drawn per (seed, surface(s), trial), shared by every run of that session (so the
/// 216 legs of a sweep see one patch), and vary between trials.
class OmniWheelSimulator {
 public:
  /// Throws std::invalid_argument naming the offending field of an invalid config.
  explicit OmniWheelSimulator(const OmniWheelSimConfig& config);

  /// Straight run from rest at the constant set velocity (speed_m_s along direction_deg in the
  /// robot frame, no rotation); the set-point steps at t = 0. Throws std::invalid_argument on a
  /// surface out of 0..4, speed outside (0, 1] m/s, duration outside (0, 600] s or trial < 0.
  OmniWheelRun Linear(int surface, double direction_deg, double speed_m_s, double duration_s, int trial) const;

  /// The method's sweep: kOmniWheelSweepDirections x kOmniWheelSweepSpeeds linear runs of
  /// `duration_s` each, direction-major (run k: direction 5 (k / 3) deg, speed index k % 3).
  std::vector<OmniWheelRun> LinearSweep(int surface, double duration_s, int trial) const;

  /// Circle of `radius_m` centred on the boundary x = 0 between surface_a (x < 0) and surface_b,
  /// `laps` times counter-clockwise at `speed_m_s`, starting at (-radius, 0); the heading is held,
  /// so the set direction turns continuously (a new command every sample). Throws on radius
  /// outside [0.3, 20] m (the wheels must fit inside), laps < 1 or the Linear argument errors.
  OmniWheelRun Circle(int surface_a, int surface_b, double radius_m, double speed_m_s, int laps, int trial) const;

  /// Square of side `side_m` centred on the boundary, starting at its lower-left corner heading
  /// +x: four sides at 0, 90, 180, 270 deg (the set-point steps at each corner), `laps` times.
  /// The bottom and top sides cross the boundary. Throws on side outside [0.6, 40] m, laps < 1 or
  /// the Linear argument errors.
  OmniWheelRun Square(int surface_a, int surface_b, double side_m, double speed_m_s, int laps, int trial) const;

  const OmniWheelSimConfig& config() const { return config_; }

 private:
  OmniWheelSimConfig config_;
};

}  // namespace underfoot::sim
