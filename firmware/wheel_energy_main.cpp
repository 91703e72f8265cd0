// The wheel-energy classifier on a microcontroller (issue 7, docs/mcu.md): each frame's motor
// currents, speeds and set-points and the set velocity (from input.h, which stands in for the
// drive's readings) -> a Kalman filter per motor -> the energy coefficient K_e and the direction
// -> the live rules (sessions, rest, start-up) -> the Gaussian membership of each exported surface
// model with its memory. Heap-free, the filters in float; each used sample is printed over
// semihosting in the line format of docs/mcu.md. UNDERFOOT_FW_EMPTY=1 builds the size baseline.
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

}  // namespace

/// One frame (extern "C", not inlined: counted per call in docs/mcu.md). Returns the membership
/// label of a used sample (memberships in m), or -1 for a frame that is not used.
extern "C" __attribute__((noinline)) std::int32_t underfoot_wheel_energy_step(const float* v, double* memberships) {
  const auto f = underfoot::features::WheelEnergyFrameFromRow<float>(v);
  const auto s = g_state->sampler.Step(static_cast<double>(v[0]), f);
  if (s.fresh || s.at_rest) g_state->membership.Reset();
  if (!s.used) return -1;
  return g_state->membership.Step(s.energy.ke, s.energy.alpha_deg, std::span<double>(memberships, m::kNumClasses));
}

int main() {
  const auto sampler = m::Sampler::Make(m::kFrontEnd, m::kLive);
  const auto membership = m::Membership::Make(m::kSurfaces, m::kSigmas, {.alpha = m::kMemoryCoefficient});
  if (!sampler || !membership) return fw::Refuse(!sampler ? sampler.error().message : membership.error().message);
  g_state.Construct();
  g_state->sampler = *sampler;
  g_state->membership = *membership;
  if (!underfoot_fw_check_model()) return 3;
  std::array<double, m::kNumClasses> mm{};
  std::uint32_t used = 0;
  for (std::size_t i = 0; i < underfoot_input::kFrames; ++i) {
    const std::int32_t label = underfoot_wheel_energy_step(underfoot_input::kFrame[i], mm.data());
    if (label < 0) continue;
    ++used;
    fw::Write("sample ");
    fw::WriteUint(static_cast<std::uint32_t>(i));
    fw::Write(" label ");
    fw::WriteInt(label);
    fw::WriteValues("m", std::span<const double>(mm));
    fw::Write("\n");
  }
  return fw::Finish(used);
}

#else

int main() { return fw::ChecksumRows(underfoot_input::kFrame); }

#endif
