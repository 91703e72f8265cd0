// A bare random forest on a microcontroller (issue 7, docs/mcu.md): the size comparison with
// emlearn's published figure (10 trees of depth 10 on 60 features). Each row of input.h -> the
// exported forest (float or int16) -> the vote shares, printed in the impact line format without
// the memory. UNDERFOOT_FW_EMPTY=1 builds the size baseline.
#include <array>
#include <cstdint>
#include <span>
#include <type_traits>

#include "firmware_entry.hpp"
#include "firmware_io.hpp"
#include "input.h"
#include "model.h"
#include "platform.hpp"

namespace fw = underfoot::fw;
namespace m = underfoot_model;

#if !UNDERFOOT_FW_EMPTY

namespace {
constexpr auto kForest = m::Forest();
}  // namespace

namespace {
// A template, so that only the branch of the exported scalar type is compiled.
template <class Scalar>
std::int32_t Predict(const float* features, float* proba) {
  const std::span<float> out(proba, m::kNumClasses);
  if constexpr (std::is_same_v<Scalar, std::int16_t>) {
    std::array<std::int16_t, m::kDim> q{};
    for (std::size_t j = 0; j < m::kDim; ++j)
      q[j] = underfoot::models::QuantiseForestFeature(features[j], m::kQuantOffset[j], m::kQuantScale[j]);
    return underfoot::models::CompactForestPredictProba<Scalar, float>(kForest, q, out);
  } else {
    return underfoot::models::CompactForestPredictProba<Scalar, float>(kForest,
                                                                       std::span<const float>(features, m::kDim), out);
  }
}
}  // namespace

extern "C" __attribute__((noinline)) std::int32_t underfoot_forest_predict(const float* features, float* proba) {
  return Predict<m::Scalar>(features, proba);
}

int main() {
  if (const auto ok = underfoot::models::ValidateCompactForest(kForest); !ok) return fw::Refuse(ok.error().message);
  if (!underfoot_fw_check_model()) return 3;
  return fw::ClassifyRows<m::kNumClasses>(underfoot_input::kFeatures, underfoot_forest_predict);
}

#else

int main() { return fw::ChecksumRows(underfoot_input::kFeatures); }

#endif
