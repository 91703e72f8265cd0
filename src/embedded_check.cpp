// Instantiates the heap-free templates with -fno-exceptions -fno-rtti so that a host build already
// catches anything that would not build for the microcontroller.
#include "underfoot/core/least_squares.hpp"
#include "underfoot/core/motor_kalman.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/core/small_matrix.hpp"
#include "underfoot/core/stride_segmenter.hpp"
#include "underfoot/features/compact_stride_features.hpp"
#include "underfoot/features/energy_coefficient.hpp"
#include "underfoot/features/recipe_front_end.hpp"
#include "underfoot/features/stride_features.hpp"
#include "underfoot/features/wheel_energy_front_end.hpp"
#include "underfoot/features/window_descriptors.hpp"
#include "underfoot/models/compact_forest.hpp"
#include "underfoot/models/descriptor_fusion.hpp"
#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/gaussian_nb.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/random_forest.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/svm_rbf.hpp"
#include "underfoot/models/temporal_smoothing.hpp"
#include "underfoot/models/wheel_surface_model.hpp"

namespace underfoot {
template class core::SlidingWindowStats<64>;
template class core::SlidingWindowStats<64, std::int32_t>;
template class features::StrideFeatureExtractor<64, 160, 32>;
template class features::CompactStrideFeatureExtractor<float>;
template std::int32_t models::SvmRbfPredictProba<float, float>(const models::SvmRbfView<float>&, std::span<const float>,
                                                               std::span<float>);
template core::Expected<models::SvmRbfView<float>> models::ValidateSvmRbf<float>(const models::SvmRbfView<float>&);
template class features::WheelEnergyFrontEndCore<float>;
template class features::WheelEnergyLiveSampler<float>;
template std::int32_t models::CompactForestPredictProba<float, float>(const models::CompactForestView<float>&,
                                                                      std::span<const float>, std::span<float>);
template std::int32_t models::CompactForestPredictProba<std::int16_t, double>(
    const models::CompactForestView<std::int16_t>&, std::span<const std::int16_t>, std::span<double>);
template core::Expected<models::CompactForestView<float>> models::ValidateCompactForest<float>(
    const models::CompactForestView<float>&);
template core::Expected<models::CompactForestView<std::int16_t>> models::ValidateCompactForest<std::int16_t>(
    const models::CompactForestView<std::int16_t>&);
template class features::WindowStream<float, 256>;
template class features::MultiWindowStream<float, 6, 256>;
template core::Expected<std::size_t> features::ComputeWindowStats<float>(std::span<const float>,
                                                                         std::span<const features::WindowStat>,
                                                                         std::span<float>);
template core::Expected<std::size_t> features::ComputeWindowStats<float>(std::span<const float>,
                                                                         std::span<const features::WindowStat>,
                                                                         std::span<float>,
                                                                         const features::SpectralConfig&,
                                                                         std::span<features::Complex<float>>);
template core::Expected<std::size_t> features::BandEnergies<float>(std::span<const float>,
                                                                   const features::SpectralConfig&,
                                                                   std::span<const features::FrequencyBand>,
                                                                   std::span<float>,
                                                                   std::span<features::Complex<float>>);
template core::Expected<std::size_t> features::ComputeWindowStats<float>(std::span<const float>,
                                                                         std::span<const features::WindowStat>,
                                                                         std::span<float>,
                                                                         const features::SpectralConfig&,
                                                                         features::SpectralScratch<float>&);
template core::Expected<std::size_t> features::BandEnergies<float>(std::span<const float>,
                                                                   const features::SpectralConfig&,
                                                                   std::span<const features::FrequencyBand>,
                                                                   std::span<float>, features::SpectralScratch<float>&);
template core::Expected<std::size_t> features::PowerSpectrum<float>(std::span<const float>,
                                                                    const features::SpectralConfig&, std::span<float>,
                                                                    std::span<features::Complex<float>>);
template core::Expected<float> features::SpectralCentroid<float>(std::span<const float>,
                                                                 const features::SpectralConfig&,
                                                                 std::span<features::Complex<float>>);
template core::Expected<std::size_t> features::ComplexFft<float>(std::span<features::Complex<float>>,
                                                                 std::span<features::Complex<float>>);
template core::Expected<float> features::PearsonCorrelation<float>(std::span<const float>, std::span<const float>);
template core::Expected<std::size_t> features::ComputeWindowStatsOfWindows<float>(std::span<const float>,
                                                                                  const features::WindowGrid&,
                                                                                  std::span<const features::WindowStat>,
                                                                                  std::span<float>, std::size_t*);
template core::Expected<float> features::Skewness<float>(std::span<const float>);
template core::Expected<float> features::HjorthComplexity<float>(std::span<const float>);
template std::int32_t models::KnnPredictProba<float>(const models::KnnModelViewF32&, std::size_t,
                                                     std::span<const float>, std::span<double>);
template std::int32_t models::KnnPredictProba<double>(const models::KnnModelView&, std::size_t, std::span<const double>,
                                                      std::span<double>);
template std::int32_t models::ForestPredictProba<float>(const models::ForestViewF32&, std::span<const float>,
                                                        std::span<double>);
template std::int32_t models::ForestPredictProba<double>(const models::ForestView&, std::span<const double>,
                                                         std::span<double>);
template core::Expected<models::ForestViewF32> models::ValidateForest<float>(const models::ForestViewF32&);
template std::int32_t models::FastForestPredictProba<double>(const models::FastForestView&, std::span<const double>,
                                                             std::span<double>);
template std::int32_t models::FastForestPredictProba<float>(const models::FastForestView&, std::span<const float>,
                                                            std::span<float>);
template core::Expected<models::ForestView> models::ValidateForest<double>(const models::ForestView&);
template std::int32_t models::GaussianNbPredictProba<float>(const models::GaussianNbViewF32&, std::span<const float>,
                                                            std::span<double>);
template std::int32_t models::GaussianNbPredictProba<double>(const models::GaussianNbView&, std::span<const double>,
                                                             std::span<double>);
template core::Expected<models::GaussianNbViewF32> models::ValidateGaussianNb<float>(const models::GaussianNbViewF32&);
template core::Expected<models::GaussianNbView> models::ValidateGaussianNb<double>(const models::GaussianNbView&);
template class models::EmaSmoother<16>;
template class models::HmmForwardFilter<16>;
// Wheel energy (issue 5): the per-motor Kalman filter in float (Cortex-M4F) and double, the energy
// coefficient, surface models and their fits, the membership classifier.
template core::Matrix<float, 4, 4> core::MatrixExponential<float, 4>(const core::Matrix<float, 4, 4>&);
template class core::MotorKalmanFilter<float>;
template class core::MotorKalmanFilter<double>;
template class core::GivensLeastSquares<11>;
template class features::EnergyCoefficientStream<float, 4, 64>;
template core::Expected<double> features::EnergyCoefficient<float>(std::span<const float>, std::span<const float>,
                                                                   const features::EnergyCoefficientConfig&);
template class models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 8>;
template class models::SurfaceMembershipClassifier<models::PolynomialSurfaceModel, 8>;
template core::Expected<double> models::MeanAbsolutePercentageError<models::HarmonicSurfaceModel>(
    const models::HarmonicSurfaceModel&, std::span<const double>, std::span<const double>);
template core::Expected<double> models::DirectionalResidualStd<models::HarmonicSurfaceModel>(
    const models::HarmonicSurfaceModel&, std::span<const double>, std::span<const double>, models::ResidualSpread);

// The non-template wheel-energy functions: their addresses make the cross compiler generate them.
struct WheelEnergyFunctions {
  decltype(&models::FitHarmonicSurfaceModel) fit_harmonic;
  decltype(&models::FitPolynomialSurfaceModel) fit_polynomial;
  decltype(&models::FitDctSurfaceModel) fit_dct;
  decltype(&core::DiscretiseMotorModel) discretise_motor;
  decltype(&features::MotionDirectionDegrees) motion_direction;
};
extern const WheelEnergyFunctions kWheelEnergyFunctions;
const WheelEnergyFunctions kWheelEnergyFunctions = {&models::FitHarmonicSurfaceModel,
                                                    &models::FitPolynomialSurfaceModel, &models::FitDctSurfaceModel,
                                                    &core::DiscretiseMotorModel, &features::MotionDirectionDegrees};
// The recipe front end (issue 21) at the BorealTC model's capacities, and its member templates.
using EmbeddedRecipeFrontEnd = features::RecipeFrontEnd<2, 6, 16, 64, 170, 256, 138, 8, 8>;
template class features::RecipeFrontEnd<2, 6, 16, 64, 170, 256, 138, 8, 8>;
std::uint32_t RecipeFrontEndEmbeddedCheck(EmbeddedRecipeFrontEnd& front_end, const features::RecipeFrontEndSpec& spec,
                                          const double* values);
std::uint32_t RecipeFrontEndEmbeddedCheck(EmbeddedRecipeFrontEnd& front_end, const features::RecipeFrontEndSpec& spec,
                                          const double* values) {
  std::uint32_t windows = 0;
  const auto count = [&windows](const features::RecipeWindow& w) { windows += w.valid_streams != 0 ? 1U : 0U; };
  (void)front_end.Step(spec, 0, 0.0, values, count);
  front_end.EndStream(spec, 1, count);
  front_end.Finish(spec, count);
  return windows;
}
}  // namespace underfoot
