// Instantiates the heap-free templates with -fno-exceptions -fno-rtti so that a host build already
// catches anything that would not build for the microcontroller.
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/core/stride_segmenter.hpp"
#include "underfoot/features/stride_features.hpp"
#include "underfoot/models/descriptor_fusion.hpp"
#include "underfoot/models/knn.hpp"

namespace underfoot {
template class core::SlidingWindowStats<64>;
template class core::SlidingWindowStats<64, std::int32_t>;
template class features::StrideFeatureExtractor<64, 160, 32>;
template std::int32_t models::KnnPredictProba<float>(const models::KnnModelViewF32&, std::size_t,
                                                   std::span<const float>, std::span<double>);
template std::int32_t models::KnnPredictProba<double>(const models::KnnModelView&, std::size_t,
                                                    std::span<const double>, std::span<double>);
}  // namespace underfoot
