#pragma once
/// Identification of a new surface's model in the wheel-energy method (issue 5): least squares for
/// A0..A2 of the harmonic model (FitHarmonicSurfaceModel's regressors, Givens QR) from K_e gathered in
/// a few chosen directions, and the choice of those directions, greedily by MAPE: the best 3
/// directions (every triple of the candidate directions is fitted), then one direction at a time,
/// the one whose addition gives the lowest MAPE, up to max_directions.
///
/// Candidates are the 5-degree direction bins (DirectionBin) that hold identification samples. The
/// MAPE that drives the choice is taken against a reference measurement reduced to its mean K_e per
/// direction bin (100 / m sum_b |Kbar_b - f(alpha_b)| / Kbar_b over the m reference bins): the
/// triple search fits C(n, 3) models, and bin means keep each evaluation at 72 points. Heap-free;
/// the exhaustive triple search is O(C(n, 3) x samples), about 0.1-0.3 s on a host for 72 bins.
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <span>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/least_squares.hpp"
#include "underfoot/models/wheel_surface_model.hpp"

namespace underfoot::models {

/// One step of the greedy choice: the directions chosen so far (bins), the model fitted on their
/// samples and its MAPE (percent) against the reference bin means.
struct IdentificationStep {
  std::size_t num_directions = 0;
  std::array<bool, kDirectionBins> chosen{};
  HarmonicSurfaceModel model{};
  double mape_percent = 0.0;
};

namespace detail {

struct BinMeans {
  std::array<double, kDirectionBins> mean{};
  std::array<std::size_t, kDirectionBins> count{};
};

inline BinMeans MeansPerBin(std::span<const double> alpha, std::span<const double> ke) {
  BinMeans m;
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    const std::size_t b = DirectionBin(alpha[i]);
    m.mean[b] += ke[i];
    ++m.count[b];
  }
  for (std::size_t b = 0; b < kDirectionBins; ++b)
    if (m.count[b] > 0) m.mean[b] /= static_cast<double>(m.count[b]);
  return m;
}

// Fits the harmonic model on the samples whose bin is chosen; false if the set is degenerate.
inline bool FitMasked(std::span<const double> alpha, std::span<const double> ke,
                      const std::array<bool, kDirectionBins>& chosen, const HarmonicBasis& basis,
                      HarmonicSurfaceModel& out) {
  out.basis = basis;
  core::GivensLeastSquares<3> ls(3);
  for (std::size_t i = 0; i < alpha.size(); ++i)
    if (chosen[DirectionBin(alpha[i])]) ls.AddRow(out.Regressors(alpha[i]), ke[i]);
  return static_cast<bool>(ls.Solve(out.amplitude));
}

inline double BinMape(const HarmonicSurfaceModel& m, const BinMeans& ref) {
  double s = 0.0;
  std::size_t n = 0;
  for (std::size_t b = 0; b < kDirectionBins; ++b) {
    if (ref.count[b] == 0) continue;
    s += std::fabs(ref.mean[b] - m.Evaluate(kDirectionBinWidthDegrees * static_cast<double>(b))) /
         std::fabs(ref.mean[b]);
    ++n;
  }
  return 100.0 * s / static_cast<double>(n);
}

}  // namespace detail

/// Writes steps_out[0] (the best 3 directions), steps_out[1] (4 directions), ... up to
/// max_directions (or every candidate) and returns the number of steps written. Refuses: sizes that
/// differ, non-finite samples, a reference K_e mean of 0, fewer than 3 candidate bins,
/// max_directions < 3, steps_out too small, and no triple that separates A0..A2.
inline core::Expected<std::size_t> SelectIdentificationDirections(
    std::span<const double> alpha_id, std::span<const double> ke_id, std::span<const double> alpha_ref,
    std::span<const double> ke_ref, std::size_t max_directions, std::span<IdentificationStep> steps_out,
    const HarmonicBasis& basis = {}) {
  if (auto ok = detail::CheckSamples(alpha_id, ke_id); !ok)
    return core::Error{"identification samples: not usable (sizes or values)"};
  if (auto ok = detail::CheckSamples(alpha_ref, ke_ref); !ok)
    return core::Error{"reference samples: not usable (sizes or values)"};
  if (max_directions < 3) return core::Error{"max_directions must be >= 3"};
  const detail::BinMeans ref = detail::MeansPerBin(alpha_ref, ke_ref);
  for (std::size_t b = 0; b < kDirectionBins; ++b)
    if (ref.count[b] > 0 && !(std::fabs(ref.mean[b]) > 0.0))
      return core::Error{"reference: a direction's mean K_e is 0 (MAPE undefined)"};
  std::array<std::size_t, kDirectionBins> candidates{};
  std::size_t n = 0;
  {
    std::array<bool, kDirectionBins> has{};
    for (const double a : alpha_id) has[DirectionBin(a)] = true;
    for (std::size_t b = 0; b < kDirectionBins; ++b)
      if (has[b]) candidates[n++] = b;
  }
  if (n < 3) return core::Error{"identification samples: fewer than 3 distinct direction bins"};
  const std::size_t steps = (max_directions < n ? max_directions : n) - 2;
  if (steps_out.size() < steps) return core::Error{"steps_out: too small for the requested number of directions"};

  // The best triple.
  IdentificationStep best;
  best.mape_percent = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      for (std::size_t k = j + 1; k < n; ++k) {
        std::array<bool, kDirectionBins> chosen{};
        chosen[candidates[i]] = chosen[candidates[j]] = chosen[candidates[k]] = true;
        HarmonicSurfaceModel m;
        if (!detail::FitMasked(alpha_id, ke_id, chosen, basis, m)) continue;
        const double e = detail::BinMape(m, ref);
        if (e < best.mape_percent) best = {3, chosen, m, e};
      }
  if (!std::isfinite(best.mape_percent)) return core::Error{"no triple of directions separates A0, A1, A2"};
  steps_out[0] = best;
  // Then one direction at a time.
  for (std::size_t s = 1; s < steps; ++s) {
    IdentificationStep next;
    next.mape_percent = std::numeric_limits<double>::infinity();
    for (std::size_t c = 0; c < n; ++c) {
      if (best.chosen[candidates[c]]) continue;
      auto chosen = best.chosen;
      chosen[candidates[c]] = true;
      HarmonicSurfaceModel m;
      if (!detail::FitMasked(alpha_id, ke_id, chosen, basis, m)) continue;
      const double e = detail::BinMape(m, ref);
      if (e < next.mape_percent) next = {best.num_directions + 1, chosen, m, e};
    }
    best = next;
    steps_out[s] = best;
  }
  return steps;
}

}  // namespace underfoot::models
