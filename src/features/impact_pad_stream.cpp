// The causal joint segmenter of the impact pad and its batch driver (docs/impact_pad.md).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <stdexcept>

#include "underfoot/features/impact_pad_features.hpp"

namespace underfoot::features {
namespace {

/// Resting level and noise of one sensor's activity value: learned from the first frames, then
/// followed by exponential forgetting while out of contact.
struct RestModel {
  double mean = 0, var = 0;
  std::size_t n = 0;
  void Learn(double a) {  // Welford
    ++n;
    const double d = a - mean;
    mean += d / static_cast<double>(n);
    var += (d * (a - mean) - var) / static_cast<double>(n);
  }
  void Follow(double a, double alpha) {
    const double d = a - mean;
    mean += alpha * d;
    var = (1 - alpha) * (var + alpha * d * d);
  }
  /// |a - mean| / noise, or only the rise (a - mean)^+ / noise for a one-sided sensor.
  [[nodiscard]] double Score(double a, double floor, bool one_sided) const {
    if (!std::isfinite(a)) return 0.0;
    const double d = one_sided ? std::max(0.0, a - mean) : std::abs(a - mean);
    return d / std::max(std::sqrt(std::max(var, 0.0)), floor);
  }
};

/// Load only raises the cells' pressure and an impact only adds sound; the accelerometer and the
/// capacitance move either way.
constexpr std::array<bool, kImpactSensorCount> kOneSided = {true, true, false, false};

/// After a dropped over-long contact the resting levels are learned again over this long a window
/// (s): longer than one step cycle, so it holds rest frames even if impacts go on meanwhile.
constexpr double kRelearnS = 2.5;

/// Resting level and noise from a window that may contain contacts: for a one-sided sensor (load
/// only raises it) the 10th percentile and the spread of the frames up to the 30th; otherwise the
/// median and 1.4826 x the median absolute deviation.
RestModel RobustRest(const std::vector<std::array<double, kImpactSensorCount>>& window, std::size_t sensor,
                     bool one_sided) {
  std::vector<double> v;
  for (const auto& a : window)
    if (std::isfinite(a[sensor])) v.push_back(a[sensor]);
  RestModel m;
  if (v.size() < 4) return m;
  std::sort(v.begin(), v.end());
  const auto q = [&](double p) { return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))]; };
  m.n = v.size();
  if (one_sided) {
    m.mean = q(0.10);
    const std::size_t k = std::max<std::size_t>(3, static_cast<std::size_t>(0.3 * static_cast<double>(v.size())));
    double mu = 0, ss = 0;
    for (std::size_t i = 0; i < k; ++i) mu += v[i] / static_cast<double>(k);
    for (std::size_t i = 0; i < k; ++i) ss += (v[i] - mu) * (v[i] - mu) / static_cast<double>(k);
    m.var = ss;
  } else {
    m.mean = q(0.5);
    std::vector<double> dev;
    for (const double x : v) dev.push_back(std::abs(x - m.mean));
    std::sort(dev.begin(), dev.end());
    const double mad = 1.4826 * dev[dev.size() / 2];
    m.var = mad * mad;
  }
  return m;
}

struct Pending {
  double onset_s, offset_s;
  std::array<bool, kImpactSensorCount> triggered;
};

}  // namespace

struct ImpactPadStream::Impl {
  ImpactPadFeatureConfig config;
  double history_s;
  ImpactFeatureComputer computer;
  std::vector<core::ImpactPadSlowFrame> slow;
  std::vector<core::ImpactPadFastFrame> fast;
  ImpactPadStreamCounters counters;
  // Fast frames since the previous slow frame.
  double interval_sq = 0, interval_cap = 0;
  std::size_t interval_n = 0;
  std::array<RestModel, kImpactSensorCount> rest{};
  std::array<double, kImpactSensorCount> floors{};
  double first_time = std::numeric_limits<double>::quiet_NaN();
  // Contact state.
  enum class State { kLearning, kRelearning, kIdle, kContact } state = State::kLearning;
  std::size_t learned = 0;                                      // frames learned in the current kLearning phase
  std::vector<std::array<double, kImpactSensorCount>> relearn;  // activities of the kRelearning window
  bool armed = true;  // false after relearning until off_frames quiet frames were seen
  double onset_s = 0, load_onset_s = 0, last_active_s = 0;
  bool has_load_onset = false;
  int quiet = 0;
  std::array<bool, kImpactSensorCount> triggered{};
  std::deque<Pending> pending;
  // The last emitted segment (indices into slow / fast).
  std::size_t last_slow_begin = 0, last_slow_end = 0, last_fast_begin = 0, last_fast_end = 0;
  ImpactSegmentView last_view{};

