#pragma once
/// One discrete Kalman filter per motor of the wheel-energy method (issue 5): a DC motor under a
/// proportional speed controller, state x = [current I (A), speed w (rad/s), load torque M_load (N m)],
/// input u = the speed set-point w* (rad/s), measured y = [I, w].
///
/// Continuous model (the method's equations):
///   dx/dt = A x + B u,  A = [[-R/L, -(k_p + C_e)/L, 0], [k_t/J, -b/J, -1/J], [0, 0, 0]],
///   B = [k_p/L, 0, 0]^T,  C = [[1, 0, 0], [0, 1, 0]]
/// i.e. L dI/dt = k_p (w* - w) - R I - C_e w (controller voltage minus resistive drop and back-EMF),
/// J dw/dt = k_t I - b w - M_load, and M_load a random walk.
///
/// Discretisation: zero-order hold at the sample period T, Ad = expm(A T), Bd = int_0^T expm(A s) ds B,
/// both read off one exponential of the augmented matrix (Van Loan 1978, "Computing integrals
/// involving the matrix exponential", IEEE TAC 23(3)):  expm([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]].
/// This is scipy.signal.cont2discrete(method='zoh'), to which a test compares.
///
/// Filter: the standard discrete Kalman filter (Kalman 1960; Simon 2006, "Optimal State Estimation",
/// ch. 5), covariance update in Joseph form (Bucy & Joseph 1968), which keeps P symmetric positive
/// semi-definite in float as well (the same numbers as the short form P = (I - K C) P in exact
/// arithmetic):
///   predict  x = Ad x + Bd u,                 P = Ad P Ad^T + Q
///   update   S = C P C^T + R,  K = P C^T S^-1, x = x + K (y - C x),
///            P = (I - K C) P (I - K C)^T + K R K^T,   then P = (P + P^T) / 2.
///
/// Reset rule (the method: "the filter state resets when the set-point changes"): a fresh filter - one
/// just Reset(), or one whose set-point differs from the set-point it started with by more than
/// setpoint_change_threshold (0: any change; set-points are commands, compared exactly) - starts from
/// the measurement of that very sample, x = [I_meas, w_meas, k_t I_meas - b w_meas], and P = P0,
/// and that sample is not filtered a second time. Why the measurement and not the steady state of
/// the new set-point: at the instant of the change the motor still runs at the old speed, so the
/// steady state of the new set-point is exactly the state the motor is *not* in (a step-sized
/// innovation the filter would then take several samples to work off), while the measurement is
/// the best information about the present; the load torque, not measured, comes from the torque
/// balance J dw/dt = k_t I - b w - M_load = 0 of the steady state the motor was in before the change.
/// The default P0 is the covariance of that initial state, G R G^T + Q with G = [[1, 0], [0, 1],
/// [k_t, -b]] (y's noise passed through the initialisation, plus one step of process noise for the
/// steady-state assumption).
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/small_matrix.hpp"

namespace underfoot::core {

/// The motor's physical parameters (SI units). Defaults: the published robot's motors.
struct MotorParameters {
  double inertia = 7.1e-6;            ///< J, kg m^2 (rotor and wheel, reflected to the motor shaft)
  double viscous_friction = 1e-3;     ///< b, N m s/rad
  double inductance = 8.9e-3;         ///< L, H
  double resistance = 5.3351;         ///< R, Ohm
  double back_emf_constant = 0.0501;  ///< C_e, V s/rad
  /// k_t, N m/A. Absent: k_t = C_e (in SI units the torque and back-EMF constants of a DC motor
  /// are the same number).
  std::optional<double> torque_constant{};
  /// k_p, V s/rad: the speed controller's proportional gain. Not published. This struct's default,
  /// 1.0 V per rad/s, leaves a 13.5 % steady speed error without load ((R b / k_t + C_e) /
  /// (R b / k_t + C_e + k_p)) and poles at about 958 rad/s with damping 0.39; it is what a
  /// default-constructed filter (the unit tests) uses. The wheel-energy pipeline does not use it:
  /// OmniWheelFrontEndConfig (pipelines/wheel_energy_core.hpp) sets 20 V s/rad, the simulated
  /// drive's gain (sim::OmniWheelSimConfig::speed_gain_v_s), and a model file carries its own.
  double controller_gain = 1.0;

