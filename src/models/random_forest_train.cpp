#include "underfoot/models/train/random_forest_train.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

#include "underfoot/core/random.hpp"
#include "underfoot/models/train/fit_input.hpp"

namespace underfoot::models::train {
namespace {

constexpr std::string_view kWhere = "TrainRandomForest";
// Features with more bins than this always take the sorting path (the histogram would not fit
// in cache); others take the histogram path in nodes with at least half as many rows as bins.
constexpr std::size_t kHistMaxBins = 1024;

/// The threshold between adjacent distinct float values a < b: their midpoint (sklearn), in
/// float; if it rounds up to b (a and b adjacent floats, or b infinite) it is a.
float MidpointThreshold(float a, float b) {
  const auto m = static_cast<float>(static_cast<double>(a) / 2.0 + static_cast<double>(b) / 2.0);
  return m < b ? m : a;
}

/// How one feature is coded: code(x) = number of edges < x, in 0..num_bins-1.
struct FeatureBins {
  std::vector<float> edges;   // num_bins - 1 increasing thresholds
  std::vector<float> values;  // exact feature: the value of each bin; empty when binned
  [[nodiscard]] std::size_t num_bins() const { return edges.size() + 1; }
};

FeatureBins MakeBins(std::vector<float> column, std::size_t max_bins) {
  std::sort(column.begin(), column.end());
  std::vector<float> distinct;
  distinct.reserve(column.size());
  for (const float v : column) {
    if (distinct.empty() || v != distinct.back()) distinct.push_back(v);
  }
  FeatureBins bins;
  if (max_bins == 0 || distinct.size() <= max_bins) {
    for (std::size_t b = 0; b + 1 < distinct.size(); ++b)
      bins.edges.push_back(MidpointThreshold(distinct[b], distinct[b + 1]));
    bins.values = std::move(distinct);
    return bins;
  }
  // Quantile bins: a cut before the distinct value found at each b/max_bins quantile position.
  const std::size_t n = column.size();
  std::size_t last_cut = 0;
  for (std::size_t b = 1; b < max_bins; ++b) {
    const float v = column[b * n / max_bins];
    const auto r = static_cast<std::size_t>(std::lower_bound(distinct.begin(), distinct.end(), v) - distinct.begin());
    if (r > last_cut) {
      bins.edges.push_back(MidpointThreshold(distinct[r - 1], distinct[r]));
      last_cut = r;
    }
  }
  return bins;
}

struct Sample {
  std::uint32_t row;
  std::uint32_t label;
  std::uint32_t weight;
};

template <class Code>
struct Prepared {
  std::size_t rows = 0;
  std::size_t dim = 0;
  std::size_t num_classes = 0;
  std::vector<Code> codes;  // column-major: codes[j * rows + i]
  std::vector<FeatureBins> bins;
  std::vector<std::uint32_t> labels;
};

struct TreeResult {
  std::vector<ForestNode> nodes;
  std::vector<double> importances;  // unnormalised weighted Gini decreases
};

/// Grows one tree (depth first, children after parents); one builder per thread, its scratch
/// reused from tree to tree.
template <class Code>
class TreeBuilder {
 public:
  TreeBuilder(const Prepared<Code>& data, const RandomForestParams& params, std::size_t max_features)
      : d_(data), p_(params), max_features_(max_features), k_(data.num_classes) {
    weights_.resize(d_.rows);
    features_.resize(d_.dim);
    std::size_t max_hist_bins = 1;
    for (const auto& b : d_.bins) {
      if (b.num_bins() <= kHistMaxBins) max_hist_bins = std::max(max_hist_bins, b.num_bins());
    }
    hist_.resize(max_hist_bins * k_);
    bin_rows_.resize(max_hist_bins);
    counts_.resize(k_);
    left_.resize(k_);
    right_.resize(k_);
  }

