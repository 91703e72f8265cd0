#pragma once
/// JSON forms of the metrics, shared by every evaluation's result file.
#include <nlohmann/json.hpp>

#include "underfoot/eval/metrics.hpp"

namespace underfoot::eval {

/// The counts as rows of the true class, each a list over the predicted class.
nlohmann::json ConfusionJson(const ConfusionMatrix& m);

}  // namespace underfoot::eval
