// underfoot_bench: Google Benchmark suite for the foot-force hot paths.
//   * Per-sample cost of each published descriptor (Step + one ComputeDescriptor) and of all four
//     together, on a long stream of 10-bit ADC-like values, N = 38. Reported as ns/sample.
//   * The four together through FootForceDescriptorBlock (issue 26), blocks of 4096 samples.
//   * kNN single-query time: k = 3 over 750 rows x 40 dims, and k = 1 over 5 reference rows; k = 3
//     through KNearestFiltered (issue 26) in float64 and float32.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <random>
#include <vector>

#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/features/foot_force_descriptor_block.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/knn_filter.hpp"
#include "underfoot/models/train/knn_filter_build.hpp"

namespace {

using underfoot::features::ComputeDescriptor;
using underfoot::features::Descriptor;

constexpr std::size_t kWindow = 38;
constexpr std::size_t kStreamLength = std::size_t{1} << 20;
constexpr double kAdcMax = 1023.0;
constexpr std::size_t kDim = 40;
constexpr std::size_t kTrainRows = 750;
constexpr std::size_t kClasses = 5;
constexpr std::size_t kQueries = 1000;
using Stats = underfoot::core::SlidingWindowStats<64, std::int32_t>;  // the ADC-count path

// The fixed-seed standard engine (its output sequence is specified by the standard).
using Engine = std::mt19937_64;

double Uniform(Engine& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

std::size_t UniformIndex(Engine& rng, std::size_t n) { return static_cast<std::size_t>(rng() % n); }

/// Approximately normal noise: the sum of 4 uniforms, centred and scaled to unit variance.
double Noise(Engine& rng) {
  double s = 0.0;
  for (int i = 0; i < 4; ++i) s += Uniform(rng);
  return (s - 2.0) * std::sqrt(3.0);
}

/// Stance/swing cycles plus noise, rounded and clipped to 0..1023 like a 10-bit ADC.
const std::vector<std::int32_t>& AdcStream() {
  static const std::vector<std::int32_t> stream = [] {
    Engine rng(38);
    std::vector<std::int32_t> v(kStreamLength);
    for (std::size_t i = 0; i < v.size(); ++i) {
      const double phase = 2.0 * std::numbers::pi * static_cast<double>(i) / 95.0;
      const double stance = std::pow(std::fmax(std::sin(phase), 0.0), 1.5);
      const double x = std::round(40.0 + 600.0 * stance + 25.0 * Noise(rng));
      v[i] = static_cast<std::int32_t>(std::fmin(std::fmax(x, 0.0), kAdcMax));
    }
    return v;
  }();
  return stream;
}

void SetPerSampleCounter(benchmark::State& state) {
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * static_cast<std::int64_t>(kStreamLength));
  // An inverted rate: seconds per sample, printed with its unit (e.g. "13.5ns").
  state.counters["per_sample"] = benchmark::Counter(
      static_cast<double>(kStreamLength), benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

template <Descriptor kD>
void BmDescriptor(benchmark::State& state) {
  const std::vector<std::int32_t>& stream = AdcStream();
  for (auto _ : state) {
    Stats stats = Stats::Make({.window_length = kWindow}).value();
    for (const std::int32_t x : stream) {
      stats.Step(x);
      double v = ComputeDescriptor(stats, kD);
      benchmark::DoNotOptimize(v);
    }
  }
  SetPerSampleCounter(state);
}

void BmAllFourDescriptors(benchmark::State& state) {
  const std::vector<std::int32_t>& stream = AdcStream();
  for (auto _ : state) {
    Stats stats = Stats::Make({.window_length = kWindow}).value();
    for (const std::int32_t x : stream) {
      stats.Step(x);
      std::array<double, 4> v = {ComputeDescriptor(stats, Descriptor::kRms), ComputeDescriptor(stats, Descriptor::kMav),
                                 ComputeDescriptor(stats, Descriptor::kVar),
                                 ComputeDescriptor(stats, Descriptor::kWaveformLength)};
      benchmark::DoNotOptimize(v);
    }
  }
  SetPerSampleCounter(state);
}

// The same four descriptors through StepBlock, blocks of 4096 samples (an ADC DMA buffer).
void BmAllFourDescriptorsBlock(benchmark::State& state) {
  const std::vector<std::int32_t>& stream = AdcStream();
  constexpr std::size_t kBlock = 4096;
  std::vector<double> out(4 * kBlock);
  for (auto _ : state) {
    Stats stats = Stats::Make({.window_length = kWindow}).value();
    for (std::size_t start = 0; start < stream.size(); start += kBlock) {
      const std::size_t len = std::min(kBlock, stream.size() - start);
      double* o = out.data();
      stats.StepBlock(std::span<const std::int32_t>(stream.data() + start, len), [&o](const Stats::Sums& s) {
        o[0] = ComputeDescriptor(s, Descriptor::kRms);
        o[1] = ComputeDescriptor(s, Descriptor::kMav);
        o[2] = ComputeDescriptor(s, Descriptor::kVar);
        o[3] = ComputeDescriptor(s, Descriptor::kWaveformLength);
        o += 4;
      });
      benchmark::DoNotOptimize(out.data());
      benchmark::ClobberMemory();
    }
  }
  SetPerSampleCounter(state);
}

// The same four through FootForceDescriptorBlock: the same bits, in vectorised passes.
void BmAllFourDescriptorsKernel(benchmark::State& state) {
  const std::vector<std::int32_t>& stream = AdcStream();
  constexpr std::size_t kBlock = 4096;
  std::vector<double> rms(kBlock), mav(kBlock), var(kBlock), wl(kBlock);
  for (auto _ : state) {
    auto block = underfoot::features::FootForceDescriptorBlock<64>::Make({.window_length = kWindow}).value();
    for (std::size_t start = 0; start < stream.size(); start += kBlock) {
      const std::size_t len = std::min(kBlock, stream.size() - start);
      block.StepBlock(std::span<const std::int32_t>(stream.data() + start, len), {rms, mav, var, wl});
      benchmark::DoNotOptimize(rms.data());
      benchmark::ClobberMemory();
    }
  }
  SetPerSampleCounter(state);
}

BENCHMARK_TEMPLATE(BmDescriptor, Descriptor::kRms)->Name("Descriptor/rms")->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BmDescriptor, Descriptor::kMav)->Name("Descriptor/mav")->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BmDescriptor, Descriptor::kVar)->Name("Descriptor/var")->Unit(benchmark::kMillisecond);
BENCHMARK_TEMPLATE(BmDescriptor, Descriptor::kWaveformLength)->Name("Descriptor/wl")->Unit(benchmark::kMillisecond);
BENCHMARK(BmAllFourDescriptors)->Name("Descriptor/all_four")->Unit(benchmark::kMillisecond);
BENCHMARK(BmAllFourDescriptorsBlock)->Name("Descriptor/all_four_block")->Unit(benchmark::kMillisecond);
BENCHMARK(BmAllFourDescriptorsKernel)->Name("Descriptor/all_four_kernel")->Unit(benchmark::kMillisecond);

struct KnnData {
  std::vector<double> train;
  std::vector<std::int32_t> labels;
  std::vector<double> reference;
  std::vector<std::int32_t> reference_labels;
  std::vector<double> queries;
};

/// Overlapping gaussian-like clusters around kClasses random centres; one mean row per class.
const KnnData& MakeKnnData() {
  static const KnnData data = [] {
    Engine rng(750);
    std::vector<double> centres(kClasses * kDim);
    for (double& c : centres) c = Noise(rng);
    KnnData d;
    d.train.resize(kTrainRows * kDim);
    d.labels.resize(kTrainRows);
    std::vector<double> sums(kClasses * kDim, 0.0);
    std::vector<double> counts(kClasses, 0.0);
    for (std::size_t r = 0; r < kTrainRows; ++r) {
      const std::size_t c = UniformIndex(rng, kClasses);
      d.labels[r] = static_cast<std::int32_t>(c);
      counts[c] += 1.0;
      for (std::size_t j = 0; j < kDim; ++j) {
        d.train[r * kDim + j] = centres[c * kDim + j] + 1.5 * Noise(rng);
        sums[c * kDim + j] += d.train[r * kDim + j];
      }
    }
    d.reference.resize(kClasses * kDim);
    for (std::size_t c = 0; c < kClasses; ++c) {
      d.reference_labels.push_back(static_cast<std::int32_t>(c));
      for (std::size_t j = 0; j < kDim; ++j) d.reference[c * kDim + j] = sums[c * kDim + j] / std::fmax(counts[c], 1.0);
    }
    d.queries.resize(kQueries * kDim);
    for (std::size_t q = 0; q < kQueries; ++q) {
      const std::size_t c = UniformIndex(rng, kClasses);
      for (std::size_t j = 0; j < kDim; ++j) d.queries[q * kDim + j] = centres[c * kDim + j] + 1.5 * Noise(rng);
    }
    return d;
  }();
  return data;
}

template <class T>
void RunKnnQueries(benchmark::State& state, const underfoot::models::BasicKnnModelView<T>& view,
                   const std::vector<T>& queries, std::size_t k) {
  std::array<double, underfoot::models::kMaxClasses> proba{};
  std::size_t q = 0;
  for (auto _ : state) {
    const std::span<const T> x(queries.data() + q * kDim, kDim);
    std::int32_t label = underfoot::models::KnnPredictProba(view, k, x, proba);
    benchmark::DoNotOptimize(label);
    benchmark::ClobberMemory();
    q = (q + 1 == kQueries) ? 0 : q + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void BmKnnK3Train(benchmark::State& state) {
  const KnnData& d = MakeKnnData();
  RunKnnQueries<double>(state, {d.train, d.labels, kDim, kClasses}, d.queries, 3);
}

void BmKnnK1Reference(benchmark::State& state) {
  const KnnData& d = MakeKnnData();
  RunKnnQueries<double>(state, {d.reference, d.reference_labels, kDim, kClasses}, d.queries, 1);
}

void BmKnnK3TrainF32(benchmark::State& state) {
  const KnnData& d = MakeKnnData();
  const std::vector<float> train(d.train.begin(), d.train.end()), queries(d.queries.begin(), d.queries.end());
  RunKnnQueries<float>(state, {train, d.labels, kDim, kClasses}, queries, 3);
}

template <class T>
void RunKnnQueriesFiltered(benchmark::State& state, const underfoot::models::BasicKnnModelView<T>& view,
                           const std::vector<T>& queries, std::size_t k) {
  const auto filter = underfoot::models::train::BuildKnnFilter(view).value();
  std::array<double, underfoot::models::kMaxClasses> proba{};
  std::size_t q = 0;
  for (auto _ : state) {
    const std::span<const T> x(queries.data() + q * kDim, kDim);
    std::int32_t label = underfoot::models::KnnPredictProbaFiltered(view, filter.View(), k, x, proba);
    benchmark::DoNotOptimize(label);
    benchmark::ClobberMemory();
    q = (q + 1 == kQueries) ? 0 : q + 1;
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()));
}

void BmKnnK3TrainFiltered(benchmark::State& state) {
  const KnnData& d = MakeKnnData();
  RunKnnQueriesFiltered<double>(state, {d.train, d.labels, kDim, kClasses}, d.queries, 3);
}

void BmKnnK3TrainFilteredF32(benchmark::State& state) {
  const KnnData& d = MakeKnnData();
  const std::vector<float> train(d.train.begin(), d.train.end()), queries(d.queries.begin(), d.queries.end());
  RunKnnQueriesFiltered<float>(state, {train, d.labels, kDim, kClasses}, queries, 3);
}

BENCHMARK(BmKnnK3Train)->Name("Knn/k3_750x40")->Unit(benchmark::kMicrosecond);
BENCHMARK(BmKnnK3TrainFiltered)->Name("Knn/k3_750x40_filtered")->Unit(benchmark::kMicrosecond);
BENCHMARK(BmKnnK3TrainFilteredF32)->Name("Knn/k3_750x40_f32_filtered")->Unit(benchmark::kMicrosecond);
BENCHMARK(BmKnnK1Reference)->Name("Knn/k1_5ref_x40")->Unit(benchmark::kMicrosecond);
BENCHMARK(BmKnnK3TrainF32)->Name("Knn/k3_750x40_f32")->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