  TreeResult Build(std::uint64_t seed) {
    core::SplitMix64 rng(seed);
    rng_ = &rng;
    std::fill(weights_.begin(), weights_.end(), 0U);
    if (p_.bootstrap) {
      for (std::size_t i = 0; i < d_.rows; ++i) ++weights_[rng.UniformIndex(d_.rows)];
    } else {
      std::fill(weights_.begin(), weights_.end(), 1U);
    }
    samples_.clear();
    for (std::size_t i = 0; i < d_.rows; ++i) {
      if (weights_[i] > 0) samples_.push_back({static_cast<std::uint32_t>(i), d_.labels[i], weights_[i]});
    }
    for (std::size_t j = 0; j < d_.dim; ++j) features_[j] = static_cast<std::uint32_t>(j);

    TreeResult out;
    out.importances.assign(d_.dim, 0.0);
    struct Item {
      std::uint32_t begin, end, depth;
      std::int32_t parent;
      bool is_left;
    };
    std::vector<Item> stack;
    stack.push_back({0, static_cast<std::uint32_t>(samples_.size()), 0, -1, false});
    while (!stack.empty()) {
      const Item item = stack.back();
      stack.pop_back();
      const auto id = static_cast<std::int32_t>(out.nodes.size());
      out.nodes.emplace_back();
      if (item.parent >= 0) {
        ForestNode& parent = out.nodes[static_cast<std::size_t>(item.parent)];
        (item.is_left ? parent.left : parent.right) = id;
      }
      // Class counts of the node, its majority class and its squared-count sum.
      std::fill(counts_.begin(), counts_.end(), 0U);
      std::uint64_t weight = 0;
      for (std::uint32_t i = item.begin; i < item.end; ++i) {
        counts_[samples_[i].label] += samples_[i].weight;
        weight += samples_[i].weight;
      }
      std::size_t majority = 0;
      std::size_t nonzero = 0;
      std::uint64_t sq = 0;
      for (std::size_t c = 0; c < k_; ++c) {
        if (counts_[c] > counts_[majority]) majority = c;
        nonzero += counts_[c] > 0 ? 1 : 0;
        sq += counts_[c] * counts_[c];
      }
      out.nodes.back().value = static_cast<std::int32_t>(majority);
      const std::size_t n = item.end - item.begin;
      const bool leaf = nonzero <= 1 || n < p_.min_samples_split || n < 2 * p_.min_samples_leaf ||
                        (p_.max_depth > 0 && item.depth >= p_.max_depth);
      if (leaf || !FindBestSplit(item.begin, item.end, weight, sq)) continue;

      // Partition the node's rows: code <= left_bin goes left.
      const Code* col = d_.codes.data() + static_cast<std::size_t>(best_.feature) * d_.rows;
      std::uint32_t i = item.begin;
      std::uint32_t j = item.end;
      while (i < j) {
        if (col[samples_[i].row] <= best_.left_bin) {
          ++i;
        } else {
          std::swap(samples_[i], samples_[--j]);
        }
      }
      ForestNode& node = out.nodes.back();
      node.feature = static_cast<std::int32_t>(best_.feature);
      node.threshold = static_cast<double>(best_.threshold);
      out.importances[best_.feature] += best_.proxy - static_cast<double>(sq) / static_cast<double>(weight);
      stack.push_back({i, item.end, item.depth + 1, id, false});
      stack.push_back({item.begin, i, item.depth + 1, id, true});
    }
    rng_ = nullptr;
    return out;
  }

 private:
  struct Best {
    double proxy = -std::numeric_limits<double>::infinity();
    std::size_t feature = 0;
    std::size_t left_bin = 0;
    float threshold = 0;
  };

  // sklearn's feature sampling: draw without replacement; stop after max_features draws unless
  // all drawn so far were constant. Returns whether a valid split was found.
  bool FindBestSplit(std::uint32_t begin, std::uint32_t end, std::uint64_t weight, std::uint64_t sq) {
    best_ = Best{};
    std::size_t remaining = d_.dim;
    std::size_t visited = 0;
    std::size_t non_constant = 0;
    while (remaining > 0 && (visited < max_features_ || non_constant == 0)) {
      const std::size_t pick = rng_->UniformIndex(remaining);
      std::swap(features_[pick], features_[remaining - 1]);
      --remaining;
      ++visited;
      if (EvaluateFeature(features_[remaining], begin, end, weight, sq)) ++non_constant;
    }
    return best_.proxy > -std::numeric_limits<double>::infinity();
  }

