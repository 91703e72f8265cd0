#pragma once
// Checks an xgboost model blob before libxgboost sees it (docs/stream.md, "Model files").
//
// libxgboost 1.7 trusts its input: its UBJSON reader allocates whatever a length field says, and
// its predictor follows child indices without bounds checks. A model file's CRC-32 catches damage,
// but a file whose CRC was recomputed after a change (by a tool, or on purpose) would reach it.
// So the blob is read here first by a bounded UBJSON reader, and the model it holds must be the
// exact kind of model this library trains: a multi:softprob gbtree whose trees are trees.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>

namespace underfoot::models::train {

/// UBJSON (ubjson.org, Draft 12) bytes as JSON. Every length and count is checked against the bytes
/// that are left before anything is allocated, nesting is limited to `max_depth`, and typed
/// containers of types without a payload (Z, N, T, F) are refused, so the work and memory are
/// bounded by the input's size. Throws std::invalid_argument naming the byte offset and what was
/// expected (truncated input, unknown marker, trailing bytes, a length beyond the end).
nlohmann::json ReadUbjson(std::span<const std::uint8_t> bytes, std::size_t max_depth = 16);

/// Checks that `model` (an xgboost 1.7 model document, as XGBoosterSaveModelToBuffer writes it)
/// is what XgboostBooster::Train makes: learner with objective multi:softprob over `num_outputs`
/// classes, a gbtree of single trees whose tree_info names an output < num_outputs, no categorical
/// splits, and each tree a tree: every array of num_nodes entries, the nodes reachable from the root
/// each reached once through parent-child links that agree, both children or none, split features
/// < num_feature, finite split values and leaf weights. Throws std::invalid_argument naming the
/// field (`learner.gradient_booster.model.trees[3].left_children[5]: ...`).
void CheckXgboostModel(const nlohmann::json& model, std::size_t num_outputs);

}  // namespace underfoot::models::train
