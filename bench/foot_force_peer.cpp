// underfoot_bench_peer: times the foot-force descriptors and kNN queries on data written by
// bench/compare_foot_force.py, with std::chrono over many repetitions (best and median), and
// prints JSON to stdout: timings plus output values for the script to check against numpy and
// scikit-learn.
//
// Usage: underfoot_bench_peer <data file>
//        underfoot_bench_peer --only KERNEL <data file>   (KERNEL: descriptor_kernel or step_block; runs
//        that one streaming pass once and prints nothing: for callgrind's instruction counts,
//        --toggle-collect=*StreamAllFourKernel* or *StreamAllFourBlocked*)
// Data file (little-endian, written by compare_foot_force.py):
//   char[8] "UFBENCH1"
//   uint64  num_samples, window_length, train_rows, dim, num_classes, num_queries, ref_rows,
//           repetitions, num_check_indices
//   float64 samples[num_samples]
//   float64 train_features[train_rows * dim];  int32 train_labels[train_rows]
//   float64 queries[num_queries * dim]
//   float64 ref_features[ref_rows * dim];      int32 ref_labels[ref_rows]
//   uint64  check_indices[num_check_indices]
#include <algorithm>
#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "underfoot/core/compensated_sum.hpp"
#include "underfoot/core/sliding_window_stats.hpp"
#include "underfoot/features/foot_force_descriptor_block.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/models/knn.hpp"
#include "underfoot/models/knn_filter.hpp"
#include "underfoot/models/train/knn_filter_build.hpp"

namespace {

using underfoot::core::CompensatedSum;
using underfoot::features::ComputeDescriptor;
using underfoot::features::Descriptor;
using underfoot::features::DescriptorName;
using underfoot::features::kPublishedDescriptors;
using underfoot::models::kMaxClasses;
using underfoot::models::KnnPredictProba;

constexpr std::size_t kMaxWindow = 256;
// The production path of the foot-force setup: integer ADC counts, exact integer window sums.
using Stats = underfoot::core::SlidingWindowStats<kMaxWindow, std::int32_t>;
using Clock = std::chrono::steady_clock;

struct BenchData {
  std::uint64_t window_length = 0;
  std::uint64_t dim = 0;
  std::uint64_t num_classes = 0;
  std::uint64_t repetitions = 0;
  std::vector<double> samples;
  std::vector<double> train_features;
  std::vector<std::int32_t> train_labels;
  std::vector<double> queries;
  std::vector<double> ref_features;
  std::vector<std::int32_t> ref_labels;
  std::vector<std::uint64_t> check_indices;
};

template <class T>
bool ReadArray(std::ifstream& in, std::vector<T>& out, std::uint64_t count) {
  out.resize(count);
  const auto bytes = static_cast<std::streamsize>(count * sizeof(T));
  // Byte-wise reading into trivially copyable storage.
  in.read(static_cast<char*>(static_cast<void*>(out.data())), bytes);
  return in.good() || (bytes == 0 && !in.bad());
}

bool ReadU64(std::ifstream& in, std::uint64_t& v) {
  std::array<char, sizeof(std::uint64_t)> buf{};
  if (!in.read(buf.data(), buf.size())) return false;
  std::memcpy(&v, buf.data(), sizeof v);
  return true;
}

bool LoadData(const std::string& path, BenchData& d, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "cannot open " + path;
    return false;
  }
  std::array<char, 8> magic{};
  in.read(magic.data(), magic.size());
  if (!in || std::memcmp(magic.data(), "UFBENCH1", 8) != 0) {
    error = "not a UFBENCH1 file";
    return false;
  }
  std::uint64_t num_samples = 0, train_rows = 0, num_queries = 0, ref_rows = 0, num_checks = 0;
  const bool header_ok = ReadU64(in, num_samples) && ReadU64(in, d.window_length) && ReadU64(in, train_rows) &&
                         ReadU64(in, d.dim) && ReadU64(in, d.num_classes) && ReadU64(in, num_queries) &&
                         ReadU64(in, ref_rows) && ReadU64(in, d.repetitions) && ReadU64(in, num_checks);
  if (!header_ok) {
    error = "truncated header";
    return false;
  }
  const bool body_ok = ReadArray(in, d.samples, num_samples) && ReadArray(in, d.train_features, train_rows * d.dim) &&
                       ReadArray(in, d.train_labels, train_rows) && ReadArray(in, d.queries, num_queries * d.dim) &&
                       ReadArray(in, d.ref_features, ref_rows * d.dim) && ReadArray(in, d.ref_labels, ref_rows) &&
                       ReadArray(in, d.check_indices, num_checks);
  if (!body_ok) {
    error = "truncated body";
    return false;
  }
  if (d.window_length < 1 || d.window_length > kMaxWindow) {
    error = "window_length out of range";
    return false;
  }
  for (const std::uint64_t i : d.check_indices) {
    if (i >= num_samples) {
      error = "check index out of range";
      return false;
    }
  }
  if (d.repetitions == 0) d.repetitions = 1;
  return true;
}

