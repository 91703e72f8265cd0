#include "underfoot/models/train/unknown_detector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <random>
#include <stdexcept>

namespace underfoot::models::train {
using Json = nlohmann::json;

// ---- ScoreTable

ScoreTable::ScoreTable(std::vector<double> scores) : n_(scores.size()) {
  for (const double s : scores) {
    if (!std::isfinite(s)) throw std::invalid_argument("unknown detector: a calibration score is not finite");
  }
  std::sort(scores.begin(), scores.end());
  if (n_ <= kMaxStored) {
    q_ = std::move(scores);
    return;
  }
  q_.resize(kMaxStored);
  for (std::size_t i = 0; i < kMaxStored; ++i) q_[i] = scores[Rank(i)];
}

std::size_t ScoreTable::Rank(std::size_t i) const {
  if (q_.size() == n_ || q_.size() < 2) return i;
  // Evenly spaced ranks, first 0 and last n - 1 (rounded down: deterministic, monotone).
  return static_cast<std::size_t>((static_cast<std::uint64_t>(i) * (n_ - 1)) / (q_.size() - 1));
}

double ScoreTable::Cdf(double s) const {
  if (n_ == 0) return 0.0;
  const auto j = static_cast<std::size_t>(std::upper_bound(q_.begin(), q_.end(), s) - q_.begin());
  if (j == 0) return 0.0;
  if (j == q_.size()) return 1.0;
  // Stored values 0..j-1 are <= s: at least Rank(j-1) + 1 scores are (exact when nothing is thinned).
  return static_cast<double>(Rank(j - 1) + 1) / static_cast<double>(n_);
}

double ScoreTable::PValue(double s) const {
  if (n_ == 0) return 1.0;
  // Stored values 0..j-1 are < s, so at least Rank(j-1) + 1 scores are: #{>= s} <= n - that.
  const auto j = static_cast<std::size_t>(std::lower_bound(q_.begin(), q_.end(), s) - q_.begin());
  const std::size_t below = j == 0 ? 0 : Rank(j - 1) + 1;
  return static_cast<double>(1 + (n_ - below)) / static_cast<double>(n_ + 1);
}

Json ScoreTable::ToJson() const { return Json{{"count", n_}, {"stored", q_}}; }

ScoreTable ScoreTable::FromJson(const Json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("count") || !j.contains("stored"))
    throw std::invalid_argument(fmt::format("{}: must be an object with count and stored", where));
  if (!j["count"].is_number_unsigned()) throw std::invalid_argument(fmt::format("{}.count: not a count", where));
  const Json& a = j["stored"];
  if (!a.is_array()) throw std::invalid_argument(fmt::format("{}.stored: not an array", where));
  ScoreTable t;
  t.n_ = j["count"].get<std::size_t>();
  const std::size_t expected = std::min(t.n_, kMaxStored);
  if (a.size() != expected)
    throw std::invalid_argument(
        fmt::format("{}.stored: {} values where a table of {} scores keeps {}", where, a.size(), t.n_, expected));
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!a[i].is_number() || !std::isfinite(a[i].get<double>()))
      throw std::invalid_argument(fmt::format("{}.stored[{}]: not a finite number", where, i));
    const double v = a[i].get<double>();
    if (i > 0 && v < t.q_.back()) throw std::invalid_argument(fmt::format("{}.stored[{}]: not sorted", where, i));
    t.q_.push_back(v);
  }
  return t;
}

// ---- UnknownDetector

namespace {

/// Up to n of 0..rows-1, drawn uniformly without replacement (partial Fisher-Yates), in order.
std::vector<std::size_t> Sample(std::size_t rows, std::size_t n, std::mt19937_64& rng) {
  std::vector<std::size_t> idx(rows);
  std::iota(idx.begin(), idx.end(), std::size_t{0});
  if (rows > n) {
    for (std::size_t i = 0; i < n; ++i) {
      std::uniform_int_distribution<std::size_t> pick(i, rows - 1);
      std::swap(idx[i], idx[pick(rng)]);
    }
    idx.resize(n);
    std::sort(idx.begin(), idx.end());
  }
  return idx;
}

}  // namespace

