#include "underfoot/eval/folds.hpp"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "underfoot/core/random.hpp"

namespace underfoot::eval {
namespace {

/// Fisher-Yates with the project's seeded generator.
void Shuffle(std::vector<std::size_t>& v, core::SplitMix64& rng) {
  for (std::size_t i = v.size(); i > 1; --i) {
    const std::size_t j = rng.UniformIndex(i);
    std::swap(v[i - 1], v[j]);
  }
}

std::vector<std::vector<std::size_t>> ByClass(const std::vector<std::int32_t>& label) {
  std::int32_t top = -1;
  for (const auto l : label) {
    if (l < 0) throw std::invalid_argument("fold assignment: a group has no class (label < 0)");
    top = std::max(top, l);
  }
  std::vector<std::vector<std::size_t>> out(static_cast<std::size_t>(top + 1));
  for (std::size_t g = 0; g < label.size(); ++g) out[static_cast<std::size_t>(label[g])].push_back(g);
  return out;
}

}  // namespace

std::vector<std::size_t> StratifiedGroupFolds(const std::vector<std::int32_t>& group_label, std::size_t folds,
                                              std::uint64_t seed) {
  if (folds < 2) throw std::invalid_argument("fold assignment: folds must be >= 2");
  core::SplitMix64 rng(seed);
  std::vector<std::size_t> fold(group_label.size(), 0);
  std::size_t next = 0;
  for (auto& members : ByClass(group_label)) {
    Shuffle(members, rng);
    for (const std::size_t g : members) {
      fold[g] = next;
      next = (next + 1) % folds;
    }
  }
  return fold;
}

std::vector<std::size_t> BalancedGroupFolds(const std::vector<std::int32_t>& group_label,
                                            const std::vector<std::size_t>& group_size, std::size_t folds,
                                            std::uint64_t seed) {
  if (folds < 2) throw std::invalid_argument("fold assignment: folds must be >= 2");
  if (group_size.size() != group_label.size()) throw std::invalid_argument("fold assignment: one size per group");
  core::SplitMix64 rng(seed);
  std::vector<std::size_t> fold(group_label.size(), 0);
  std::vector<std::size_t> load(folds, 0);
  for (auto& members : ByClass(group_label)) {
    Shuffle(members, rng);
    std::stable_sort(members.begin(), members.end(),
                     [&](std::size_t a, std::size_t b) { return group_size[a] > group_size[b]; });
    std::vector<std::size_t> class_load(folds, 0);
    for (const std::size_t g : members) {
      std::size_t best = 0;
      for (std::size_t f = 1; f < folds; ++f) {
        if (class_load[f] < class_load[best] || (class_load[f] == class_load[best] && load[f] < load[best])) best = f;
      }
      fold[g] = best;
      class_load[best] += group_size[g];
      load[best] += group_size[g];
    }
  }
  return fold;
}

}  // namespace underfoot::eval
