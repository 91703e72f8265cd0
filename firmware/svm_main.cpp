// An RBF SVM with Platt probabilities on a microcontroller (issue 7, docs/mcu.md): the
// skin-vibration texture SVM exported from a classifier file. Each row of input.h (the descriptors
// of one sliding record, computed on the host) -> the support vectors' kernels -> the one-vs-one
// decision values -> Platt sigmoids and pairwise coupling (models/svm_rbf.hpp), in float; printed
// in the row line format. UNDERFOOT_FW_EMPTY=1 builds the size baseline.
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
constexpr auto kSvm = m::Svm();
}  // namespace

extern "C" __attribute__((noinline)) std::int32_t underfoot_svm_predict(const float* features, float* proba) {
  return underfoot::models::SvmRbfPredictProba<float, float>(kSvm, std::span<const float>(features, m::kDim),
                                                             std::span<float>(proba, m::kNumClasses));
}

int main() {
  if (const auto ok = underfoot::models::ValidateSvmRbf(kSvm); !ok) return fw::Refuse(ok.error().message);
  if (!underfoot_fw_check_model()) return 3;
  return fw::ClassifyRows<m::kNumClasses>(underfoot_input::kFeatures, underfoot_svm_predict);
}

#else

int main() { return fw::ChecksumRows(underfoot_input::kFeatures); }

#endif
