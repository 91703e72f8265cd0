#pragma once
/// Fold assignment for cross-validation over groups of windows (docs/recipes.md, [evaluation]).
#include <cstddef>
#include <cstdint>
#include <vector>

namespace underfoot::eval {

/// Stratified k-fold over groups (partitions in protocol (a)): for each class, its groups in a
/// seeded random order are dealt round-robin to the folds, each class starting where the previous
/// one stopped so that fold sizes stay even. Returns the fold of each group.
std::vector<std::size_t> StratifiedGroupFolds(const std::vector<std::int32_t>& group_label, std::size_t folds,
                                              std::uint64_t seed);

/// Stratified k-fold by whole groups balanced by size (runs in protocol (b)): for each class, its
/// groups in a seeded random order, then stably by size, largest first, each go to the fold with
/// the fewest windows of that class so far (ties: the fewest windows of all classes, then the
/// lowest fold). Returns the fold of each group.
std::vector<std::size_t> BalancedGroupFolds(const std::vector<std::int32_t>& group_label,
                                            const std::vector<std::size_t>& group_size, std::size_t folds,
                                            std::uint64_t seed);

}  // namespace underfoot::eval