struct Timing {
  double best_seconds = 0.0;
  double median_seconds = 0.0;
};

/// Runs `body` `reps` times and returns the best and median wall time.
template <class Body>
Timing TimeRepetitions(std::uint64_t reps, Body&& body) {
  std::vector<double> seconds;
  seconds.reserve(reps);
  for (std::uint64_t r = 0; r < reps; ++r) {
    const auto start = Clock::now();
    body();
    const auto stop = Clock::now();
    seconds.push_back(std::chrono::duration<double>(stop - start).count());
  }
  std::sort(seconds.begin(), seconds.end());
  return Timing{seconds.front(), seconds[seconds.size() / 2]};
}

/// One streaming pass: each sample is pushed and the four descriptors are read into `out`.
void StreamAllFour(const std::vector<std::int32_t>& samples, std::size_t window_length,
                   std::array<std::vector<double>, 4>& out) {
  Stats stats = Stats::Make({.window_length = window_length}).value();
  double* rms = out[0].data();
  double* mav = out[1].data();
  double* var = out[2].data();
  double* wl = out[3].data();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    stats.Step(samples[i]);
    rms[i] = ComputeDescriptor(stats, Descriptor::kRms);
    mav[i] = ComputeDescriptor(stats, Descriptor::kMav);
    var[i] = ComputeDescriptor(stats, Descriptor::kVar);
    wl[i] = ComputeDescriptor(stats, Descriptor::kWaveformLength);
  }
}

/// One streaming pass as a robot consumes an ADC DMA buffer: blocks of 4096 samples through
/// StepBlock, the four descriptors of each sample written into a reused block (cache resident,
/// visible outside the function, so nothing can be optimised away) instead of four whole-stream
/// arrays. Returns the number of samples in the last block.
constexpr std::size_t kBlock = 4096;
std::array<double, 4 * kBlock> g_block{};

__attribute__((noinline)) std::size_t StreamAllFourBlocked(const std::vector<std::int32_t>& samples,
                                                           std::size_t window_length) {
  Stats stats = Stats::Make({.window_length = window_length}).value();
  std::size_t done = 0;
  while (done < samples.size()) {
    const std::size_t len = std::min(kBlock, samples.size() - done);
    double* row = g_block.data();
    // StepBlock: Step per sample, with the running state kept in registers over the block.
    stats.StepBlock(std::span<const std::int32_t>(samples.data() + done, len), [&row](const Stats::Sums& s) {
      row[0] = ComputeDescriptor(s, Descriptor::kRms);
      row[1] = ComputeDescriptor(s, Descriptor::kMav);
      row[2] = ComputeDescriptor(s, Descriptor::kVar);
      row[3] = ComputeDescriptor(s, Descriptor::kWaveformLength);
      row += 4;
    });
    done += len;
  }
  return samples.size() % kBlock == 0 ? kBlock : samples.size() % kBlock;
}

/// The same streaming pass through FootForceDescriptorBlock (issue 26: changes, prefix sums and
/// descriptors in vectorised passes), blocks of 4096 samples, the four descriptors written to four
/// reused arrays (cache resident). out_whole: if given, the four whole-stream arrays written instead
/// (for the check against the materialised pass).
std::array<double, kBlock> g_rms{}, g_mav{}, g_var{}, g_wl{};

__attribute__((noinline)) void StreamAllFourKernel(const std::vector<std::int32_t>& samples, std::size_t window_length,
                                                   std::array<std::vector<double>, 4>* out_whole) {
  auto block =
      underfoot::features::FootForceDescriptorBlock<kMaxWindow>::Make({.window_length = window_length}).value();
  std::size_t done = 0;
  while (done < samples.size()) {
    const std::size_t len = std::min(kBlock, samples.size() - done);
    const std::span<const std::int32_t> part(samples.data() + done, len);
    if (out_whole != nullptr) {
      auto& w = *out_whole;
      block.StepBlock(part, {std::span<double>(w[0].data() + done, len), std::span<double>(w[1].data() + done, len),
                             std::span<double>(w[2].data() + done, len), std::span<double>(w[3].data() + done, len)});
    } else {
      block.StepBlock(part, {std::span<double>(g_rms.data(), len), std::span<double>(g_mav.data(), len),
                             std::span<double>(g_var.data(), len), std::span<double>(g_wl.data(), len)});
    }
    done += len;
  }
}