  [[nodiscard]] double TorqueConstant() const { return torque_constant.value_or(back_emf_constant); }
};

/// The continuous state-space model (A, B, C) of the header comment.
struct ContinuousMotorModel {
  Matrix<double, 3, 3> a;
  Matrix<double, 3, 1> b;
  Matrix<double, 2, 3> c;
};

/// A discrete model x_{k+1} = ad x_k + bd u_k, y_k = c x_k.
template <class T, std::size_t N, std::size_t M, std::size_t P>
struct DiscreteStateSpace {
  Matrix<T, N, N> ad;
  Matrix<T, N, M> bd;
  Matrix<T, P, N> c;
};

/// A, B, C of the header comment from the parameters (not validated; see MotorKalmanFilter::Make).
inline ContinuousMotorModel MakeContinuousMotorModel(const MotorParameters& p) {
  ContinuousMotorModel m;
  const double kt = p.TorqueConstant();
  m.a(0, 0) = -p.resistance / p.inductance;
  m.a(0, 1) = -(p.controller_gain + p.back_emf_constant) / p.inductance;
  m.a(1, 0) = kt / p.inertia;
  m.a(1, 1) = -p.viscous_friction / p.inertia;
  m.a(1, 2) = -1.0 / p.inertia;
  m.b(0, 0) = p.controller_gain / p.inductance;
  m.c(0, 0) = 1.0;
  m.c(1, 1) = 1.0;
  return m;
}

/// Zero-order-hold discretisation at period t: Ad = expm(A t), Bd = int_0^t expm(A s) ds B, from
/// expm([[A, B], [0, 0]] t) = [[Ad, Bd], [0, I]] (Van Loan 1978). Computed in double.
template <std::size_t N, std::size_t M>
void DiscretiseZeroOrderHold(const Matrix<double, N, N>& a, const Matrix<double, N, M>& b, double t,
                             Matrix<double, N, N>& ad, Matrix<double, N, M>& bd) {
  Matrix<double, N + M, N + M> aug;
  for (std::size_t i = 0; i < N; ++i) {
    for (std::size_t j = 0; j < N; ++j) aug(i, j) = a(i, j) * t;
    for (std::size_t j = 0; j < M; ++j) aug(i, N + j) = b(i, j) * t;
  }
  const auto e = MatrixExponential(aug);
  for (std::size_t i = 0; i < N; ++i) {
    for (std::size_t j = 0; j < N; ++j) ad(i, j) = e(i, j);
    for (std::size_t j = 0; j < M; ++j) bd(i, j) = e(i, N + j);
  }
}

/// The motor model discretised at `sample_period` (double).
inline DiscreteStateSpace<double, 3, 1, 2> DiscretiseMotorModel(const MotorParameters& p, double sample_period) {
  const ContinuousMotorModel m = MakeContinuousMotorModel(p);
  DiscreteStateSpace<double, 3, 1, 2> d;
  DiscretiseZeroOrderHold(m.a, m.b, sample_period, d.ad, d.bd);
  d.c = m.c;
  return d;
}

struct MotorKalmanConfig {
  MotorParameters motor{};
  double sample_period = 1.0 / 30.0;  ///< T, s (the published robot logs at 30 Hz)
  /// Q, row-major 3x3, symmetric positive semi-definite, in units of the state squared per step.
  /// Default (ours): diag(1e-5 A^2, 1e-2 (rad/s)^2, 1e-8 (N m)^2): the load torque, a random walk of
  /// 1e-4 N m per step (about 1 % of the torque k_t I_n at the nominal current), moves slowest.
  std::array<double, 9> process_noise = {1e-5, 0, 0, 0, 1e-2, 0, 0, 0, 1e-8};
  /// R, row-major 2x2, symmetric positive definite. Default (ours): diag((0.01 A)^2, (0.5 rad/s)^2).
  std::array<double, 4> measurement_noise = {1e-4, 0, 0, 0.25};
  /// P0, row-major 3x3, symmetric positive semi-definite; absent: G R G^T + Q (header comment).
  std::optional<std::array<double, 9>> initial_covariance{};
  /// A set-point change larger than this (rad/s) resets the filter; 0 = any change.
  double setpoint_change_threshold = 0.0;
};

/// The filter's estimate after a sample.
template <class T>
struct MotorEstimate {
  T current;      ///< I, A
  T speed;        ///< w, rad/s
  T load_torque;  ///< M_load, N m
};

/// The caller-owned running state of one motor's filter (one per motor; the filter is shared).
template <class T>
struct MotorKalmanState {
  Vector<T, 3> x{};
  Matrix<T, 3, 3> p{};
  T setpoint{0};
  bool started = false;
};

namespace detail {

inline bool AllFinite(const double* v, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

// Symmetric (to 1e-12 of the largest entry) and positive semi-definite: every principal minor >= 0
// (for 3x3 and 2x2 that test is cheap and exact up to rounding; minors within -1e-12 of the scale
// count as zero).
template <std::size_t N>
bool SymmetricPsd(const std::array<double, N * N>& m) {
  double scale = 0.0;
  for (const double v : m) scale = std::fmax(scale, std::fabs(v));
  const double tol = 1e-12 * (scale > 0.0 ? scale : 1.0);
  for (std::size_t i = 0; i < N; ++i) {
    if (m[i * N + i] < -tol) return false;
    for (std::size_t j = i + 1; j < N; ++j) {
      if (std::fabs(m[i * N + j] - m[j * N + i]) > tol) return false;
      if (m[i * N + i] * m[j * N + j] - m[i * N + j] * m[j * N + i] < -tol * scale) return false;
    }
  }
  if constexpr (N == 3) {
    const double det =
        m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
    if (det < -tol * scale * scale) return false;
  }
  return true;
}

}  // namespace detail

/// The per-motor Kalman filter (header comment). T = float or double: the model is discretised in
/// double once in Make and then held in T, so the filter runs in float on a Cortex-M4F.
template <class T>
class MotorKalmanFilter {
 public:
  using State = MotorKalmanState<T>;