UnknownDetector UnknownDetector::Reference(const UnknownParams& params, std::span<const double> X, std::size_t rows,
                                           std::size_t dim, std::span<const std::int32_t> y, std::size_t num_classes,
                                           std::uint64_t seed) {
  if (dim == 0 || X.size() != rows * dim || y.size() != rows || num_classes == 0)
    throw std::invalid_argument("unknown detector: the training rows do not match their shape");
  if (params.reference_windows == 0 || params.neighbours == 0 || params.smoothing_windows == 0 ||
      !(params.alpha > 0.0 && params.alpha < 1.0))
    throw std::invalid_argument("unknown detector: parameters out of range");
  UnknownDetector d;
  d.params_ = params;
  d.mean_.assign(dim, 0.0);
  d.scale_.assign(dim, 0.0);
  std::vector<std::vector<std::size_t>> by_class(num_classes);
  for (std::size_t r = 0; r < rows; ++r) {
    if (y[r] < 0 || static_cast<std::size_t>(y[r]) >= num_classes)
      throw std::invalid_argument(fmt::format("unknown detector: row {} has label {} out of range", r, y[r]));
    by_class[static_cast<std::size_t>(y[r])].push_back(r);
    for (std::size_t j = 0; j < dim; ++j) {
      const double v = X[r * dim + j];
      if (!std::isfinite(v))
        throw std::invalid_argument(fmt::format("unknown detector: row {} feature {} is not finite", r, j));
      d.mean_[j] += v;
    }
  }
  if (rows == 0) throw std::invalid_argument("unknown detector: no training rows");
  for (double& m : d.mean_) m /= static_cast<double>(rows);
  for (std::size_t r = 0; r < rows; ++r) {
    for (std::size_t j = 0; j < dim; ++j) {
      const double e = X[r * dim + j] - d.mean_[j];
      d.scale_[j] += e * e;
    }
  }
  for (std::size_t j = 0; j < dim; ++j) {
    const double sd = std::sqrt(d.scale_[j] / static_cast<double>(rows));
    // A constant feature (or one nearly so) is left unscaled: it adds nothing on training data.
    d.scale_[j] = sd > 1e-12 * std::max(1.0, std::fabs(d.mean_[j])) ? sd : 1.0;
  }
  std::mt19937_64 rng(seed);
  for (std::size_t c = 0; c < num_classes; ++c) {
    const auto& all = by_class[c];
    for (const std::size_t i : Sample(all.size(), params.reference_windows, rng)) {
      const std::size_t r = all[i];
      d.raw_.insert(d.raw_.end(), X.begin() + static_cast<std::ptrdiff_t>(r * dim),
                    X.begin() + static_cast<std::ptrdiff_t>((r + 1) * dim));
      d.labels_.push_back(static_cast<std::int32_t>(c));
    }
  }
  d.class_rows_.assign(num_classes, {});
  d.Index();
  return d;
}

void UnknownDetector::AddClass(std::span<const double> X, std::size_t rows, std::uint64_t seed) {
  const std::size_t D = mean_.size();
  if (D == 0) throw std::logic_error("unknown detector: no reference windows to add a class to");
  if (X.size() != rows * D)
    throw std::invalid_argument("unknown detector: the new class's rows do not match the features");
  for (std::size_t i = 0; i < X.size(); ++i) {
    if (!std::isfinite(X[i]))
      throw std::invalid_argument(fmt::format("unknown detector: new row {} feature {} is not finite", i / D, i % D));
  }
  std::mt19937_64 rng(seed);
  const auto c = static_cast<std::int32_t>(class_rows_.size());
  for (const std::size_t r : Sample(rows, params_.reference_windows, rng)) {
    raw_.insert(raw_.end(), X.begin() + static_cast<std::ptrdiff_t>(r * D),
                X.begin() + static_cast<std::ptrdiff_t>((r + 1) * D));
    labels_.push_back(c);
  }
  class_rows_.emplace_back();
  Index();
}

void UnknownDetector::RemoveClass(std::size_t c) {
  const std::size_t D = mean_.size(), C = class_rows_.size();
  if (c >= C || C < 2) throw std::invalid_argument("unknown detector: no such class, or the last one");
  std::vector<double> raw;
  std::vector<std::int32_t> labels;
  for (std::size_t r = 0; r < labels_.size(); ++r) {
    const auto l = static_cast<std::size_t>(labels_[r]);
    if (l == c) continue;
    raw.insert(raw.end(), raw_.begin() + static_cast<std::ptrdiff_t>(r * D),
               raw_.begin() + static_cast<std::ptrdiff_t>((r + 1) * D));
    labels.push_back(static_cast<std::int32_t>(l > c ? l - 1 : l));
  }
  raw_ = std::move(raw);
  labels_ = std::move(labels);
  class_rows_.pop_back();
  Index();
}

