#include "underfoot/models/train/class_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace underfoot::models::train {
namespace {

/// The running maximum of z from `start`.
double MaxOf(std::span<const double> z, double start) {
  double top = start;
  for (const double v : z) top = std::max(top, v);
  return top;
}

/// z_u = exp(z_u - top) in place; returns their sum, taken in order.
double ExpShifted(std::span<double> z, double top) {
  double sum = 0.0;
  for (double& v : z) {
    v = std::exp(v - top);
    sum += v;
  }
  return sum;
}

/// The first index of the largest z (ties to the first).
std::size_t Argmax(std::span<const double> z) {
  std::size_t best = 0;
  for (std::size_t u = 1; u < z.size(); ++u) {
    if (z[u] > z[best]) best = u;
  }
  return best;
}

}  // namespace

ClassMap MapTrainedClasses(std::span<const std::int32_t> y, std::size_t num_classes) {
  ClassMap map;
  map.output_of.assign(num_classes, -1);
  for (const std::int32_t c : y) map.output_of[static_cast<std::size_t>(c)] = 0;
  for (std::size_t c = 0; c < num_classes; ++c) {
    if (map.output_of[c] == 0) {
      map.output_of[c] = static_cast<std::int32_t>(map.classes.size());
      map.classes.push_back(static_cast<std::int32_t>(c));
    }
  }
  return map;
}

std::optional<std::int32_t> StartPrediction(std::span<const std::int32_t> classes, std::size_t num_classes,
                                            std::span<double> out) {
  std::fill(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(num_classes), 0.0);
  if (classes.size() != 1) return std::nullopt;
  out[static_cast<std::size_t>(classes[0])] = 1.0;
  return classes[0];
}

void SoftmaxInPlace(std::span<double> z) {
  const double sum = ExpShifted(z, MaxOf(z, z[0]));
  for (double& v : z) v /= sum;
}

std::int32_t SoftmaxToClasses(std::span<const std::int32_t> classes, std::span<double> z, SoftmaxVariant variant,
                              std::span<double> out) {
  using ArgmaxOf = SoftmaxVariant::ArgmaxOf;
  std::size_t best = 0;
  if (variant.argmax_of == ArgmaxOf::kScores) best = Argmax(z);
  const double start =
      variant.max_from == SoftmaxVariant::MaxFrom::kFirstScore ? z[0] : -std::numeric_limits<double>::infinity();
  const double sum = ExpShifted(z, MaxOf(z, start));
  if (variant.argmax_of == ArgmaxOf::kExponentials) best = Argmax(z);
  for (std::size_t u = 0; u < z.size(); ++u) {
    z[u] /= sum;
    out[static_cast<std::size_t>(classes[u])] = z[u];
  }
  if (variant.argmax_of == ArgmaxOf::kProbabilities) best = Argmax(z);
  return classes[best];
}

}  // namespace underfoot::models::train
