#pragma once
/// A random forest compiled to C++ code (issue 26, docs/models.md "Forest as code"): every tree a nest
/// of if/else on constants, as emlearn generates, written for the compiler and the core to run fast:
///
/// - Decisions on the float32 bits of the query as integers. Every threshold t of an Underfoot forest
///   is a float32 value (BuildFastForest's precondition, checked here too); for t >= 0 the decision
///   x <= t is the signed comparison bits(x) <= bits(t), for t < 0 the unsigned one bits(x) >= bits(t),
///   for every float x but a NaN with its sign bit set (a -0.0 threshold is written as +0.0, which
///   decides alike). The generated entry points give every NaN of the query the bits of +NaN first,
///   which goes right on every node, as x <= t does. So a node is one compare of a memory operand with
///   an immediate and one branch, where a float compare needs the threshold loaded from a constant
///   pool.
/// - Double queries are rounded to float32 towards +infinity first: for a float32 t, x <= t exactly
///   when that rounding of x is <= t, so the decisions are the double forest's.
/// - The votes are counted in 16-bit lanes of a few 64-bit locals (four classes to a local), one
///   add of a constant a tree, instead of an increment in memory that waits for the previous one.
///
/// The generated header declares, in namespace `name`, kDim, kClasses, kTrees and
///   int Predict(const float* x); int Predict(const double* x);
///   template <class P> int PredictProba(const float* x, P* proba);  (and const double* x)
/// Predict gives ForestPredictProba's label (the hard vote, a tie to the smaller class), PredictProba
/// also its probabilities, bit for bit (votes / num_trees in P): on double queries those of the
/// double forest, on float queries those of its float32 copy (ForestViewF32). No allocation.
#include <string>
#include <string_view>

#include "underfoot/models/random_forest.hpp"

namespace underfoot::models::train {

/// The C++ source of `forest` (ValidateForest must have passed) in namespace `name` (a C++
/// identifier). Throws std::invalid_argument, naming the tree and node, if a threshold is not a
/// float32 value, or if the forest has more than 65535 trees (the 16-bit vote lanes) or a tree deeper than 256.
std::string ForestCode(const ForestView& forest, std::string_view name);

}  // namespace underfoot::models::train