void UnknownDetector::Index() {
  const std::size_t D = mean_.size();
  z_.resize(raw_.size());
  for (std::size_t i = 0; i < raw_.size(); ++i) z_[i] = (raw_[i] - mean_[i % D]) / scale_[i % D];
  for (auto& rows : class_rows_) rows.clear();
  for (std::size_t r = 0; r < labels_.size(); ++r) class_rows_[static_cast<std::size_t>(labels_[r])].push_back(r);
}

double UnknownDetector::Distance(std::span<const double> x, std::int32_t cls) const {
  const std::size_t D = mean_.size();
  if (x.size() != D) throw std::invalid_argument("unknown detector: a window of the wrong width");
  const std::vector<std::size_t>* rows = nullptr;
  std::vector<std::size_t> all;
  if (cls >= 0 && static_cast<std::size_t>(cls) < class_rows_.size() &&
      !class_rows_[static_cast<std::size_t>(cls)].empty()) {
    rows = &class_rows_[static_cast<std::size_t>(cls)];
  } else {
    all.resize(labels_.size());
    std::iota(all.begin(), all.end(), std::size_t{0});
    rows = &all;
  }
  if (rows->empty()) return std::numeric_limits<double>::infinity();
  const std::size_t k = std::min(params_.neighbours, rows->size());
  // The query z-scaled once (the same values as scaled per row), then the k smallest squared
  // distances, kept sorted (k is small).
  std::vector<double> zq(D);
  for (std::size_t j = 0; j < D; ++j) zq[j] = (x[j] - mean_[j]) / scale_[j];
  std::vector<double> best(k, std::numeric_limits<double>::infinity());
  for (const std::size_t r : *rows) {
    const double* z = z_.data() + r * D;
    double s = 0.0;
    for (std::size_t j = 0; j < D; ++j) {
      const double e = zq[j] - z[j];
      s += e * e;
    }
    if (s < best.back()) {
      best.back() = s;
      for (std::size_t i = k - 1; i > 0 && best[i] < best[i - 1]; --i) std::swap(best[i], best[i - 1]);
    }
  }
  double sum = 0.0;
  for (const double b : best) sum += std::sqrt(b);
  return sum / static_cast<double>(k);
}

double UnknownDetector::Combine(double doubt, double distance) const {
  return 0.5 * (doubt_.Cdf(doubt) + distance_.Cdf(distance));
}

std::vector<double> UnknownDetector::SmoothedScores(std::span<const double> doubt, std::span<const double> distance,
                                                    std::span<const std::uint32_t> group) const {
  if (doubt.size() != distance.size() || doubt.size() != group.size())
    throw std::invalid_argument("unknown detector: calibration parts of different lengths");
  // One smoother per recording, so that a group's windows need not be contiguous.
  std::map<std::uint32_t, UnknownSmoother> smoothers;
  std::vector<double> out(doubt.size());
  for (std::size_t i = 0; i < doubt.size(); ++i) {
    auto it = smoothers.try_emplace(group[i], params_.smoothing_windows).first;
    out[i] = it->second.Step(Combine(doubt[i], distance[i]));
  }
  return out;
}

void UnknownDetector::Calibrate(std::span<const double> doubt, std::span<const double> distance,
                                std::span<const std::uint32_t> group) {
  if (doubt.empty()) throw std::invalid_argument("unknown detector: no calibration window");
  if (doubt.size() != distance.size() || doubt.size() != group.size())
    throw std::invalid_argument("unknown detector: calibration parts of different lengths");
  doubt_ = ScoreTable(std::vector<double>(doubt.begin(), doubt.end()));
  distance_ = ScoreTable(std::vector<double>(distance.begin(), distance.end()));
  score_ = ScoreTable(SmoothedScores(doubt, distance, group));
}

Json UnknownDetector::ToJson() const {
  return Json{{"alpha", params_.alpha},
              {"smoothing_windows", params_.smoothing_windows},
              {"reference_windows", params_.reference_windows},
              {"neighbours", params_.neighbours},
              {"mean", mean_},
              {"scale", scale_},
              {"reference_labels", labels_},
              {"reference", raw_},
              {"doubt_cdf", doubt_.ToJson()},
              {"distance_cdf", distance_.ToJson()},
              {"score_table", score_.ToJson()}};
}

