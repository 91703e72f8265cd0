#pragma once
/// The wheel-energy method's energy coefficient and direction of motion (issue 5), streaming and
/// batch, heap-free.
///
///   U_i = I_i R sign(w_i) + C_e w_i                       (voltage of motor i; sign(0) = 0, as numpy)
///   K_e = sum |U_i| |I_i| / (sum |U_i| * I_n)             (sums over the motors and the samples)
///   alpha = atan2(v_y, v_x) in degrees, wrapped to [0, 360)  (direction of the set velocity)
///
/// K_e is a current weighted by the voltage, in units of the nominal current I_n. When sum |U| = 0
/// (motors at rest with no current) K_e is defined as 0.
///
/// Over a window of the last N samples (window_length = N) or over every sample since Reset()
/// (window_length = 0). The two sums are compensated (Neumaier): since Reset() they are
/// CompensatedSum, over a window DriftFreeWindowSum (core/compensated_sum.hpp), whose error never
/// carries over more than 2N samples, so hours of streaming do not drift. The batch function sums the
/// same per-sample terms (SampleTerms, the same code) with a CompensatedSum: since-reset streaming
/// equals batch bit for bit, windowed streaming equals batch to a few ulps (tested: 1e-13 relative).
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/expected.hpp"

namespace underfoot::features {

struct EnergyCoefficientConfig {
  double resistance = 5.3351;         ///< R, Ohm (the published motors)
  double back_emf_constant = 0.0501;  ///< C_e, V s/rad (the published motors)
  double nominal_current = 0.17;      ///< I_n, A (the published motors)
  std::uint32_t num_motors = 3;       ///< motors per sample (3 on the published omni-wheel robot)
  std::uint32_t window_length = 0;    ///< N samples; 0 = every sample since Reset()
};

/// U = |I| R sign(w) + C_e w (V), the method's motor voltage. The method's formula reads the
/// current as a magnitude (drives that report unsigned current): then |U| = R |I| + C_e |w| in
/// both directions of rotation. With a signed current taken as it is, driving backwards would give
/// R |I| - C_e |w| and K_e(alpha) would differ from K_e(alpha + 180) (docs/sim_omni_wheel.md).
template <class T>
T MotorVoltage(T current, T speed, double resistance, double back_emf_constant) {
  const double sign = speed > T{0} ? 1.0 : (speed < T{0} ? -1.0 : 0.0);
  return static_cast<T>(std::fabs(static_cast<double>(current)) * resistance * sign +
                        back_emf_constant * static_cast<double>(speed));
}

/// Direction of motion alpha = atan2(v_y, v_x) in degrees, wrapped to [0, 360); 0 for v = 0.
inline double MotionDirectionDegrees(double vx, double vy) {
  double a = std::atan2(vy, vx) * (180.0 / 3.14159265358979323846);
  if (a < 0.0) a += 360.0;
  return a >= 360.0 ? 0.0 : a;
}

/// One sample's two terms: numerator sum_i |U_i| |I_i| and denominator sum_i |U_i| (over motors,
/// in motor order, in double).
struct EnergyTerms {
  double weighted_current = 0.0;  ///< sum_i |U_i| |I_i|, W
  double abs_voltage = 0.0;       ///< sum_i |U_i|, V
};

template <class T>
EnergyTerms SampleTerms(std::span<const T> currents, std::span<const T> speeds, const EnergyCoefficientConfig& c) {
  EnergyTerms t;
  for (std::size_t i = 0; i < currents.size(); ++i) {
    const double u =
        std::fabs(static_cast<double>(MotorVoltage(currents[i], speeds[i], c.resistance, c.back_emf_constant)));
    t.weighted_current += u * std::fabs(static_cast<double>(currents[i]));
    t.abs_voltage += u;
  }
  return t;
}

namespace detail {
inline core::Expected<bool> ValidateEnergyConfig(const EnergyCoefficientConfig& c) {
  if (!(std::isfinite(c.resistance) && c.resistance >= 0.0))
    return core::Error{"EnergyCoefficientConfig.resistance must be >= 0"};
  if (!(std::isfinite(c.back_emf_constant) && c.back_emf_constant > 0.0))
    return core::Error{"EnergyCoefficientConfig.back_emf_constant must be > 0"};
  if (!(std::isfinite(c.nominal_current) && c.nominal_current > 0.0))
    return core::Error{"EnergyCoefficientConfig.nominal_current must be > 0"};
  if (c.num_motors < 1) return core::Error{"EnergyCoefficientConfig.num_motors must be >= 1"};
  return true;
}
inline double Ratio(double num, double den, double nominal) { return den > 0.0 ? num / (den * nominal) : 0.0; }
}  // namespace detail

/// Batch K_e of samples stored row-major (sample k, motor i at k * num_motors + i): over the last
/// window_length samples, or over all when window_length is 0 or exceeds the sample count.
template <class T>
core::Expected<double> EnergyCoefficient(std::span<const T> currents, std::span<const T> speeds,
                                         const EnergyCoefficientConfig& config) {
  if (auto ok = detail::ValidateEnergyConfig(config); !ok) return ok.error();
  if (currents.size() != speeds.size()) return core::Error{"EnergyCoefficient: currents and speeds differ in size"};
  if (currents.size() % config.num_motors != 0)
    return core::Error{"EnergyCoefficient: the sample count is not a multiple of EnergyCoefficientConfig.num_motors"};
  const std::size_t m = config.num_motors;
  const std::size_t n = currents.size() / m;
  const std::size_t first = config.window_length == 0 || config.window_length >= n ? 0 : n - config.window_length;
  core::CompensatedSum num, den;
  for (std::size_t k = first; k < n; ++k) {
    const EnergyTerms t = SampleTerms(currents.subspan(k * m, m), speeds.subspan(k * m, m), config);
    num.Add(t.weighted_current);
    den.Add(t.abs_voltage);
  }
  return detail::Ratio(num.Value(), den.Value(), config.nominal_current);
}

/// Streaming K_e over the last window_length samples (<= kMaxWindow) or since Reset(), for up to
/// kMaxMotors motors. O(num_motors) per sample, no allocation.
template <class T, std::size_t kMaxMotors, std::size_t kMaxWindow>
class EnergyCoefficientStream {
 public:
  static core::Expected<EnergyCoefficientStream> Make(const EnergyCoefficientConfig& config) {
    if (auto ok = detail::ValidateEnergyConfig(config); !ok) return ok.error();
    if (config.num_motors > kMaxMotors) return core::Error{"EnergyCoefficientConfig.num_motors must be <= kMaxMotors"};
    if (config.window_length > kMaxWindow)
      return core::Error{"EnergyCoefficientConfig.window_length must be <= kMaxWindow (0 = since reset)"};
    EnergyCoefficientStream s;
    s.config_ = config;
    s.Reset();
    return s;
  }

