#pragma once
/// Temporal smoothing of class probabilities over consecutive windows, streaming and heap-free.
///
/// EmaSmoother: the exponential moving average s_t = (1 - alpha) s_{t-1} + alpha p_t, s_0 = p_0
/// (the memory of the wheel-energy method's classifier, here over any model's probabilities).
///
/// HmmForwardFilter: the forward algorithm (Rabiner 1989, eq. 19-20) of a hidden Markov chain over
/// the C classes whose transition matrix keeps the class with probability 1 - q and moves to each
/// other class with q / (C - 1):
///   predicted_j = sum_i b_{t-1}(i) A_ij = (1 - q) b_{t-1}(j) + q / (C - 1) (1 - b_{t-1}(j))
///   b_t(j) proportional to predicted_j * e_t(j),   e_t(j) = p_t(j) + eps
/// with b_{-1} = prior (the training class shares). The emission is the classifier's posterior
/// itself, floored by eps = 1e-3 so that a class no tree voted for can still be recovered. (The
/// "scaled likelihood" p / prior of hybrid HMM/classifier systems, Bourlard & Morgan 1994, was
/// tried: on BorealTC it pulls windows towards the rare classes and costs 2-4 accuracy points.)
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"

namespace underfoot::models {

/// EmaSmoother's tunables.
struct EmaSmootherConfig {
  /// The weight of the newest window: s_t = (1 - alpha) s_{t-1} + alpha p_t, in (0, 1].
  double alpha = 0.1;
};

template <std::size_t kMaxClasses>
class EmaSmoother {
 public:
  static core::Expected<EmaSmoother> Make(std::size_t num_classes, const EmaSmootherConfig& config) {
    if (num_classes < 1 || num_classes > kMaxClasses) return core::Error{"num_classes must be in 1..kMaxClasses"};
    if (!(config.alpha > 0.0 && config.alpha <= 1.0)) return core::Error{"alpha must be in (0, 1]"};
    EmaSmoother s;
    s.n_ = static_cast<std::uint32_t>(num_classes);
    s.alpha_ = config.alpha;
    return s;
  }
  void Reset() { started_ = false; }
  /// Feeds the probabilities of the next window (num_classes values) and writes the smoothed ones.
  /// Unchecked hot path: p and out hold num_classes values, p finite in [0, 1]; a classifier's
  /// output is, and the boundaries (model files, the stream service, the Python bindings) check
  /// what comes from outside.
  void Step(std::span<const double> p, std::span<double> out) {
    for (std::size_t j = 0; j < n_; ++j) s_[j] = started_ ? (1.0 - alpha_) * s_[j] + alpha_ * p[j] : p[j];
    started_ = true;
    for (std::size_t j = 0; j < n_; ++j) out[j] = s_[j];
  }

 private:
  std::array<double, kMaxClasses> s_{};
  std::uint32_t n_ = 0;  // fixed width: the same layout on the host and the microcontroller
  double alpha_ = 0.1;
  bool started_ = false;
};

/// HmmForwardFilter's tunables.
struct HmmForwardFilterConfig {
  /// The chance q that the terrain changes between two windows, in [0, 1).
  double switch_probability = 0.01;
};

template <std::size_t kMaxClasses>
class HmmForwardFilter {
 public:
  static constexpr double kEmissionFloor = 1e-3;

  /// `priors` are the class shares of the training set (num_classes values, each > 0, summing to ~1).
  static core::Expected<HmmForwardFilter> Make(std::span<const double> priors, const HmmForwardFilterConfig& config) {
    const double switch_probability = config.switch_probability;
    const std::size_t n = priors.size();
    if (n < 2 || n > kMaxClasses) return core::Error{"priors: the number of classes must be in 2..kMaxClasses"};
    if (!(switch_probability >= 0.0 && switch_probability < 1.0))
      return core::Error{"switch_probability must be in [0, 1)"};
    HmmForwardFilter f;
    f.n_ = n;
    f.q_ = switch_probability;
    double sum = 0.0;
    for (std::size_t j = 0; j < n; ++j) {
      if (!(priors[j] > 0.0)) return core::Error{"priors: every class prior must be > 0"};
      f.prior_[j] = priors[j];
      sum += priors[j];
    }
    for (std::size_t j = 0; j < n; ++j) f.prior_[j] /= sum;
    f.Reset();
    return f;
  }
  void Reset() {
    for (std::size_t j = 0; j < n_; ++j) b_[j] = prior_[j];
  }
  /// One forward step (eq. 19-20 above); the same unchecked contract as EmaSmoother::Step.
  void Step(std::span<const double> p, std::span<double> out) {
    const double off = q_ / static_cast<double>(n_ - 1);
    double total = 0.0;
    for (std::size_t j = 0; j < n_; ++j) {
      const double predicted = (1.0 - q_) * b_[j] + off * (1.0 - b_[j]);
      b_[j] = predicted * (p[j] + kEmissionFloor);
      total += b_[j];
    }
    for (std::size_t j = 0; j < n_; ++j) {
      b_[j] /= total;
      out[j] = b_[j];
    }
  }

