// Bare-metal Cortex-M4F example of the foot-force recognizer: the same heap-free code as the host
// (sliding windows, stride segmentation, descriptor curves, k = 1 against one reference pattern per
// surface, fused vote). The kNN runs in float32, the Cortex-M4F's hardware precision. Samples come from read_adc(); on a board these are the two ADC channels
// read every 50 ms. Reference patterns would come from a trained model exported as a header
// (issue 7); here they are placeholders so the image links and its size can be measured.
#include <array>
#include <cstdint>

#include "underfoot/features/stride_features.hpp"
#include "underfoot/models/descriptor_fusion.hpp"
#include "underfoot/models/knn.hpp"

namespace {

using namespace underfoot;  // NOLINT(google-build-using-namespace)

constexpr std::size_t kClasses = 5;
constexpr std::size_t kDim = 40;  // 20 points x 2 feet

// Placeholder references (all zero) in static memory; a real build includes the exported model.
constexpr std::array<float, kClasses * kDim> kReferences{};
constexpr std::array<std::int32_t, kClasses> kLabels = {0, 1, 2, 3, 4};

using Extractor = features::StrideFeatureExtractor<64, 160, 32>;
Extractor g_extractor;  // ~13 KiB of static state, no heap

volatile std::uint32_t g_adc_left = 0;
volatile std::uint32_t g_adc_right = 0;
volatile std::int32_t g_label = -1;

std::int32_t ReadAdc(volatile std::uint32_t& reg) { return static_cast<std::int32_t>(reg & 0x3FFU); }

}  // namespace

int main() {
  features::StrideFeatureConfig config;
  config.window_length = 38;
  config.points = 20;
  config.segmenter.min_stride_samples = 38;
  config.segmenter.max_stride_samples = 152;
  auto made = Extractor::Make(config);
  if (!made) return 1;
  g_extractor = made.value();
  const models::KnnModelViewF32 view{kReferences, kLabels, kDim, kClasses};
  std::array<float, kDim> x{};
  core::SplitMix64 rng(1);
  std::array<double, 4 * kClasses> votes{};
  std::array<double, kClasses> proba{};
  for (;;) {
    if (g_extractor.Step(ReadAdc(g_adc_left), ReadAdc(g_adc_right)) != core::StrideEvent::kStrideAccepted) continue;
    for (std::size_t i = 0; i < features::kPublishedDescriptors.size(); ++i) {
      const auto f = g_extractor.Features(features::kPublishedDescriptors[i]);
      for (std::size_t j = 0; j < kDim; ++j) x[j] = static_cast<float>(f[j]);
      models::KnnPredictProba(view, 1, x, std::span<double>(votes.data() + i * kClasses, kClasses));
    }
    g_label = models::FuseDescriptorVotes(votes, kClasses, rng, proba);
  }
}
