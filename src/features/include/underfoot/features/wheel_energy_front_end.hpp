#pragma once
/// The wheel-energy method's per-frame front end, heap-free (issue 5, docs/wheel_energy.md; the
/// microcontroller firmware of issue 7 runs it in float, the host in double):
///
/// - WheelEnergyFrontEndCore: one frame of the robot (per motor measured current, measured speed,
///   speed set-point; the set velocity) -> the energy coefficient K_e of that frame and the
///   direction of motion alpha. Each motor goes through its own core::MotorKalmanFilter (reset when
///   its set-point changes), then
///     U_i = |I_i| R sign(w_i) + C_e w_i,  K_e = sum_i |U_i| |I_i| / (sum_i |U_i| I_n)
///   over the three motors of this frame (energy_coefficient.hpp), on the filtered I and w, and
///   alpha = atan2(v_y, v_x) of the set velocity in degrees.
/// - WheelEnergyLiveSampler: the live path's rules of which frames are used
///   (docs/wheel_energy_live.md). A frame more than max_gap_s after the previous one starts a new
///   session (the filters restart). A frame is at rest when the robot is not commanded to
///   translate or every measured wheel speed is below rest_speed_rad_s: the filters restart there.
///   The first settle_frames frames after the last frame at rest (that frame counted as 0) are not
///   used; every other moving frame is one K_e sample.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/motor_kalman.hpp"
#include "underfoot/features/energy_coefficient.hpp"

namespace underfoot::features {

inline constexpr std::size_t kWheelEnergyMotors = 3;

/// How a frame becomes (K_e, alpha).
struct WheelEnergyFrontEndConfig {
  core::MotorKalmanConfig kalman{};
  EnergyCoefficientConfig energy{};
  /// false: K_e from the raw measurements (the ablation of the filter).
  bool use_filter = true;
  /// Our extension, off in the published method: K_e from the current that drives the load,
  /// I - b w / k_t (the motor's own viscous friction b w, known from the motor model, taken out),
  /// instead of I. The viscous friction grows with speed on every surface alike, so without it
  /// K_e depends much less on the speed and more on the surface (docs/wheel_energy.md).
  bool compensate_viscous_friction = false;
};

/// One frame of the robot: what the drive measures and commands.
template <class T>
struct BasicWheelEnergyFrame {
  std::array<T, kWheelEnergyMotors> current_a{};
  std::array<T, kWheelEnergyMotors> speed_rad_s{};
  std::array<T, kWheelEnergyMotors> setpoint_rad_s{};
  T set_vx_m_s = 0;
  T set_vy_m_s = 0;
};

/// The frame of a row laid out as the firmware's input (docs/mcu.md): row[0] the time (not part of
/// the frame), row[1..3] the currents, row[4..6] the speeds, row[7..9] the set-points, row[10],
/// row[11] the set velocity v_x, v_y. The row's values are converted to T.
inline constexpr std::size_t kWheelEnergyRowValues = 12;
template <class T, class V>
BasicWheelEnergyFrame<T> WheelEnergyFrameFromRow(const V* row) {
  BasicWheelEnergyFrame<T> f;
  for (std::size_t j = 0; j < kWheelEnergyMotors; ++j) {
    f.current_a[j] = static_cast<T>(row[1 + j]);
    f.speed_rad_s[j] = static_cast<T>(row[4 + j]);
    f.setpoint_rad_s[j] = static_cast<T>(row[7 + j]);
  }
  f.set_vx_m_s = static_cast<T>(row[10]);
  f.set_vy_m_s = static_cast<T>(row[11]);
  return f;
}

struct EnergySample {
  double ke = 0.0;
  double alpha_deg = 0.0;
  /// The robot is commanded to translate (|v| > 0): alpha is defined. K_e of a frame at rest is
  /// not classified.
  bool moving = false;
};

template <class T>
class WheelEnergyFrontEndCore {
 public:
  /// Validates the filter's and the energy configuration (three motors).
  static core::Expected<WheelEnergyFrontEndCore> Make(const WheelEnergyFrontEndConfig& config) {
    auto f = core::MotorKalmanFilter<T>::Make(config.kalman);
    if (!f) return f.error();
    if (auto ok = detail::ValidateEnergyConfig(config.energy); !ok) return ok.error();
    if (config.energy.num_motors != kWheelEnergyMotors)
      return core::Error{"EnergyCoefficientConfig.num_motors must be 3"};
    return WheelEnergyFrontEndCore(config, *f);
  }
  WheelEnergyFrontEndCore() = default;