  /// Validates the configuration (every parameter finite; J, L, R, C_e, k_t, T > 0; b, k_p >= 0;
  /// Q, P0 symmetric PSD; R symmetric PD; threshold >= 0) and discretises the model.
  static Expected<MotorKalmanFilter> Make(const MotorKalmanConfig& config) {
    const MotorParameters& p = config.motor;
    if (!(std::isfinite(p.inertia) && p.inertia > 0.0)) return Error{"MotorKalmanConfig.motor.inertia must be > 0"};
    if (!(std::isfinite(p.viscous_friction) && p.viscous_friction >= 0.0))
      return Error{"MotorKalmanConfig.motor.viscous_friction must be >= 0"};
    if (!(std::isfinite(p.inductance) && p.inductance > 0.0))
      return Error{"MotorKalmanConfig.motor.inductance must be > 0"};
    if (!(std::isfinite(p.resistance) && p.resistance > 0.0))
      return Error{"MotorKalmanConfig.motor.resistance must be > 0"};
    if (!(std::isfinite(p.back_emf_constant) && p.back_emf_constant > 0.0))
      return Error{"MotorKalmanConfig.motor.back_emf_constant must be > 0"};
    if (!(std::isfinite(p.TorqueConstant()) && p.TorqueConstant() > 0.0))
      return Error{"MotorKalmanConfig.motor.torque_constant must be > 0"};
    if (!(std::isfinite(p.controller_gain) && p.controller_gain >= 0.0))
      return Error{"MotorKalmanConfig.motor.controller_gain must be >= 0"};
    if (!(std::isfinite(config.sample_period) && config.sample_period > 0.0))
      return Error{"MotorKalmanConfig.sample_period must be > 0"};
    if (!detail::AllFinite(config.process_noise.data(), 9) || !detail::SymmetricPsd<3>(config.process_noise))
      return Error{"MotorKalmanConfig.process_noise must be a finite symmetric positive semi-definite 3x3 matrix"};
    const auto& r = config.measurement_noise;
    if (!detail::AllFinite(r.data(), 4) || !(r[0] > 0.0) || std::fabs(r[1] - r[2]) > 1e-12 * std::fmax(r[0], r[3]) ||
        !(r[0] * r[3] - r[1] * r[2] > 0.0))
      return Error{"MotorKalmanConfig.measurement_noise must be a finite symmetric positive definite 2x2 matrix"};
    if (config.initial_covariance.has_value() && (!detail::AllFinite(config.initial_covariance->data(), 9) ||
                                                  !detail::SymmetricPsd<3>(*config.initial_covariance)))
      return Error{"MotorKalmanConfig.initial_covariance must be a finite symmetric positive semi-definite 3x3 matrix"};
    if (!(std::isfinite(config.setpoint_change_threshold) && config.setpoint_change_threshold >= 0.0))
      return Error{"MotorKalmanConfig.setpoint_change_threshold must be >= 0"};

    const auto d = DiscretiseMotorModel(p, config.sample_period);
    if (!detail::AllFinite(d.ad.a.data(), 9) || !detail::AllFinite(d.bd.a.data(), 3))
      return Error{"MotorKalmanConfig: the discretised model is not finite (sample_period too long for the motor)"};

    Matrix<double, 3, 3> q;
    q.a = config.process_noise;
    Matrix<double, 2, 2> rr;
    rr.a = r;
    const double kt = p.TorqueConstant();
    Matrix<double, 3, 3> p0;
    if (config.initial_covariance.has_value()) {
      p0.a = *config.initial_covariance;
    } else {
      Matrix<double, 3, 2> g;
      g(0, 0) = 1.0;
      g(1, 1) = 1.0;
      g(2, 0) = kt;
      g(2, 1) = -p.viscous_friction;
      p0 = g * rr * Transpose(g) + q;
    }
    MotorKalmanFilter f;
    f.ad_ = Cast<3, 3>(d.ad);
    f.bd_ = Cast<3, 1>(d.bd);
    f.q_ = Cast<3, 3>(q);
    f.r_ = Cast<2, 2>(rr);
    f.p0_ = Cast<3, 3>(p0);
    f.kt_ = static_cast<T>(kt);
    f.b_ = static_cast<T>(p.viscous_friction);
    f.threshold_ = static_cast<T>(config.setpoint_change_threshold);
    return f;
  }