  void Reset() {
    const auto span = static_cast<unsigned>(config_.window_length > 0 ? config_.window_length : 1);
    win_num_ = core::DriftFreeWindowSum(span);
    win_den_ = core::DriftFreeWindowSum(span);
    all_num_.Reset();
    all_den_.Reset();
    head_ = 0;
    count_ = 0;
  }

  /// Pushes one sample (num_motors currents in A and speeds in rad/s) and returns K_e.
  double Step(std::span<const T> currents, std::span<const T> speeds) {
    const EnergyTerms t = SampleTerms(currents.first(config_.num_motors), speeds.first(config_.num_motors), config_);
    const std::size_t n = config_.window_length;
    if (n == 0) {
      all_num_.Add(t.weighted_current);
      all_den_.Add(t.abs_voltage);
      ++count_;
      return Value();
    }
    const bool full = count_ == n;
    win_num_.Update(t.weighted_current, full ? ring_[head_].weighted_current : 0.0, full);
    win_den_.Update(t.abs_voltage, full ? ring_[head_].abs_voltage : 0.0, full);
    ring_[head_] = t;
    head_ = head_ + 1 == n ? 0 : head_ + 1;
    if (!full) ++count_;
    return Value();
  }

  /// K_e of the samples in the window (0 before any sample).
  [[nodiscard]] double Value() const {
    if (config_.window_length == 0) return detail::Ratio(all_num_.Value(), all_den_.Value(), config_.nominal_current);
    return detail::Ratio(win_num_.Value(), win_den_.Value(), config_.nominal_current);
  }
  /// Samples in the window: min(pushed, N), or all pushed since Reset() when N = 0.
  [[nodiscard]] std::size_t count() const { return count_; }
  [[nodiscard]] const EnergyCoefficientConfig& config() const { return config_; }

 private:
  EnergyCoefficientConfig config_{};
  std::array<EnergyTerms, kMaxWindow> ring_{};
  core::DriftFreeWindowSum win_num_{1}, win_den_{1};
  core::CompensatedSum all_num_, all_den_;
  std::size_t head_ = 0;
  std::size_t count_ = 0;
};

}  // namespace underfoot::features