  /// One frame (finite values; the host's wrapper checks). No allocation.
  EnergySample Step(const BasicWheelEnergyFrame<T>& f) {
    std::array<T, kWheelEnergyMotors> current{}, speed{};
    for (std::size_t i = 0; i < kWheelEnergyMotors; ++i) {
      if (use_filter_) {
        const auto e = filter_.Step(state_[i], f.current_a[i], f.speed_rad_s[i], f.setpoint_rad_s[i]);
        current[i] = e.current;
        speed[i] = e.speed;
      } else {
        current[i] = f.current_a[i];
        speed[i] = f.speed_rad_s[i];
      }
      if (compensate_) current[i] -= viscous_friction_ * speed[i] / torque_constant_;
    }
    // K_e of this one frame: the batch formula over one sample (the same per-sample terms).
    const EnergyTerms t = SampleTerms(std::span<const T>(current), std::span<const T>(speed), energy_);
    EnergySample s;
    s.ke = detail::Ratio(t.weighted_current, t.abs_voltage, energy_.nominal_current);
    const auto vx = static_cast<double>(f.set_vx_m_s), vy = static_cast<double>(f.set_vy_m_s);
    s.moving = std::hypot(vx, vy) > 0.0;
    s.alpha_deg = s.moving ? MotionDirectionDegrees(vx, vy) : 0.0;
    return s;
  }

  /// Every filter starts afresh from its next measurement.
  void Reset() {
    for (auto& s : state_) filter_.Reset(s);
  }

 private:
  WheelEnergyFrontEndCore(const WheelEnergyFrontEndConfig& c, const core::MotorKalmanFilter<T>& f)
      : filter_(f),
        energy_(c.energy),
        viscous_friction_(static_cast<T>(c.kalman.motor.viscous_friction)),
        torque_constant_(static_cast<T>(c.kalman.motor.TorqueConstant())),
        use_filter_(c.use_filter),
        compensate_(c.compensate_viscous_friction) {}

  core::MotorKalmanFilter<T> filter_;
  std::array<core::MotorKalmanState<T>, kWheelEnergyMotors> state_{};
  EnergyCoefficientConfig energy_{};
  T viscous_friction_ = 0, torque_constant_ = 1;
  bool use_filter_ = true;
  bool compensate_ = false;
};

struct WheelEnergyLiveConfig {
  /// Every measured wheel speed below this (rad/s): the robot is at rest.
  double rest_speed_rad_s = 0.3;
  /// A larger time step between frames starts a new session.
  double max_gap_s = 0.25;
  /// Frames after a start from rest that are not used (round(settle_s x frame rate)).
  std::uint32_t settle_frames = 18;
};

/// What the sampler made of one frame.
struct WheelEnergyLiveSample {
  EnergySample energy;
  bool fresh = false;    ///< the first frame of a session (the first frame, or after a gap)
  bool at_rest = false;  ///< the filters restarted at this frame
  bool used = false;     ///< a K_e sample for the classifier
};

template <class T>
class WheelEnergyLiveSampler {
 public:
  static core::Expected<WheelEnergyLiveSampler> Make(const WheelEnergyFrontEndConfig& config,
                                                     const WheelEnergyLiveConfig& options) {
    auto fe = WheelEnergyFrontEndCore<T>::Make(config);
    if (!fe) return fe.error();
    if (!(options.rest_speed_rad_s >= 0.0) || !(options.max_gap_s > 0.0))
      return core::Error{"WheelEnergyLiveConfig: rest_speed_rad_s must be >= 0 and max_gap_s > 0"};
    return WheelEnergyLiveSampler(*fe, options);
  }
  WheelEnergyLiveSampler() = default;

  /// One frame at time_s (increasing; the caller checks). No allocation.
  WheelEnergyLiveSample Step(double time_s, const BasicWheelEnergyFrame<T>& f) {
    WheelEnergyLiveSample out;
    out.fresh = !has_time_ || time_s - last_time_s_ > options_.max_gap_s;
    if (out.fresh) {
      frames_since_rest_ = 0;
      front_end_.Reset();
    }
    has_time_ = true;
    last_time_s_ = time_s;
    const bool moving = std::hypot(static_cast<double>(f.set_vx_m_s), static_cast<double>(f.set_vy_m_s)) > 0.0;
    double fastest = 0.0;
    for (const T w : f.speed_rad_s) fastest = std::fmax(fastest, std::fabs(static_cast<double>(w)));
    out.at_rest = !moving || fastest < options_.rest_speed_rad_s;
    if (out.at_rest) {
      // Start afresh: the filters from this frame on (as a run from rest in training).
      front_end_.Reset();
      frames_since_rest_ = 0;
    } else if (!out.fresh) {
      ++frames_since_rest_;
    }
    out.energy = front_end_.Step(f);
    out.used = !out.at_rest && out.energy.moving && frames_since_rest_ >= options_.settle_frames;
    return out;
  }

  /// Forgets the session (the next frame is fresh).
  void Reset() { has_time_ = false; }

 private:
  WheelEnergyLiveSampler(const WheelEnergyFrontEndCore<T>& fe, const WheelEnergyLiveConfig& o)
      : front_end_(fe), options_(o) {}

  WheelEnergyFrontEndCore<T> front_end_;
  WheelEnergyLiveConfig options_{};
  double last_time_s_ = 0.0;
  std::uint32_t frames_since_rest_ = 0;
  bool has_time_ = false;
};

}  // namespace underfoot::features