  Impl(const ImpactPadFeatureConfig& c, double history) : config(c), history_s(history), computer(c) {
    const double need = c.max_contact_s + 2 * c.margin_s + 1.0;
    if (!(history >= need))
      throw std::invalid_argument(fmt::format(
          "impact-pad stream: history_s {} must be at least max_contact_s + 2 margins + 1 s = {}", history, need));
    floors = {c.tactile_noise_floor_kpa, c.acoustic_noise_floor, c.accel_noise_floor_g, c.capacitive_noise_floor};
    slow.reserve(static_cast<std::size_t>(2 * history * c.slow_rate_hz) + 16);
    fast.reserve(static_cast<std::size_t>(2 * history * c.fast_rate_hz) + 16);
  }

  void Reset() {
    slow.clear();
    fast.clear();
    counters = {};
    interval_sq = interval_cap = 0;
    interval_n = 0;
    rest = {};
    first_time = std::numeric_limits<double>::quiet_NaN();
    state = State::kLearning;
    learned = 0;
    relearn.clear();
    armed = true;
    has_load_onset = false;
    quiet = 0;
    triggered = {};
    pending.clear();
    last_view = {};
  }

  // Drops history older than history_s before `now`, in chunks (amortised O(1) per frame).
  template <class Frame>
  static void Trim(std::vector<Frame>& v, double now, double keep) {
    if (v.size() < 64 || v.front().time_s >= now - 2 * keep) return;
    const auto it =
        std::lower_bound(v.begin(), v.end(), now - keep, [](const Frame& f, double t) { return f.time_s < t; });
    v.erase(v.begin(), it);
  }

  void StepFast(const core::ImpactPadFastFrame& f) {
    const std::size_t index = counters.fast_frames;
    if (!std::isfinite(f.time_s) || !std::isfinite(f.acoustic) || !std::isfinite(f.capacitive))
      throw std::invalid_argument(
          fmt::format("impact-pad stream: fast frame {} (t = {} s): non-finite value (time {}, acoustic {}, "
                      "capacitive {})",
                      index, f.time_s, f.time_s, f.acoustic, f.capacitive));
    if (!fast.empty() && !(f.time_s > fast.back().time_s))
      throw std::invalid_argument(
          fmt::format("impact-pad stream: fast frame {}: time {} s is not after the previous {} s", index, f.time_s,
                      fast.back().time_s));
    if (!slow.empty() && f.time_s < slow.back().time_s - 1.0 / config.slow_rate_hz)
      throw std::invalid_argument(
          fmt::format("impact-pad stream: fast frame {}: time {} s arrives after the slow frame at {} s (frames "
                      "must come in time order)",
                      index, f.time_s, slow.back().time_s));
    ++counters.fast_frames;
    fast.push_back(f);
    interval_sq += static_cast<double>(f.acoustic) * f.acoustic;
    interval_cap += f.capacitive;
    ++interval_n;
  }