/// One streaming pass computing a single descriptor per sample.
void StreamOne(const std::vector<std::int32_t>& samples, std::size_t window_length, Descriptor d,
               std::vector<double>& out) {
  Stats stats = Stats::Make({.window_length = window_length}).value();
  double* o = out.data();
  for (std::size_t i = 0; i < samples.size(); ++i) {
    stats.Step(samples[i]);
    o[i] = ComputeDescriptor(stats, d);
  }
}

double CompensatedTotal(const std::vector<double>& v) {
  CompensatedSum s;
  for (const double x : v) s.Add(x);
  return s.Value();
}

nlohmann::json TimingJson(const Timing& t, double per, double unit_scale, const char* unit) {
  return {{std::string(unit), t.best_seconds / per * unit_scale},
          {std::string("median_") + unit, t.median_seconds / per * unit_scale}};
}

/// Times single kNN queries with features and queries held as T (double, or float: the compact
/// model path); the float64 inputs are converted once, outside the timing.
template <class T>
nlohmann::json RunKnn(const BenchData& d, const std::vector<double>& features_f64,
                      const std::vector<std::int32_t>& labels, std::size_t k, bool filtered = false) {
  const std::vector<T> features(features_f64.begin(), features_f64.end());
  const std::vector<T> queries(d.queries.begin(), d.queries.end());
  const underfoot::models::BasicKnnModelView<T> view{features, labels, d.dim, d.num_classes};
  const auto valid = underfoot::models::ValidateKnnModel(view);
  if (!valid.has_value()) return {{"error", valid.error().message}};
  const std::size_t num_queries = queries.size() / d.dim;
  std::vector<std::int32_t> predictions(num_queries, -1);
  // KnnPredictProbaFiltered (models/knn_filter.hpp): the filter is built once, outside the timing.
  const auto storage = underfoot::models::train::BuildKnnFilter(view);
  if (filtered && !storage) return {{"error", "no kNN filter for this model"}};
  const underfoot::models::KnnFilterView filter = storage ? storage->View() : underfoot::models::KnnFilterView{};
  std::size_t exact = 0;
  if (filtered) {
    std::array<underfoot::models::BasicNeighbour<T>, underfoot::models::kMaxK> nn{};
    for (std::size_t q = 0; q < num_queries; ++q)
      exact += underfoot::models::KNearestFiltered<T>(view, filter, k,
                                                      std::span<const T>(queries.data() + q * d.dim, d.dim), nn);
  }
  const Timing t = TimeRepetitions(d.repetitions, [&] {
    std::array<double, kMaxClasses> proba{};
    for (std::size_t q = 0; q < num_queries; ++q) {
      const std::span<const T> x(queries.data() + q * d.dim, d.dim);
      predictions[q] = filtered ? underfoot::models::KnnPredictProbaFiltered(view, filter, k, x, proba)
                                : KnnPredictProba(view, k, x, proba);
    }
  });
  return {{"k", k},
          {"filtered", filtered},
          {"exact_distances_per_query", filtered ? static_cast<double>(exact) / static_cast<double>(num_queries)
                                                 : static_cast<double>(labels.size())},
          {"scalar", sizeof(T) == 4 ? "float32" : "float64"},
          {"train_rows", labels.size()},
          {"dim", d.dim},
          {"num_queries", num_queries},
          {"timing", TimingJson(t, static_cast<double>(num_queries), 1e6, "us_per_query")},
          {"predictions", predictions}};
}

}  // namespace

