#pragma once
/// The fused-descriptor decision of the foot-force method: one kNN per descriptor (k = 3 in the
/// method), combined per sample as the method states: "the class that any classifier confirms as
/// positive, else the majority class, else a random choice among the tied classes".
///
/// Made precise (docs/foot_force.md): classifier j *confirms* class c when all of its k neighbours
/// are of class c (vote share 1, a sure positive in its one-vs-all view). (1) If some class is
/// confirmed, the answer is the class confirmed by the most classifiers; (2) otherwise, or if that
/// is tied, the class predicted by the most classifiers among the candidates; (3) a remaining tie is
/// broken by a seeded uniform choice among the tied classes. Heap-free.
#include <array>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>

#include "underfoot/core/random.hpp"
#include "underfoot/models/knn.hpp"

namespace underfoot::models {

/// The seed of a fused vote's tie-break draw for the query x: FNV-1a over the bytes of x's values
/// (least significant first, whatever the machine's byte order), started from `seed`, so that one
/// row always gets one label, on the host as on a microcontroller, whatever was asked before.
inline std::uint64_t QueryDrawSeed(std::uint64_t seed, std::span<const double> x) {
  std::uint64_t h = 1469598103934665603ULL ^ seed;
  for (const double v : x) {
    std::uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    for (int b = 0; b < 8; ++b) h = (h ^ ((bits >> (8 * b)) & 0xffU)) * 1099511628211ULL;
  }
  return h;
}

/// vote_shares: `classifiers` rows of num_classes vote shares (each row sums to 1).
/// fused_proba (num_classes values) receives the mean vote share over the classifiers.
/// P: double, or float on a microcontroller without a double-precision FPU.
template <class P = double>
std::int32_t FuseDescriptorVotes(std::type_identity_t<std::span<const P>> vote_shares, std::size_t num_classes,
                                 core::SplitMix64& rng, std::type_identity_t<std::span<P>> fused_proba) {
  assert(num_classes >= 1 && num_classes <= kMaxClasses && vote_shares.size() % num_classes == 0);
  const std::size_t classifiers = vote_shares.size() / num_classes;
  std::array<std::uint32_t, kMaxClasses> confirmed{};
  std::array<std::uint32_t, kMaxClasses> predicted{};
  for (std::size_t c = 0; c < num_classes; ++c) fused_proba[c] = 0;
  for (std::size_t j = 0; j < classifiers; ++j) {
    const P* row = vote_shares.data() + j * num_classes;
    std::size_t arg = 0;
    for (std::size_t c = 0; c < num_classes; ++c) {
      fused_proba[c] += row[c] / static_cast<P>(classifiers);
      if (row[c] > row[arg]) arg = c;
      if (row[c] >= P{1}) ++confirmed[c];
    }
    ++predicted[arg];
  }
  // Candidates: classes with the most confirmations (all classes if none is confirmed).
  std::uint32_t best_confirmed = 0;
  for (std::size_t c = 0; c < num_classes; ++c)
    best_confirmed = confirmed[c] > best_confirmed ? confirmed[c] : best_confirmed;
  std::array<bool, kMaxClasses> candidate{};
  for (std::size_t c = 0; c < num_classes; ++c) candidate[c] = confirmed[c] == best_confirmed;
  // Among the candidates, the most predicted.
  std::uint32_t best_predicted = 0;
  for (std::size_t c = 0; c < num_classes; ++c) {
    if (candidate[c] && predicted[c] > best_predicted) best_predicted = predicted[c];
  }
  std::size_t tied = 0;
  std::array<std::size_t, kMaxClasses> tied_classes{};
  for (std::size_t c = 0; c < num_classes; ++c) {
    if (candidate[c] && predicted[c] == best_predicted) tied_classes[tied++] = c;
  }
  if (tied == 1) return static_cast<std::int32_t>(tied_classes[0]);
  return static_cast<std::int32_t>(tied_classes[rng.UniformIndex(tied)]);
}

}  // namespace underfoot::models