  std::optional<ImpactPadImpact> StepSlow(const core::ImpactPadSlowFrame& f) {
    const std::size_t index = counters.slow_frames;
    bool finite = std::isfinite(f.time_s) && std::isfinite(f.temperature_c);
    for (const float v : f.tactile_kpa) finite = finite && std::isfinite(v);
    for (const float v : f.accel_g) finite = finite && std::isfinite(v);
    if (!finite)
      throw std::invalid_argument(
          fmt::format("impact-pad stream: slow frame {} (t = {} s): non-finite value", index, f.time_s));
    if (!slow.empty() && !(f.time_s > slow.back().time_s))
      throw std::invalid_argument(
          fmt::format("impact-pad stream: slow frame {}: time {} s is not after the previous {} s", index, f.time_s,
                      slow.back().time_s));
    ++counters.slow_frames;
    if (std::isnan(first_time)) first_time = std::min(f.time_s, fast.empty() ? f.time_s : fast.front().time_s);
    Trim(slow, f.time_s, history_s);
    Trim(fast, f.time_s, history_s);
    slow.push_back(f);

    // Activity of each sensor in this frame.
    std::array<double, kImpactSensorCount> activity{};
    double load = 0;
    for (const float v : f.tactile_kpa) load += v;
    activity[0] = load;
    activity[1] = interval_n > 0 ? std::sqrt(interval_sq / static_cast<double>(interval_n))
                                 : std::numeric_limits<double>::quiet_NaN();
    activity[2] =
        std::sqrt(static_cast<double>(f.accel_g[0]) * f.accel_g[0] + static_cast<double>(f.accel_g[1]) * f.accel_g[1] +
                  static_cast<double>(f.accel_g[2]) * f.accel_g[2]);
    activity[3] =
        interval_n > 0 ? interval_cap / static_cast<double>(interval_n) : std::numeric_limits<double>::quiet_NaN();
    interval_sq = interval_cap = 0;
    interval_n = 0;

    std::array<double, kImpactSensorCount> score{};
    double top = 0;
    for (std::size_t s = 0; s < kImpactSensorCount; ++s) {
      score[s] = state == State::kLearning || state == State::kRelearning
                     ? 0.0
                     : rest[s].Score(activity[s], floors[s], kOneSided[s]);
      top = std::max(top, score[s]);
    }
    const double t = f.time_s;
    const double load_score = std::max(score[0], score[3]);  // the sensors that read the contact state itself
    switch (state) {
      case State::kLearning:
        for (std::size_t s = 0; s < kImpactSensorCount; ++s)
          if (std::isfinite(activity[s])) rest[s].Learn(activity[s]);
        if (++learned >= static_cast<std::size_t>(config.rest_frames)) state = State::kIdle;
        break;
      case State::kRelearning:
        relearn.push_back(activity);
        if (static_cast<double>(relearn.size()) >= kRelearnS * config.slow_rate_hz) {
          for (std::size_t s = 0; s < kImpactSensorCount; ++s) rest[s] = RobustRest(relearn, s, kOneSided[s]);
          relearn.clear();
          state = State::kIdle;
          armed = false;  // possibly in the middle of a press: wait for a quiet frame first
          quiet = 0;
        }
        break;
      case State::kIdle:
        if (!armed) {
          quiet = top < config.off_score ? quiet + 1 : 0;
          armed = quiet >= config.off_frames;
        } else if (top > config.on_score) {
          state = State::kContact;
          onset_s = last_active_s = t;
          has_load_onset = load_score > config.on_score;
          load_onset_s = t;
          quiet = 0;
          triggered = {};
          for (std::size_t s = 0; s < kImpactSensorCount; ++s) triggered[s] = score[s] > config.on_score;
        } else if (top < config.off_score) {
          for (std::size_t s = 0; s < kImpactSensorCount; ++s)
            if (std::isfinite(activity[s])) rest[s].Follow(activity[s], config.rest_alpha);
        }
        break;
      case State::kContact:
        for (std::size_t s = 0; s < kImpactSensorCount; ++s) triggered[s] = triggered[s] || score[s] > config.on_score;
        if (!has_load_onset && load_score > config.on_score) has_load_onset = true, load_onset_s = t;
        if (top < config.off_score) {
          ++quiet;
        } else {
          quiet = 0;
          last_active_s = t;
        }
        if (t - onset_s > config.max_contact_s) {
          // Not an impact, or a lasting change of a resting level (the pad re-seated, a baseline
          // step): learn the resting levels again from the next frames.
          ++counters.too_long;
          state = State::kRelearning;
          relearn.clear();
        } else if (quiet >= config.off_frames) {
          state = State::kIdle;
          ++counters.contacts;
          const double start = has_load_onset ? load_onset_s : onset_s;
          if (last_active_s - start + 1.0 / config.slow_rate_hz < config.min_contact_s)
            ++counters.too_short;
          else
            pending.push_back({start, last_active_s, triggered});
        }
        break;
    }

    if (pending.empty() || t < pending.front().offset_s + config.margin_s) return std::nullopt;
    const Pending p = pending.front();
    pending.pop_front();
    ImpactPadImpact impact;
    impact.onset_s = p.onset_s;
    impact.offset_s = p.offset_s;
    impact.start_s = p.onset_s - config.margin_s;
    impact.end_s = p.offset_s + config.margin_s;
    impact.triggered = p.triggered;
    if (impact.start_s < first_time || impact.start_s < slow.front().time_s) {
      ++counters.truncated;
      return std::nullopt;
    }
    const auto by_time = [](const auto& frame, double time) { return frame.time_s < time; };
    last_slow_begin =
        static_cast<std::size_t>(std::lower_bound(slow.begin(), slow.end(), impact.start_s, by_time) - slow.begin());
    last_slow_end =
        static_cast<std::size_t>(std::upper_bound(slow.begin(), slow.end(), impact.end_s,
                                                  [](double time, const auto& frame) { return time < frame.time_s; }) -
                                 slow.begin());
    last_fast_begin =
        static_cast<std::size_t>(std::lower_bound(fast.begin(), fast.end(), impact.start_s, by_time) - fast.begin());
    last_fast_end =
        static_cast<std::size_t>(std::upper_bound(fast.begin(), fast.end(), impact.end_s,
                                                  [](double time, const auto& frame) { return time < frame.time_s; }) -
                                 fast.begin());
    last_view = {
        std::span<const core::ImpactPadSlowFrame>(slow.data() + last_slow_begin, last_slow_end - last_slow_begin),
        std::span<const core::ImpactPadFastFrame>(fast.data() + last_fast_begin, last_fast_end - last_fast_begin),
        impact.start_s,
        impact.onset_s,
        impact.offset_s,
        impact.end_s};
    computer.Compute(last_view, impact.features);
    ++counters.impacts;
    return impact;
  }