  // Running left/right state of a scan from the lowest code upwards.
  struct Scan {
    std::uint64_t sq_left = 0, sq_right = 0, w_left = 0, n_left = 0;
  };

  void MoveLeft(Scan& s, std::uint32_t label, std::uint64_t w) {
    const std::uint64_t cl = left_[label];
    const std::uint64_t cr = right_[label];
    s.sq_left += (2 * cl + w) * w;
    s.sq_right = s.sq_right + w * w - 2 * cr * w;
    left_[label] = cl + w;
    right_[label] = cr - w;
    s.w_left += w;
  }

  // Candidate split between bins left_bin and right_bin (the next bin present in the node).
  void Offer(const Scan& s, std::size_t feature, std::size_t left_bin, std::size_t right_bin, std::size_t n,
             std::uint64_t weight) {
    const std::size_t n_right = n - s.n_left;
    if (s.n_left < p_.min_samples_leaf || n_right < p_.min_samples_leaf) return;
    const double proxy = static_cast<double>(s.sq_left) / static_cast<double>(s.w_left) +
                         static_cast<double>(s.sq_right) / static_cast<double>(weight - s.w_left);
    if (!(proxy > best_.proxy)) return;
    best_.proxy = proxy;
    best_.feature = feature;
    best_.left_bin = left_bin;
    const FeatureBins& b = d_.bins[feature];
    best_.threshold = b.values.empty() ? b.edges[(left_bin + right_bin - 1) / 2]
                                       : MidpointThreshold(b.values[left_bin], b.values[right_bin]);
  }

  void StartScan(Scan& s, std::uint64_t sq) {
    std::fill(left_.begin(), left_.end(), 0U);
    std::copy(counts_.begin(), counts_.end(), right_.begin());
    s = Scan{0, sq, 0, 0};
  }

  bool EvaluateFeature(std::size_t f, std::uint32_t begin, std::uint32_t end, std::uint64_t weight, std::uint64_t sq) {
    const std::size_t num_bins = d_.bins[f].num_bins();
    if (num_bins == 1) return false;
    const Code* col = d_.codes.data() + f * d_.rows;
    const std::size_t n = end - begin;
    Scan s;
    if (num_bins <= kHistMaxBins && 2 * n >= num_bins) {
      // Histogram path: weighted class counts and row counts per bin.
      std::fill_n(hist_.begin(), num_bins * k_, 0U);
      std::fill_n(bin_rows_.begin(), num_bins, 0U);
      std::size_t lo = num_bins;
      std::size_t hi = 0;
      for (std::uint32_t i = begin; i < end; ++i) {
        const Sample& smp = samples_[i];
        const std::size_t b = col[smp.row];
        hist_[b * k_ + smp.label] += smp.weight;
        ++bin_rows_[b];
        lo = std::min(lo, b);
        hi = std::max(hi, b);
      }
      if (lo == hi) return false;
      StartScan(s, sq);
      std::size_t prev = lo;
      for (std::size_t b = lo; b <= hi; ++b) {
        if (bin_rows_[b] == 0) continue;
        if (b != lo) {
          if (n - s.n_left < p_.min_samples_leaf) break;
          Offer(s, f, prev, b, n, weight);
        }
        const std::uint32_t* h = hist_.data() + b * k_;
        for (std::size_t c = 0; c < k_; ++c) {
          if (h[c] != 0) MoveLeft(s, static_cast<std::uint32_t>(c), h[c]);
        }
        s.n_left += bin_rows_[b];
        prev = b;
      }
      return true;
    }
    // Sorting path: (code, position) keys of the node's rows, scanned in code order.
    keys_.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      keys_[i] = (static_cast<std::uint64_t>(col[samples_[begin + i].row]) << 32) | i;
    }
    std::sort(keys_.begin(), keys_.end());
    const std::uint64_t first = keys_.front() >> 32;
    if (first == keys_.back() >> 32) return false;
    StartScan(s, sq);
    std::size_t prev = first;
    for (std::size_t i = 0; i < n;) {
      const std::size_t code = keys_[i] >> 32;
      if (i != 0) {
        if (n - s.n_left < p_.min_samples_leaf) break;
        Offer(s, f, prev, code, n, weight);
      }
      for (; i < n && (keys_[i] >> 32) == code; ++i) {
        const Sample& smp = samples_[begin + static_cast<std::uint32_t>(keys_[i] & 0xFFFFFFFFU)];
        MoveLeft(s, smp.label, smp.weight);
        ++s.n_left;
      }
      prev = code;
    }
    return true;
  }

