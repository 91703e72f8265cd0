// Proves that the streaming steps allocate nothing: this binary replaces the global operator new
// and counts every allocation while the hot loops run.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <new>
#include <span>
#include <vector>

#include "underfoot/core/motor_kalman.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/features/energy_coefficient.hpp"
#include "underfoot/features/foot_force_descriptor_block.hpp"
#include "underfoot/models/fast_forest.hpp"
#include "underfoot/models/knn_filter.hpp"
#include "underfoot/models/surface_membership.hpp"
#include "underfoot/models/train/fast_forest_build.hpp"
#include "underfoot/models/train/knn_filter_build.hpp"
#include "underfoot/models/train/random_forest_train.hpp"
#include "underfoot/models/wheel_surface_model.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace {
std::atomic<std::size_t> g_allocations{0};
}  // namespace

// GCC 12 flags free() in a replaced operator delete as mismatched with operator new, although this
// very file's operator new allocates with malloc: a known false positive of the replacement idiom.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace underfoot::pipelines {
namespace {

TEST(ZeroAllocation, CounterSeesAllocations) {
  const std::size_t before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2U);  // the guard itself works
}

TEST(ZeroAllocation, RecognizerStepAllocatesNothing) {
  SimulatedWalkPlan plan;
  plan.train_strides = 20;
  plan.test_strides = 12;
  const auto rec = SimulateFootForceRecording(plan);
  const auto config = DefaultFootForceFeatures();
  const auto strides = ExtractFootForceStrides(rec, config);
  const auto model = TrainFootForceModel(
      strides, config, {features::kPublishedDescriptors.begin(), features::kPublishedDescriptors.end()});
  auto recognizer = std::make_unique<FootForceRecognizer>(model);
  std::size_t recognised = 0;
  const std::size_t before = g_allocations.load();
  for (const auto& trial : rec.trials) {
    recognizer->Reset();
    for (const auto& row : trial.rows) recognised += recognizer->Step(row.left, row.right).has_value();
  }
  EXPECT_EQ(g_allocations.load() - before, 0U);
  EXPECT_GT(recognised, 100U);
}

TEST(ZeroAllocation, SlidingWindowStepAllocatesNothing) {
  auto s = core::SlidingWindowStats<64>::Make({.window_length = 38}).value();
  const std::size_t before = g_allocations.load();
  for (int i = 0; i < 100000; ++i) s.Step(i % 1024);
  EXPECT_EQ(g_allocations.load() - before, 0U);
  EXPECT_GT(s.Sum(), 0.0);
}

// Issue 26's fast paths: FastForest single row and batch, KNearestFiltered, FootForceDescriptorBlock.
TEST(ZeroAllocation, FastForestFilteredKnnAndDescriptorBlockAllocateNothing) {
  std::vector<double> x;
  std::vector<std::int32_t> y;
  for (int r = 0; r < 300; ++r) {
    y.push_back(r % 3);
    for (int j = 0; j < 8; ++j) x.push_back(static_cast<double>((r * 37 + j * 11) % 97) * 0.1 + (r % 3));
  }
  const auto forest = models::train::TrainRandomForest(x, 300, 8, y, 3, {.num_trees = 10});
  const auto fast = models::train::BuildFastForest(forest.View());
  const models::KnnModelView knn{x, y, 8, 3};
  const auto filter = models::train::BuildKnnFilter(knn).value();
  auto block = features::FootForceDescriptorBlock<64>::Make({.window_length = 38}).value();
  std::vector<std::int32_t> adc(5000);
  for (std::size_t i = 0; i < adc.size(); ++i) adc[i] = static_cast<std::int32_t>((i * 7) % 1024);
  std::vector<double> rms(adc.size()), mav(adc.size()), var(adc.size()), wl(adc.size()), batch(300 * 3);
  std::array<double, 3> p{};
  std::int64_t labels = 0;
  const std::size_t before = g_allocations.load();
  for (int r = 0; r < 300; ++r) {
    const std::span<const double> row(x.data() + r * 8, 8);
    labels += models::FastForestPredictProba(fast.View(), row, p);
    labels += models::KnnPredictProbaFiltered(knn, filter.View(), 3, row, p);
  }
  models::FastForestPredictProbaBatch(fast.View(), x, 300, batch);
  block.StepBlock(adc, {rms, mav, var, wl});
  EXPECT_EQ(g_allocations.load() - before, 0U);
  EXPECT_GT(labels, 0);
  EXPECT_GT(wl.back(), 0.0);
}

TEST(ZeroAllocation, WheelEnergyStepsAllocateNothing) {
  const auto kalman = core::MotorKalmanFilter<float>::Make({}).value();
  auto energy = features::EnergyCoefficientStream<float, 3, 64>::Make({.window_length = 30}).value();
  const std::array<models::HarmonicSurfaceModel, 2> surfaces = {
      models::HarmonicSurfaceModel{.amplitude = {1.0, 0.1, 0.02}},
      models::HarmonicSurfaceModel{.amplitude = {1.5, 0.1, 0.02}}};
  const std::array<double, 2> sigmas = {0.1, 0.1};
  auto classifier =
      models::SurfaceMembershipClassifier<models::HarmonicSurfaceModel, 4>::Make(surfaces, sigmas, {.alpha = 0.2})
          .value();
  std::array<core::MotorKalmanState<float>, 3> motors{};
  std::array<double, 2> memory{};
  std::int32_t labels = 0;
  const std::size_t before = g_allocations.load();
  for (int k = 0; k < 10000; ++k) {
    std::array<float, 3> current{}, speed{};
    for (std::size_t i = 0; i < 3; ++i) {
      const auto e = kalman.Step(motors[i], 0.2f + 0.01f * static_cast<float>(i), 20.0f, k < 5000 ? 20.0f : 25.0f);
      current[i] = e.current;
      speed[i] = e.speed;
    }
    const double ke = energy.Step(current, speed);
    labels += classifier.Step(ke, 30.0, memory);
  }
  EXPECT_EQ(g_allocations.load() - before, 0U);
  EXPECT_GE(labels, 0);
}

}  // namespace
}  // namespace underfoot::pipelines
