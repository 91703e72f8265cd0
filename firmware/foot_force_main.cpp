// Foot-force recognition on a microcontroller (issue 7, docs/mcu.md): the ADC's (left, right)
// counts -> stride segmentation -> the four descriptors' curves sampled at d points -> k = 1 against
// one exported reference pattern per surface and descriptor -> the fused vote, all heap-free and in
// float (the Cortex-M4F's FPU precision). The samples come from a buffer that stands in for the
// ADC (input.h, written by `underfoot export --input`); each recognised stride is printed over
// semihosting in the line format of docs/mcu.md, which the host's output shares.
// UNDERFOOT_FW_EMPTY=1 builds the same image without the recognition (the size baseline).
#include <array>
#include <cstdint>
#include <span>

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

// The configuration, checked and converted at compile time: no double arithmetic on the target.
constexpr auto kSettings = m::Extractor::Check(m::kFeatures);
static_assert(kSettings.has_value(), "the exported stride configuration does not fit the extractor");

}  // namespace

/// One ADC sample of both feet (extern "C", not inlined: the instruction counts of docs/mcu.md
/// are taken per call). Returns true when a steady stride ended.
extern "C" __attribute__((noinline)) bool underfoot_foot_force_step(std::uint16_t left, std::uint16_t right) {
  return g_state->extractor.Step(left, right) == underfoot::core::StrideEvent::kStrideAccepted;
}

/// The recognition of the stride that just ended: writes the fused vote shares, returns the label.
extern "C" __attribute__((noinline)) std::int32_t underfoot_foot_force_recognize(float* proba) {
  std::array<float, m::kDim> x{};
  std::array<float, m::kNumDescriptors * m::kNumClasses> votes{};
  for (std::size_t d = 0; d < m::kNumDescriptors; ++d) {
    g_state->extractor.Features(m::kDescriptors[d], x);
    const underfoot::models::KnnModelViewF32 view{
        std::span<const float>(m::kReferences + d * m::kNumClasses * m::kDim, m::kNumClasses * m::kDim),
        std::span<const std::int32_t>(m::kLabels + d * m::kNumClasses, m::kNumClasses), m::kDim, m::kNumClasses};
    underfoot::models::KnnPredictProba<float, float>(
        view, 1, x, std::span<float>(votes.data() + d * m::kNumClasses, m::kNumClasses));
  }
  return underfoot::models::FuseDescriptorVotes<float>(votes, m::kNumClasses, g_state->rng,
                                                       std::span<float>(proba, m::kNumClasses));
}

int main() {
  g_state.Construct();
  g_state->extractor.Start(*kSettings);
  if (!underfoot_fw_check_model()) return 3;
  std::array<float, m::kNumClasses> proba{};
  std::uint32_t strides = 0;
  for (std::size_t i = 0; i < underfoot_input::kSamples; ++i) {
    if (!underfoot_foot_force_step(underfoot_input::kAdc[i][0], underfoot_input::kAdc[i][1])) continue;
    const std::int32_t label = underfoot_foot_force_recognize(proba.data());
    fw::Write("stride ");
    fw::WriteUint(++strides);
    fw::Write(" sample ");
    fw::WriteUint(static_cast<std::uint32_t>(i));
    fw::Write(" label ");
    fw::WriteInt(label);
    fw::WriteValues("p", std::span<const float>(proba));
    fw::Write("\n");
  }
  return fw::Finish(strides);
}

#else

int main() {
  // Reads the same buffer (so the baseline holds it too) and prints a checksum.
  std::uint32_t sum = 0;
  for (std::size_t i = 0; i < underfoot_input::kSamples; ++i)
    sum = sum * 31U + underfoot_input::kAdc[i][0] + 7U * underfoot_input::kAdc[i][1];
  fw::Write("done 0\nchecksum ");
  fw::WriteUint(sum);
  fw::Write("\n");
  return 0;
}

#endif
