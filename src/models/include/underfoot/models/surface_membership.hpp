#pragma once
/// The wheel-energy method's classifier (issue 5): Gaussian membership of each known surface with
/// memory, heap-free.
///
///   p_s = N(K_e - f_s(alpha); 0, sigma_s) + 1e-3,  then p normalised to sum 1
///   N(r; 0, sigma) = exp(-r^2 / (2 sigma^2)) / (sigma sqrt(2 pi))   (the normal pdf, not a probability)
///   m_t = (1 - a) m_{t-1} + a p_t,  m_0 = p_0   (models::EmaSmoother), then m normalised to sum 1
///   label = argmax_s m_s (the first on ties)
/// The floor 1e-3 keeps a surface whose pdf underflowed recoverable by the memory and makes p uniform
/// when K_e is far from every model. `a` is the weight of the newest membership (a = 1: no memory).
/// Model is any surface model with double Evaluate(double alpha_degrees) const (wheel_surface_model.hpp).
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/models/temporal_smoothing.hpp"

namespace underfoot::models {

inline constexpr double kMembershipFloor = 1e-3;

template <class Model, std::size_t kMaxSurfaces>
class SurfaceMembershipClassifier {
 public:
  /// `models[s]` and `sigmas[s]` (> 0) of each surface s, 1..kMaxSurfaces of them; `memory` is the
  /// EMA over the memberships, its alpha the memory coefficient a in (0, 1] (1: no memory).
  static core::Expected<SurfaceMembershipClassifier> Make(std::span<const Model> models, std::span<const double> sigmas,
                                                          const EmaSmootherConfig& memory) {
    if (models.empty() || models.size() > kMaxSurfaces)
      return core::Error{"SurfaceMembershipClassifier: the number of surfaces must be in 1..kMaxSurfaces"};
    if (sigmas.size() != models.size())
      return core::Error{"SurfaceMembershipClassifier: sigmas must hold one value per surface model"};
    for (const double s : sigmas)
      if (!(std::isfinite(s) && s > 0.0)) return core::Error{"SurfaceMembershipClassifier: every sigma must be > 0"};
    auto ema = EmaSmoother<kMaxSurfaces>::Make(models.size(), memory);
    if (!ema) return core::Error{"SurfaceMembershipClassifier: memory_coefficient must be in (0, 1]"};
    SurfaceMembershipClassifier c;
    c.n_ = static_cast<std::uint32_t>(models.size());
    c.ema_ = *ema;
    for (std::size_t s = 0; s < c.n_; ++s) {
      c.models_[s] = models[s];
      c.sigma_[s] = sigmas[s];
    }
    return c;
  }

  [[nodiscard]] std::size_t num_surfaces() const { return n_; }

  /// The instantaneous normalised memberships p (num_surfaces values) of one K_e at direction alpha;
  /// returns argmax p.
  std::int32_t Membership(double ke, double alpha, std::span<double> out) const {
    constexpr double kInvSqrt2Pi = 0.39894228040143267794;
    double total = 0.0;
    for (std::size_t s = 0; s < n_; ++s) {
      const double z = (ke - models_[s].Evaluate(alpha)) / sigma_[s];
      out[s] = kInvSqrt2Pi / sigma_[s] * std::exp(-0.5 * z * z) + kMembershipFloor;
      total += out[s];
    }
    for (std::size_t s = 0; s < n_; ++s) out[s] /= total;
    return ArgMax(out);
  }

  /// One K_e sample: memberships, the EMA memory, renormalised; writes the memory m and returns the
  /// label argmax m. No allocation.
  std::int32_t Step(double ke, double alpha, std::span<double> out) {
    std::array<double, kMaxSurfaces> p{};
    Membership(ke, alpha, std::span<double>(p.data(), n_));
    ema_.Step(std::span<const double>(p.data(), n_), out.first(n_));
    double total = 0.0;
    for (std::size_t s = 0; s < n_; ++s) total += out[s];
    for (std::size_t s = 0; s < n_; ++s) out[s] /= total;
    return ArgMax(out);
  }

  void Reset() { ema_.Reset(); }

 private:
  [[nodiscard]] std::int32_t ArgMax(std::span<const double> v) const {
    std::size_t best = 0;
    for (std::size_t s = 1; s < n_; ++s)
      if (v[s] > v[best]) best = s;
    return static_cast<std::int32_t>(best);
  }

  std::array<Model, kMaxSurfaces> models_{};
  std::array<double, kMaxSurfaces> sigma_{};
  EmaSmoother<kMaxSurfaces> ema_{};
  std::uint32_t n_ = 0;  // fixed width: the same layout on the host and the microcontroller
};

}  // namespace underfoot::models