  const Prepared<Code>& d_;
  const RandomForestParams& p_;
  std::size_t max_features_;
  std::size_t k_;
  core::SplitMix64* rng_ = nullptr;
  std::vector<std::uint32_t> weights_;
  std::vector<Sample> samples_;
  std::vector<std::uint32_t> features_;
  std::vector<std::uint32_t> hist_;
  std::vector<std::uint32_t> bin_rows_;
  std::vector<std::uint64_t> keys_;
  std::vector<std::uint64_t> counts_, left_, right_;
  Best best_;
};

/// Runs job(i, worker) for i in 0..count-1 on `threads` threads (worker in 0..threads-1 names the
/// thread, for per-thread scratch); rethrows the first exception.
template <class Job>
void ParallelFor(std::size_t count, std::size_t threads, const Job& job) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto worker = [&](std::size_t w) {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= count || failed.load()) return;
      try {
        job(i, w);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
        return;
      }
    }
  };
  const std::size_t n = std::max<std::size_t>(1, std::min(threads, count));
  std::vector<std::thread> pool;
  pool.reserve(n - 1);
  for (std::size_t t = 1; t < n; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

/// The seed of tree t: a function of (seed, t) only.
std::uint64_t TreeSeed(std::uint64_t seed, std::size_t t) {
  core::SplitMix64 mix(seed ^ (0xD1B54A32D192ED03ULL * (static_cast<std::uint64_t>(t) + 1)));
  mix.Next();
  return mix.Next();
}

template <class Code>
RandomForestModel Grow(Prepared<Code>& data, std::span<const float> values, const RandomForestParams& params,
                       std::size_t max_features, std::size_t threads, const FitProgress& progress) {
  const std::size_t rows = data.rows;
  data.codes.resize(rows * data.dim);
  ParallelFor(data.dim, threads, [&](std::size_t j, std::size_t) {
    const auto& edges = data.bins[j].edges;
    Code* out = data.codes.data() + j * rows;
    const float* col = values.data() + j * rows;
    for (std::size_t i = 0; i < rows; ++i) {
      out[i] = static_cast<Code>(std::lower_bound(edges.begin(), edges.end(), col[i]) - edges.begin());
    }
  });

  std::vector<TreeResult> trees(params.num_trees);
  std::vector<std::unique_ptr<TreeBuilder<Code>>> builders(threads);
  std::mutex progress_mutex;
  std::size_t done = 0;
  ParallelFor(params.num_trees, threads, [&](std::size_t t, std::size_t w) {
    if (!builders[w]) builders[w] = std::make_unique<TreeBuilder<Code>>(data, params, max_features);
    trees[t] = builders[w]->Build(TreeSeed(params.seed, t));
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, params.num_trees);
    }
  });

  RandomForestModel model;
  model.dim = data.dim;
  model.num_classes = data.num_classes;
  std::size_t total = 0;
  for (const auto& t : trees) total += t.nodes.size();
  if (total > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    throw std::length_error(
        fmt::format("{}: the forest has {} nodes, more than an int32 index can address", kWhere, total));
  }
  model.nodes.reserve(total);
  model.feature_importances.assign(data.dim, 0.0);
  std::size_t trees_with_splits = 0;
  for (const auto& t : trees) {
    const auto offset = static_cast<std::int32_t>(model.nodes.size());
    model.tree_roots.push_back(static_cast<std::uint32_t>(offset));
    for (ForestNode n : t.nodes) {
      if (!n.IsLeaf()) {
        n.left += offset;
        n.right += offset;
      }
      model.nodes.push_back(n);
    }
    double sum = 0.0;
    for (const double v : t.importances) sum += v;
    if (t.nodes.size() > 1 && sum > 0.0) {
      ++trees_with_splits;
      for (std::size_t j = 0; j < data.dim; ++j) model.feature_importances[j] += t.importances[j] / sum;
    }
  }
  double sum = 0.0;
  for (const double v : model.feature_importances) sum += v;
  if (trees_with_splits > 0 && sum > 0.0) {
    for (double& v : model.feature_importances) v /= sum;
  }
  return model;
}

}  // namespace