 private:
  std::array<double, kMaxClasses> prior_{};
  std::array<double, kMaxClasses> b_{};
  std::size_t n_ = 0;
  double q_ = 0.01;
};

/// The impact pad's memory function over consecutive steps (issue 4, docs/impact_pad.md):
///   s_{k+1,i} = f1(s_{k,i}) + f2(p_{k+1,i}),  then s_{k+1} normalised to sum 1,
/// with s_0 = p_0 and the forms
///   linear:      f1(s) = a s,        f2(p) = b p
///   polynomial:  f1(s) = s^a,        f2(p) = p^b
///   exponential: f1(s) = e^(a s),    f2(p) = e^(b p)   (published best: a = 3, b = 8)
/// The published method gives the exponential constants only; the linear (a = b = 1, a running
/// average) and polynomial (a = 2, b = 3) defaults are ours (the study compares the three).
enum class MemoryForm { kLinear, kPolynomial, kExponential };

/// The form's name as model files and recipes spell it ("linear", "polynomial", "exponential").
constexpr const char* MemoryFormName(MemoryForm f) {
  switch (f) {
    case MemoryForm::kLinear:
      return "linear";
    case MemoryForm::kPolynomial:
      return "polynomial";
    case MemoryForm::kExponential:
      return "exponential";
  }
  return "unknown";
}

struct MemoryFunctionConfig {
  MemoryForm form = MemoryForm::kExponential;
  double a = 3.0;  ///< f1's constant
  double b = 8.0;  ///< f2's constant
};

template <std::size_t kMaxClasses>
class MemoryFunction {
 public:
  static core::Expected<MemoryFunction> Make(std::size_t num_classes, const MemoryFunctionConfig& config) {
    if (num_classes < 1 || num_classes > kMaxClasses) return core::Error{"num_classes must be in 1..kMaxClasses"};
    if (config.form != MemoryForm::kLinear && config.form != MemoryForm::kPolynomial &&
        config.form != MemoryForm::kExponential)
      return core::Error{"memory function form must be linear, polynomial or exponential"};
    if (!(config.a > 0.0 && config.a < 50.0) || !(config.b > 0.0 && config.b < 50.0))
      return core::Error{"memory function constants a and b must be in (0, 50)"};
    MemoryFunction m;
    m.n_ = static_cast<std::uint32_t>(num_classes);
    m.config_ = config;
    return m;
  }
  void Reset() { started_ = false; }
  /// Feeds the probabilities of the next step (num_classes values in [0, 1]) and writes s; the same
  /// unchecked contract as EmaSmoother::Step.
  void Step(std::span<const double> p, std::span<double> out) {
    double total = 0.0;
    for (std::size_t j = 0; j < n_; ++j) {
      s_[j] = started_ ? F1(s_[j]) + F2(p[j]) : p[j];
      total += s_[j];
    }
    started_ = true;
    for (std::size_t j = 0; j < n_; ++j) {
      s_[j] = total > 0.0 ? s_[j] / total : 1.0 / static_cast<double>(n_);
      out[j] = s_[j];
    }
  }

 private:
  [[nodiscard]] double F1(double s) const {
    switch (config_.form) {
      case MemoryForm::kLinear:
        return config_.a * s;
      case MemoryForm::kPolynomial:
        return std::pow(s, config_.a);
      case MemoryForm::kExponential:
        return std::exp(config_.a * s);
    }
    return s;
  }
  [[nodiscard]] double F2(double p) const {
    switch (config_.form) {
      case MemoryForm::kLinear:
        return config_.b * p;
      case MemoryForm::kPolynomial:
        return std::pow(p, config_.b);
      case MemoryForm::kExponential:
        return std::exp(config_.b * p);
    }
    return p;
  }
  std::array<double, kMaxClasses> s_{};
  std::uint32_t n_ = 0;  // fixed width: the same layout on the host and the microcontroller
  MemoryFunctionConfig config_{};
  bool started_ = false;
};

}  // namespace underfoot::models