  void Finish() {
    counters.truncated += pending.size();
    pending.clear();
    if (state == State::kContact) ++counters.truncated;
    state = State::kIdle;
  }
};

ImpactPadStream::ImpactPadStream(const ImpactPadFeatureConfig& config, double history_s)
    : impl_(std::make_unique<Impl>(config, history_s)) {}
ImpactPadStream::~ImpactPadStream() = default;
void ImpactPadStream::StepFast(const core::ImpactPadFastFrame& frame) { impl_->StepFast(frame); }
std::optional<ImpactPadImpact> ImpactPadStream::StepSlow(const core::ImpactPadSlowFrame& frame) {
  return impl_->StepSlow(frame);
}
void ImpactPadStream::Finish() { impl_->Finish(); }
void ImpactPadStream::Reset() { impl_->Reset(); }
const ImpactPadStreamCounters& ImpactPadStream::counters() const { return impl_->counters; }
ImpactSegmentView ImpactPadStream::LastSegment() const { return impl_->last_view; }
ImpactFeatureComputer& ImpactPadStream::computer() { return impl_->computer; }

void ExtractImpacts(
    const ImpactPadFeatureConfig& config, std::span<const core::ImpactPadSlowFrame> slow,
    std::span<const core::ImpactPadFastFrame> fast,
    const std::function<void(const ImpactPadImpact&, const ImpactSegmentView&, ImpactFeatureComputer&)>& on_impact,
    ImpactPadStreamCounters* counters) {
  double span_s = 8.0;
  span_s = std::max(span_s, config.max_contact_s + 2 * config.margin_s + 1.0);
  ImpactPadStream stream(config, span_s);
  std::size_t m = 0;
  for (const auto& s : slow) {
    while (m < fast.size() && fast[m].time_s < s.time_s) stream.StepFast(fast[m++]);
    if (const auto impact = stream.StepSlow(s)) on_impact(*impact, stream.LastSegment(), stream.computer());
  }
  stream.Finish();
  if (counters != nullptr) *counters = stream.counters();
}

}  // namespace underfoot::features