std::vector<ForestNodeF32> RandomForestModel::NodesF32() const {
  std::vector<ForestNodeF32> out(nodes.size());
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const ForestNode& n = nodes[i];
    out[i] = ForestNodeF32{static_cast<float>(n.threshold), n.feature, n.left, n.right, n.value};
  }
  return out;
}

RandomForestModel TrainRandomForest(std::span<const double> X_row_major, std::size_t rows, std::size_t dim,
                                    std::span<const std::int32_t> y, std::size_t num_classes,
                                    const RandomForestParams& params, const FitProgress& progress) {
  ValidateFitInput(kWhere, X_row_major, rows, dim, y, num_classes);
  if (params.num_trees == 0) throw std::invalid_argument(fmt::format("{}: num_trees must be >= 1", kWhere));
  if (params.min_samples_split < 2)
    throw std::invalid_argument(fmt::format("{}: min_samples_split must be >= 2", kWhere));
  if (params.min_samples_leaf < 1)
    throw std::invalid_argument(fmt::format("{}: min_samples_leaf must be >= 1", kWhere));
  if (params.max_features > dim) {
    throw std::invalid_argument(
        fmt::format("{}: max_features = {} exceeds dim = {}", kWhere, params.max_features, dim));
  }
  if (params.max_bins == 1 || params.max_bins > 65536) {
    throw std::invalid_argument(
        fmt::format("{}: max_bins = {} must be 0 (exact) or in 2..65536", kWhere, params.max_bins));
  }
  if (rows >= (std::size_t{1} << 32)) throw std::invalid_argument(fmt::format("{}: more than 2^32 - 1 rows", kWhere));
  const std::size_t max_features =
      params.max_features != 0
          ? params.max_features
          : std::max<std::size_t>(1, static_cast<std::size_t>(std::floor(std::sqrt(static_cast<double>(dim)))));
  const std::size_t threads =
      params.threads != 0 ? params.threads : std::max<std::size_t>(1, std::thread::hardware_concurrency());

  // Column-major float32 copy, then the bins of each feature.
  std::vector<float> values(rows * dim);
  for (std::size_t i = 0; i < rows; ++i) {
    for (std::size_t j = 0; j < dim; ++j) values[j * rows + i] = static_cast<float>(X_row_major[i * dim + j]);
  }
  std::vector<FeatureBins> bins(dim);
  ParallelFor(dim, threads, [&](std::size_t j, std::size_t) {
    bins[j] = MakeBins(std::vector<float>(values.begin() + static_cast<std::ptrdiff_t>(j * rows),
                                          values.begin() + static_cast<std::ptrdiff_t>((j + 1) * rows)),
                       params.max_bins);
  });
  std::size_t widest = 1;
  for (const auto& b : bins) widest = std::max(widest, b.num_bins());
  std::vector<std::uint32_t> labels(y.begin(), y.end());

  const auto run = [&](auto code_tag) {
    using Code = decltype(code_tag);
    Prepared<Code> data;
    data.rows = rows;
    data.dim = dim;
    data.num_classes = num_classes;
    data.bins = std::move(bins);
    data.labels = std::move(labels);
    return Grow(data, values, params, max_features, threads, progress);
  };
  if (widest <= 256) return run(std::uint8_t{});
  if (widest <= 65536) return run(std::uint16_t{});
  return run(std::uint32_t{});
}

}  // namespace underfoot::models::train