int main(int argc, char** argv) {
  const bool only = argc == 4 && std::string(argv[1]) == "--only";
  if (argc != 2 && !only) {
    std::cerr << "usage: underfoot_bench_peer [--only descriptor_kernel|step_block] <data file written by "
                 "bench/compare_foot_force.py>\n";
    return 2;
  }
  BenchData d;
  std::string error;
  if (!LoadData(argv[only ? 3 : 1], d, error)) {
    std::cerr << "underfoot_bench_peer: " << error << "\n";
    return 2;
  }
  const std::size_t n = d.samples.size();
  const std::size_t window = d.window_length;
  const auto per_sample = static_cast<double>(n);

  nlohmann::json result;
  result["num_samples"] = n;
  result["window_length"] = window;
  result["repetitions"] = d.repetitions;
  result["compiler"] = __VERSION__;
#ifdef NDEBUG
  result["assertions"] = false;
#else
  result["assertions"] = true;
#endif

  // All four descriptors per sample in one streaming loop.
  std::array<std::vector<double>, 4> all_out;
  for (auto& v : all_out) v.assign(n, 0.0);
  // The samples are ADC counts stored as float64 by the script; the device path takes integers.
  std::vector<std::int32_t> counts(n);
  for (std::size_t i = 0; i < n; ++i) {
    counts[i] = static_cast<std::int32_t>(d.samples[i]);
    if (static_cast<double>(counts[i]) != d.samples[i] || counts[i] < 0 || counts[i] > 1023) {
      std::cerr << "underfoot_bench_peer: sample " << i << " = " << d.samples[i] << " is not an ADC count 0..1023\n";
      return 1;
    }
  }
  if (only) {
    const std::string kernel = argv[2];
    if (kernel == "descriptor_kernel")
      StreamAllFourKernel(counts, window, nullptr);
    else if (kernel == "step_block")
      StreamAllFourBlocked(counts, window);
    else {
      std::cerr << "underfoot_bench_peer: --only descriptor_kernel or step_block\n";
      return 2;
    }
    return 0;
  }
  StreamAllFour(counts, window, all_out);  // warm-up, also the checked output
  const Timing all_t = TimeRepetitions(d.repetitions, [&] { StreamAllFour(counts, window, all_out); });
  nlohmann::json desc;
  desc["all_four"] = TimingJson(all_t, per_sample, 1e9, "ns_per_sample");
  StreamAllFourBlocked(counts, window);
  const Timing stream_t = TimeRepetitions(d.repetitions, [&] { StreamAllFourBlocked(counts, window); });
  desc["all_four_streaming"] = TimingJson(stream_t, per_sample, 1e9, "ns_per_sample");
  // The last block written by the streaming pass must equal the tail of the materialised pass.
  bool blocked_matches = n >= kBlock;
  for (std::size_t i = 0; blocked_matches && i < kBlock; ++i) {
    const std::size_t sample = n - kBlock + i;
    const std::size_t slot = sample % kBlock;
    for (std::size_t j = 0; j < 4; ++j)
      blocked_matches = blocked_matches && g_block[4 * slot + j] == all_out[j][sample];
  }

  // FootForceDescriptorBlock: its whole-stream output must equal the materialised pass bit for bit.
  std::array<std::vector<double>, 4> kernel_out;
  for (auto& v : kernel_out) v.assign(n, 0.0);
  StreamAllFourKernel(counts, window, &kernel_out);
  bool kernel_matches = true;
  for (std::size_t j = 0; j < 4; ++j)
    kernel_matches = kernel_matches && std::memcmp(kernel_out[j].data(), all_out[j].data(), n * sizeof(double)) == 0;
  StreamAllFourKernel(counts, window, nullptr);
  const Timing kernel_t = TimeRepetitions(d.repetitions, [&] { StreamAllFourKernel(counts, window, nullptr); });
  desc["all_four_kernel"] = TimingJson(kernel_t, per_sample, 1e9, "ns_per_sample");

  // Each descriptor alone (Step plus that one descriptor); its output must equal the joint loop's.
  std::vector<double> one_out(n, 0.0);
  bool alone_matches_joint = true;
  for (std::size_t j = 0; j < kPublishedDescriptors.size(); ++j) {
    const Descriptor dd = kPublishedDescriptors[j];
    StreamOne(counts, window, dd, one_out);
    alone_matches_joint = alone_matches_joint && one_out == all_out[j];
    const Timing t = TimeRepetitions(d.repetitions, [&] { StreamOne(counts, window, dd, one_out); });
    desc[std::string(DescriptorName(dd))] = TimingJson(t, per_sample, 1e9, "ns_per_sample");
  }
  result["descriptors"] = desc;

  nlohmann::json checks;
  checks["indices"] = d.check_indices;
  checks["alone_matches_joint"] = alone_matches_joint;
  checks["streaming_totals_match_joint"] = blocked_matches;
  checks["kernel_matches_joint"] = kernel_matches;
  for (std::size_t j = 0; j < kPublishedDescriptors.size(); ++j) {
    const std::string name(DescriptorName(kPublishedDescriptors[j]));
    std::vector<double> values;
    values.reserve(d.check_indices.size());
    for (const std::uint64_t i : d.check_indices) values.push_back(all_out[j][i]);
    checks["values"][name] = values;
    checks["totals"][name] = CompensatedTotal(all_out[j]);
  }
  result["checks"] = checks;

  result["knn"]["k3_train"] = RunKnn<double>(d, d.train_features, d.train_labels, 3);
  result["knn"]["k1_reference"] = RunKnn<double>(d, d.ref_features, d.ref_labels, 1);
  result["knn"]["k3_train_f32"] = RunKnn<float>(d, d.train_features, d.train_labels, 3);
  result["knn"]["k1_reference_f32"] = RunKnn<float>(d, d.ref_features, d.ref_labels, 1);
  result["knn"]["k3_train_filtered"] = RunKnn<double>(d, d.train_features, d.train_labels, 3, true);
  result["knn"]["k3_train_f32_filtered"] = RunKnn<float>(d, d.train_features, d.train_labels, 3, true);

  std::cout << result.dump(1) << "\n";
  return 0;
}
