// The impact pad's random forest with its memory function on a microcontroller (issue 7,
// docs/mcu.md): each impact's 81 features (computed on the host, from input.h, which stands in for
// the feature extraction) -> the exported forest in the compact layout (float, or int16 fixed
// point) -> vote shares -> the memory function. Heap-free; each impact is printed over semihosting
// in the line format of docs/mcu.md. UNDERFOOT_FW_EMPTY=1 builds the size baseline.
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

fw::StaticState<m::State> g_state;  // static RAM, no heap
constexpr auto kForest = m::Forest();

}  // namespace

namespace {
// A template, so that only the branch of the exported scalar type is compiled.
template <class Scalar>
std::int32_t Predict(const float* features, double* proba) {
  const std::span<double> out(proba, m::kNumClasses);
  if constexpr (std::is_same_v<Scalar, std::int16_t>) {
    std::array<std::int16_t, m::kDim> q{};
    for (std::size_t j = 0; j < m::kDim; ++j)
      q[j] = underfoot::models::QuantiseForestFeature(features[j], m::kQuantOffset[j], m::kQuantScale[j]);
    return underfoot::models::CompactForestPredictProba<Scalar, double>(kForest, q, out);
  } else {
    return underfoot::models::CompactForestPredictProba<Scalar, double>(kForest,
                                                                        std::span<const float>(features, m::kDim), out);
  }
}
}  // namespace

/// One prediction on a feature vector (extern "C", not inlined: counted per call in docs/mcu.md).
extern "C" __attribute__((noinline)) std::int32_t underfoot_impact_pad_predict(const float* features, double* proba) {
  return Predict<m::Scalar>(features, proba);
}

int main() {
  if (const auto ok = underfoot::models::ValidateCompactForest(kForest); !ok) return fw::Refuse(ok.error().message);
  const auto memory = underfoot::models::MemoryFunction<m::kNumClasses>::Make(m::kNumClasses, m::kMemory);
  if (!memory) return fw::Refuse(memory.error().message);
  g_state.Construct();
  g_state->memory = *memory;
  if (!underfoot_fw_check_model()) return 3;
  std::array<double, m::kNumClasses> proba{}, smoothed{};
  for (std::size_t i = 0; i < underfoot_input::kImpacts; ++i) {
    const std::int32_t label = underfoot_impact_pad_predict(underfoot_input::kFeatures[i], proba.data());
    g_state->memory.Step(proba, smoothed);
    std::size_t best = 0;
    for (std::size_t c = 1; c < m::kNumClasses; ++c)
      if (smoothed[c] > smoothed[best]) best = c;
    fw::Write("impact ");
    fw::WriteUint(static_cast<std::uint32_t>(i + 1));
    fw::Write(" label ");
    fw::WriteInt(label);
    fw::Write(" memory ");
    fw::WriteUint(static_cast<std::uint32_t>(best));
    fw::WriteValues("p", std::span<const double>(proba));
    fw::WriteValues("m", std::span<const double>(smoothed));
    fw::Write("\n");
  }
  return fw::Finish(static_cast<std::uint32_t>(underfoot_input::kImpacts));
}

#else

int main() { return fw::ChecksumRows(underfoot_input::kFeatures); }

#endif