  [[nodiscard]] const Matrix<T, 3, 3>& Ad() const { return ad_; }
  [[nodiscard]] const Matrix<T, 3, 1>& Bd() const { return bd_; }
  [[nodiscard]] const Matrix<T, 3, 3>& InitialCovariance() const { return p0_; }

  /// Makes the state fresh: the next Step initialises from its measurement.
  void Reset(State& s) const { s = State{}; }

  /// Initialises the state from a measurement (the reset rule of the header comment).
  void Initialise(State& s, T current, T speed, T setpoint) const {
    s.x(0, 0) = current;
    s.x(1, 0) = speed;
    s.x(2, 0) = kt_ * current - b_ * speed;
    s.p = p0_;
    s.setpoint = setpoint;
    s.started = true;
  }

  /// Time update over one sample period with the set-point u held (zero-order hold).
  void Predict(State& s, T setpoint) const {
    Vector<T, 3> bu = bd_;
    for (auto& v : bu.a) v *= setpoint;
    s.x = ad_ * s.x + bu;
    s.p = ad_ * s.p * Transpose(ad_) + q_;
  }

  /// Measurement update with y = [current, speed], Joseph form.
  void Update(State& s, T current, T speed) const {
    // C = [[1,0,0],[0,1,0]]: C P C^T is the top-left 2x2 block of P, C x the first two states.
    Matrix<T, 2, 2> innov_cov;
    Matrix<T, 2, 3> cp;  // C P
    for (std::size_t i = 0; i < 2; ++i) {
      for (std::size_t j = 0; j < 3; ++j) cp(i, j) = s.p(i, j);
      for (std::size_t j = 0; j < 2; ++j) innov_cov(i, j) = s.p(i, j) + r_(i, j);
    }
    Matrix<T, 2, 3> gain_t = cp;  // K^T = S^-1 C P (S and P symmetric)
    Solve(innov_cov, gain_t);
    const Matrix<T, 3, 2> gain = Transpose(gain_t);
    const T e0 = current - s.x(0, 0);
    const T e1 = speed - s.x(1, 0);
    for (std::size_t i = 0; i < 3; ++i) s.x(i, 0) += gain(i, 0) * e0 + gain(i, 1) * e1;
    Matrix<T, 3, 3> ikc = Matrix<T, 3, 3>::Identity();  // I - K C
    for (std::size_t i = 0; i < 3; ++i)
      for (std::size_t j = 0; j < 2; ++j) ikc(i, j) -= gain(i, j);
    const Matrix<T, 3, 3> joseph = ikc * s.p * Transpose(ikc) + gain * r_ * gain_t;
    for (std::size_t i = 0; i < 3; ++i)
      for (std::size_t j = 0; j < 3; ++j) s.p(i, j) = T{0.5} * (joseph(i, j) + joseph(j, i));
  }

  /// One sample of the motor: the measured current (A) and speed (rad/s) and the speed set-point
  /// (rad/s) in force over the period that ends with this sample. Applies the reset rule, else
  /// predicts and updates. No allocation. Unchecked hot path: the three values must be finite (a
  /// NaN would stay in the state until Reset); the readers and the stream service refuse
  /// non-finite samples before they get here, and the Python bindings check them.
  MotorEstimate<T> Step(State& s, T current, T speed, T setpoint) const {
    if (!s.started || std::fabs(setpoint - s.setpoint) > threshold_) {
      Initialise(s, current, speed, setpoint);
    } else {
      Predict(s, setpoint);
      Update(s, current, speed);
    }
    return {s.x(0, 0), s.x(1, 0), s.x(2, 0)};
  }

 private:
  template <std::size_t R, std::size_t C>
  static Matrix<T, R, C> Cast(const Matrix<double, R, C>& m) {
    Matrix<T, R, C> out;
    for (std::size_t i = 0; i < R * C; ++i) out.a[i] = static_cast<T>(m.a[i]);
    return out;
  }

  Matrix<T, 3, 3> ad_{};
  Matrix<T, 3, 1> bd_{};
  Matrix<T, 3, 3> q_{};
  Matrix<T, 2, 2> r_{};
  Matrix<T, 3, 3> p0_{};
  T kt_{0};
  T b_{0};
  T threshold_{0};
};

}  // namespace underfoot::core
