// A recipe model on a microcontroller (issue 21, docs/mcu.md "Recipe models"): every sample of
// input.h (several streams at their own rates, in time order, as the robot's buses deliver them)
// -> the recipe front end (clock, interpolation, gaps, derived channels, windows, descriptors, in
// double) -> the view's classifier -> the smoothing; one line per window, in the format of
// `underfoot export --host-out`. UNDERFOOT_FW_EMPTY=1 builds the size baseline.
#include <cstdint>

#include "firmware_entry.hpp"
#include "firmware_io.hpp"
#include "input.h"
#include "model.h"
#include "platform.hpp"

namespace fw = underfoot::fw;
namespace m = underfoot_model;
namespace in = underfoot_input;

static_assert(in::kWidth == m::kWidth, "the input header was exported for another model");

#if !UNDERFOOT_FW_EMPTY

namespace {

fw::StaticState<m::State> g_state;
std::uint32_t g_windows = 0;

/// The classifier of the first view whose streams were valid over the window, then the smoothing.
void OnWindow(const underfoot::features::RecipeWindow& w) {
  if (w.valid_streams == 0) return;  // no view can classify it (counted by the front end)
  std::size_t view = m::kNumViews;
  for (std::size_t v = 0; v < m::kNumViews; ++v) {
    if ((w.valid_streams & m::kViewStreams[v]) == m::kViewStreams[v]) {
      view = v;
      break;
    }
  }
  if (view == m::kNumViews) return;
  double x[m::kNumFeatures];
  double p[m::kNumClasses], s[m::kNumClasses];
  const std::int32_t label = underfoot_recipe_classify(view, w.features.data(), x, p, s);
  std::int32_t smoothed = 0;
  for (std::size_t c = 1; c < m::kNumClasses; ++c) {
    if (s[c] > s[smoothed]) smoothed = static_cast<std::int32_t>(c);
  }
  ++g_windows;
  fw::Write("window ");
  fw::WriteUint(w.index);
  fw::Write(" view ");
  fw::WriteUint(static_cast<std::uint32_t>(view));
  fw::Write(" label ");
  fw::WriteInt(label);
  fw::Write(" smoothed ");
  fw::WriteInt(smoothed);
  fw::WriteValues("p", std::span<const double>(p, m::kNumClasses));
  fw::WriteValues("s", std::span<const double>(s, m::kNumClasses));
  fw::Write("\n");
}

}  // namespace

/// One window's classification: the view's features gathered from every feature (x is scratch of
/// kNumFeatures values), its probabilities into p, and the smoothed ones into s; returns the
/// classifier's label (the argmax of p, but for a fused vote, whose rule can choose another).
extern "C" __attribute__((noinline)) std::int32_t underfoot_recipe_classify(std::size_t view, const double* features,
                                                                            double* x, double* p, double* s) {
  const std::uint16_t* columns = m::kViewColumns[view];
  for (std::size_t j = 0; j < m::kViewDims[view]; ++j) x[j] = features[columns[j]];
  const std::int32_t label = m::PredictView(view, x, p);
  if constexpr (m::kSmoothing == 1) {
    g_state->ema.Step(std::span<const double>(p, m::kNumClasses), std::span<double>(s, m::kNumClasses));
  } else if constexpr (m::kSmoothing == 2) {
    g_state->hmm.Step(std::span<const double>(p, m::kNumClasses), std::span<double>(s, m::kNumClasses));
  } else {
    for (std::size_t c = 0; c < m::kNumClasses; ++c) s[c] = p[c];
  }
  return label;
}

/// One sample of one stream into the front end (windows it completes are classified and printed).
extern "C" __attribute__((noinline)) void underfoot_recipe_push(std::uint8_t stream, double time_s,
                                                                const double* values) {
  (void)g_state->front_end.Step(m::kFrontEnd, stream, time_s, values, OnWindow);
}

int main() {
  m::State& state = g_state.Construct();
  if (!underfoot_fw_check_model()) return 3;
  state.front_end.Start();
  if constexpr (m::kSmoothing == 1) {
    const auto e = underfoot::models::EmaSmoother<m::kNumClasses>::Make(m::kNumClasses, {.alpha = m::kAlpha});
    if (!e) return fw::Refuse(e.error().message);
    state.ema = *e;
  } else if constexpr (m::kSmoothing == 2) {
    const auto f = underfoot::models::HmmForwardFilter<m::kNumClasses>::Make(
        m::kPriors, {.switch_probability = m::kSwitchProbability});
    if (!f) return fw::Refuse(f.error().message);
    state.hmm = *f;
  }
  for (std::size_t s = 0; s < m::kNumStreams; ++s) {
    if (in::kMissing[s]) state.front_end.EndStream(m::kFrontEnd, s, OnWindow);
  }
  for (const auto& sample : in::kSamples) underfoot_recipe_push(sample.stream, sample.time_s, sample.values);
  state.front_end.Finish(m::kFrontEnd, OnWindow);
  return fw::Finish(g_windows);
}

#else

int main() {
  float sum = 0.0F;
  for (const auto& sample : in::kSamples) {
    sum += static_cast<float>(sample.time_s);
    for (const double v : sample.values) sum += static_cast<float>(v);
  }
  fw::Write("checksum ");
  fw::WriteHexFloat(sum);
  fw::Write("\n");
  return fw::Finish(0);
}

#endif