UnknownDetector UnknownDetector::FromJson(const Json& j, std::size_t dim, std::size_t num_classes,
                                          const std::string& where) {
  const auto field = [&](const char* key) -> const Json& {
    if (!j.is_object() || !j.contains(key)) throw std::invalid_argument(fmt::format("{}: missing \"{}\"", where, key));
    return j.at(key);
  };
  const auto count = [&](const char* key) {
    const Json& v = field(key);
    if (!v.is_number_unsigned() || v.get<std::size_t>() == 0 || v.get<std::size_t>() > 1000000)
      throw std::invalid_argument(fmt::format("{}.{}: must be a count from 1 to 1000000", where, key));
    return v.get<std::size_t>();
  };
  const auto numbers = [&](const char* key, std::size_t n) {
    const Json& a = field(key);
    if (!a.is_array() || a.size() != n)
      throw std::invalid_argument(fmt::format("{}.{}: must be an array of {} numbers", where, key, n));
    std::vector<double> out;
    out.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (!a[i].is_number() || !std::isfinite(a[i].get<double>()))
        throw std::invalid_argument(fmt::format("{}.{}[{}]: not a finite number", where, key, i));
      out.push_back(a[i].get<double>());
    }
    return out;
  };
  UnknownDetector d;
  const Json& alpha = field("alpha");
  if (!alpha.is_number() || !(alpha.get<double>() > 0.0 && alpha.get<double>() < 1.0))
    throw std::invalid_argument(fmt::format("{}.alpha: must be in (0, 1)", where));
  d.params_.alpha = alpha.get<double>();
  d.params_.smoothing_windows = count("smoothing_windows");
  d.params_.reference_windows = count("reference_windows");
  d.params_.neighbours = count("neighbours");
  d.mean_ = numbers("mean", dim);
  d.scale_ = numbers("scale", dim);
  for (std::size_t i = 0; i < dim; ++i) {
    if (!(d.scale_[i] > 0.0)) throw std::invalid_argument(fmt::format("{}.scale[{}]: not positive", where, i));
  }
  const Json& labels = field("reference_labels");
  if (!labels.is_array() || labels.empty() || labels.size() > num_classes * d.params_.reference_windows)
    throw std::invalid_argument(
        fmt::format("{}.reference_labels: must hold 1 to {} labels", where, num_classes * d.params_.reference_windows));
  std::vector<std::size_t> per_class(num_classes, 0);
  for (std::size_t i = 0; i < labels.size(); ++i) {
    if (!labels[i].is_number_integer() || labels[i].get<std::int64_t>() < 0 ||
        labels[i].get<std::int64_t>() >= static_cast<std::int64_t>(num_classes))
      throw std::invalid_argument(fmt::format("{}.reference_labels[{}]: not a class index", where, i));
    const auto c = labels[i].get<std::size_t>();
    if (++per_class[c] > d.params_.reference_windows)
      throw std::invalid_argument(
          fmt::format("{}.reference_labels: class {} has more than {} windows", where, c, d.params_.reference_windows));
    d.labels_.push_back(static_cast<std::int32_t>(c));
  }
  d.raw_ = numbers("reference", d.labels_.size() * dim);
  d.doubt_ = ScoreTable::FromJson(field("doubt_cdf"), where + ".doubt_cdf");
  d.distance_ = ScoreTable::FromJson(field("distance_cdf"), where + ".distance_cdf");
  d.score_ = ScoreTable::FromJson(field("score_table"), where + ".score_table");
  if (d.score_.count() == 0 || d.doubt_.count() != d.score_.count() || d.distance_.count() != d.score_.count())
    throw std::invalid_argument(
        fmt::format("{}: the calibration tables must count the same windows, at least one", where));
  d.class_rows_.assign(num_classes, {});
  d.Index();
  return d;
}

// ---- UnknownSmoother

double UnknownSmoother::Step(double score) {
  ring_[next_] = score;
  next_ = (next_ + 1) % ring_.size();
  filled_ = std::min(filled_ + 1, ring_.size());
  // Summed afresh from the oldest kept score: no running error, the same bits in batch and live.
  double sum = 0.0;
  const std::size_t first = (next_ + ring_.size() - filled_) % ring_.size();
  for (std::size_t i = 0; i < filled_; ++i) sum += ring_[(first + i) % ring_.size()];
  return sum / static_cast<double>(filled_);
}

}  // namespace underfoot::models::train
