#include "underfoot/pipelines/recipe_live.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/recipe_data.hpp"

namespace underfoot::pipelines {

RecipeLiveRecognizer::RecipeLiveRecognizer(const RecipeModel& model, const RecipeLiveConfig& options)
    : model_(model), recipe_(model.recipe()), options_(options), classifier_(model) {
  auto segmenter = core::Segmenter::Make(recipe_.segments.config);
  if (!segmenter) throw std::invalid_argument(segmenter.error().message);  // ParseRecipe checked it
  segmenter_ = *segmenter;
  capacity_ = std::size_t{segmenter_.max_length()} + segmenter_.max_lag();
  const std::size_t S = recipe_.streams.size();
  buffers_.resize(S);
  streams_.resize(S);
  timeout_.resize(S);
  gap_.resize(S);
  std::size_t base = 0;
  for (std::size_t s = 0; s < S; ++s) {
    channel_base_.push_back(base);
    base += recipe_.streams[s].channels.size();
    const double period = 1.0 / model.stream_rate_hz[s];
    gap_[s] = 3.0 * period;  // the gap rule of LoadRun
    // A silence shorter than the gap rule would call samples invalid that batch calls valid.
    timeout_[s] =
        options.optional_timeout_s > 0.0 ? std::max(options.optional_timeout_s, gap_[s]) : std::max(1.0, gap_[s]);
  }
  jump_ = options.clock_jump_s > 0.0 ? options.clock_jump_s : std::max(10.0, 10.0 * recipe_.window_s);
  values_.assign(recipe_.channel_names.size(), 0.0);
  stream_valid_.assign(S, 0);
  ring_.assign(recipe_.channel_names.size(), std::vector<double>(capacity_, 0.0));
  linear_.assign(recipe_.channel_names.size(), std::vector<double>(capacity_, 0.0));
  window_.resize(recipe_.channel_names.size());
  counters_.view_windows.assign(model.views.size(), 0);
}

void RecipeLiveRecognizer::ResetClock() {
  for (auto& b : buffers_) b.Clear();
  // `ended` stays: a stream whose input ended (or that has no input) has no more samples on any
  // clock, so the new clock must not wait for it.
  for (auto& s : streams_) {
    s.started = false;
    s.silent = false;
  }
  clock_started_ = false;
  k_ = 0;
  ring_head_ = 0;
  segmenter_.Reset();
  segment_index_ = 0;
  full_.Reset();
  required_.Reset();
  classifier_.Reset();
}

RecipeLiveRecognizer::Verdict RecipeLiveRecognizer::Step(std::size_t stream, double time_s,
                                                         std::span<const double> values, std::vector<LiveRecord>& out) {
  push_start_ = std::chrono::steady_clock::now();
  auto& sc = streams_[stream];
  if (sc.ended) {
    ++sc.after_end;
    return Verdict::kAfterEnd;
  }
  if (!std::isfinite(time_s) || std::any_of(values.begin(), values.end(), [](double v) { return !std::isfinite(v); })) {
    ++sc.non_finite;
    return Verdict::kNonFinite;
  }
  if (sc.started && std::fabs(time_s - sc.last_s) > jump_) {
    // A clock jump: every stream starts over, on the new time base.
    LiveRecord r;
    r.kind = LiveRecord::Kind::kClockReset;
    r.stream = stream;
    r.time_s = time_s;
    r.since_s = sc.last_s;
    out.push_back(r);
    ++counters_.clock_resets;
    ResetClock();
  }
  if (sc.started && time_s == sc.last_s) {
    ++sc.duplicate;
    return Verdict::kDuplicate;
  }
  if (sc.started && time_s < sc.last_s) {
    ++sc.not_increasing;
    return Verdict::kNotIncreasing;
  }
  auto& b = buffers_[stream];
  if (b.size() >= kMaxBufferedSamples) {
    ++b.head;
    ++sc.overflow_dropped;
  }
  if (b.head > 4096 && b.head * 2 > b.t.size()) {
    const std::size_t width = recipe_.streams[stream].channels.size();
    b.t.erase(b.t.begin(), b.t.begin() + static_cast<std::ptrdiff_t>(b.head));
    b.v.erase(b.v.begin(), b.v.begin() + static_cast<std::ptrdiff_t>(b.head * width));
    b.head = 0;
  }
  b.t.push_back(time_s);
  b.v.insert(b.v.end(), values.begin(), values.end());
  if (!sc.started) {
    sc.started = true;
    sc.first_s = time_s;
  }
  if (sc.silent) {
    sc.silent = false;
    LiveRecord r;
    r.kind = LiveRecord::Kind::kStreamBack;
    r.stream = stream;
    r.time_s = time_s;
    out.push_back(r);
  }
  sc.last_s = time_s;
  ++sc.samples;
  Advance(out);
  return Verdict::kAccepted;
}

void RecipeLiveRecognizer::EndStream(std::size_t stream, std::vector<LiveRecord>& out) {
  streams_[stream].ended = true;
  Advance(out);
}

void RecipeLiveRecognizer::Finish(std::vector<LiveRecord>& out) {
  for (auto& s : streams_) s.ended = true;
  Advance(out);
}

double RecipeLiveRecognizer::RequiredNewest() const {
  double newest = std::numeric_limits<double>::infinity();
  for (std::size_t s = 0; s < recipe_.streams.size(); ++s) {
    if (recipe_.streams[s].required) newest = std::min(newest, streams_[s].last_s);
  }
  return newest;
}

void RecipeLiveRecognizer::Advance(std::vector<LiveRecord>& out) {
  const std::size_t S = recipe_.streams.size();
  if (!clock_started_) {
    // The prediction clock starts at the latest first sample of the required streams (LoadRun).
    double t0 = -std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < S; ++s) {
      if (!recipe_.streams[s].required) continue;
      if (!streams_[s].started) return;
      t0 = std::max(t0, streams_[s].first_s);
    }
    clock_started_ = true;
    t0_ = t0;
    k_ = 0;
  }
  const double rate = recipe_.clock_rate_hz;
  for (;;) {
    // The clock's end as LoadRun computes it, from the required streams' newest samples.
    const double t_end = RequiredNewest();
    const double last_k = std::floor((t_end - t0_) * rate + 1e-9);
    if (!(static_cast<double>(k_) <= last_k)) return;
    const double tk = t0_ + static_cast<double>(k_) / rate;
    // Every stream must be able to say what it has at tk.
    for (std::size_t s = 0; s < S; ++s) {
      auto& b = buffers_[s];
      auto& sc = streams_[s];
      while (b.head + 1 < b.t.size() && b.t[b.head + 1] <= tk) ++b.head;
      const bool known_after = b.head + 1 < b.t.size() || (b.size() > 0 && b.t[b.head] > tk);
      if (known_after || sc.ended) continue;
      if (recipe_.streams[s].required) return;  // wait for it
      // An optional stream without a sample after tk: wait, unless it has been silent too long.
      const double ref = sc.started ? sc.last_s : t0_;
      if (!sc.silent && !(t_end - ref > timeout_[s])) return;
      if (!sc.silent) {
        sc.silent = true;
        ++sc.silences;
        LiveRecord r;
        r.kind = LiveRecord::Kind::kStreamSilent;
        r.stream = s;
        r.time_s = t_end;
        r.since_s = ref;
        out.push_back(r);
      }
    }
    // Clock sample k: every stream's value at tk (LoadRun's formula, bit for bit).
    for (std::size_t s = 0; s < S; ++s) {
      const auto& b = buffers_[s];
      const auto& sc = streams_[s];
      const std::size_t width = recipe_.streams[s].channels.size();
      const std::size_t base = channel_base_[s];
      const bool optional = !recipe_.streams[s].required;
      bool ok = b.size() > 0;
      if (ok && optional &&
          (tk < b.t[b.head] || (sc.silent && b.head + 1 >= b.t.size()) ||
           (sc.ended && b.head + 1 >= b.t.size() && tk > b.t[b.head]))) {
        ok = false;  // before its first sample, silent, or after its last
      }
      if (!ok) {
        stream_valid_[s] = 0;
        for (std::size_t c = 0; c < width; ++c) values_[base + c] = 0.0;
        continue;
      }
      const std::size_t j = b.head;
      const bool has_next = j + 1 < b.t.size();
      stream_valid_[s] = has_next && b.t[j + 1] - b.t[j] > gap_[s] && tk > b.t[j] ? 0 : 1;
      for (std::size_t c = 0; c < width; ++c) {
        const double xj = b.v[j * width + c];
        if (recipe_.clock_method == ClockMethod::kHold || !has_next) {
          values_[base + c] = xj;
        } else {
          const double xn = b.v[(j + 1) * width + c];
          const double slope = (xn - xj) / (b.t[j + 1] - b.t[j]);
          values_[base + c] = slope * (tk - b.t[j]) + xj;
        }
      }
    }
    EmitClockSample(out);
    ++k_;
  }
}

void RecipeLiveRecognizer::EmitClockSample(std::vector<LiveRecord>& out) {
  const std::size_t S = recipe_.streams.size();
  bool full_ok = true, required_ok = true;
  for (std::size_t s = 0; s < S; ++s) {
    if (stream_valid_[s] != 0) continue;
    full_ok = false;
    if (recipe_.streams[s].required) required_ok = false;
  }
  const std::uint32_t required = recipe_.RequiredStreams();
  for (std::size_t d = 0; d < recipe_.derived.size(); ++d) {
    const std::size_t ch = recipe_.num_stream_channels + d;
    const double y = recipe_.derived[d].expression.EvaluateOne(values_);
    if (std::isfinite(y)) {
      values_[ch] = y;
    } else {
      values_[ch] = 0.0;
      full_ok = false;
      if ((recipe_.channel_streams[ch] & ~required) == 0) required_ok = false;
    }
  }
  for (std::size_t c = 0; c < ring_.size(); ++c) ring_[c][ring_head_] = values_[c];
  ring_head_ = (ring_head_ + 1) % capacity_;
  ++counters_.clock_samples;
  const std::uint64_t k = k_;
  const core::Segment seg = segmenter_.Step(values_[recipe_.segments.key]);
  // The segment is clock samples [first, k - lag]; a view is valid over it when none of them is
  // invalid for that view.
  const bool full_clean = full_.Step(k, seg, full_ok);
  const bool required_clean = required_.Step(k, seg, required_ok);
  if (!seg) return;
  const std::uint64_t first = k + 1 - seg.lag - seg.length;
  const std::uint64_t index = segment_index_++;
  std::uint32_t valid = 0;
  if (full_clean)
    valid = recipe_.AllStreams();
  else if (required_clean)
    valid = required;
  const RecipeModelView* view = model_.ViewFor(valid);
  if (view == nullptr) {
    ++counters_.skipped_invalid;
    return;
  }
  for (std::size_t c = 0; c < ring_.size(); ++c) {
    if ((recipe_.channel_streams[c] & view->streams) != recipe_.channel_streams[c]) {
      window_[c] = {};
      continue;
    }
    const auto& ring = ring_[c];
    auto& lin = linear_[c];
    // Oldest sample first: the segment starts lag + length places before ring_head_ (the next
    // sample's place).
    std::size_t at = (ring_head_ + capacity_ - seg.lag - seg.length) % capacity_;
    for (std::size_t i = 0; i < seg.length; ++i, at = at + 1 == capacity_ ? 0 : at + 1) lin[i] = ring[at];
    window_[c] = std::span<const double>(lin.data(), seg.length);
  }
  LiveRecord r;
  r.kind = LiveRecord::Kind::kWindow;
  auto& w = r.window;
  w.window = index;
  w.end_sample = static_cast<std::size_t>(k - seg.lag);
  const double rate = recipe_.clock_rate_hz;
  w.start_s = t0_ + static_cast<double>(first) / rate;
  w.end_s = t0_ + static_cast<double>(k - seg.lag) / rate;
  try {
    classifier_.Classify(window_, static_cast<std::size_t>(view - model_.views.data()), w, options_.keep_features);
  } catch (const std::runtime_error&) {
    // A feature that is not finite (FeaturePlan::Compute refuses it): finite samples so large that
    // a sum overflows. Batch prediction refuses such a recording; live, only the windows that hold
    // them are lost (a peer's line must not stop the service). The smoothing state is untouched.
    ++counters_.skipped_non_finite;
    return;
  }
  w.latency_us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - push_start_).count();
  ++counters_.windows;
  ++counters_.view_windows[w.view];
  out.push_back(std::move(r));
}

namespace {

void AppendName(std::string& s, const std::string& name) { s += nlohmann::json(name).dump(); }

/// Appends `"key":{"class":p,...}` with every digit of p (recipe models: the numbers equal the
/// batch path's, bit for bit once parsed).
void AppendExactProbabilities(std::string& s, const char* key, const std::vector<std::string>& classes,
                              std::span<const double> p) {
  fmt::format_to(std::back_inserter(s), "\"{}\":{{", key);
  for (std::size_t c = 0; c < classes.size(); ++c) {
    if (c != 0) s += ',';
    AppendName(s, classes[c]);
    fmt::format_to(std::back_inserter(s), ":{:.17g}", p[c]);
  }
  s += '}';
}

}  // namespace

std::string FormatRecipeRecord(const pipelines::RecipeModel& model, const pipelines::LiveRecord& r) {
  const auto& recipe = model.recipe();
  std::string s;
  using Kind = pipelines::LiveRecord::Kind;
  if (r.kind == Kind::kWindow) {
    const auto& w = r.window;
    const auto& classes = model.classes();
    fmt::format_to(std::back_inserter(s),
                   "{{\"window\":{},\"time_s\":{:.17g},\"start_s\":{:.17g},\"view\":\"{}\",\"label\":", w.window,
                   w.end_s, w.start_s, model.views[w.view].name);
    AppendName(s, classes[static_cast<std::size_t>(w.label)]);
    s += ',';
    AppendExactProbabilities(s, "probabilities", classes, w.probabilities);
    s += ",\"smoothed_label\":";
    AppendName(s, classes[static_cast<std::size_t>(w.smoothed_label)]);
    s += ',';
    AppendExactProbabilities(s, "smoothed", classes, w.smoothed);
    if (!std::isnan(w.p_value))
      fmt::format_to(std::back_inserter(s), ",\"p_value\":{:.17g},\"unknown\":{}", w.p_value, w.unknown);
    fmt::format_to(std::back_inserter(s), ",\"latency_us\":{:.2f}}}\n", w.latency_us);
    return s;
  }
  const std::string& stream = recipe.streams[r.stream].name;
  if (r.kind == Kind::kStreamSilent) {
    fmt::format_to(std::back_inserter(s),
                   "{{\"event\":\"stream_silent\",\"stream\":\"{}\",\"time_s\":{:.17g},\"last_sample_s\":{:.17g},"
                   "\"view\":\"{}\"}}\n",
                   stream, r.time_s, r.since_s, model.FindView("required") ? "required" : "none");
  } else if (r.kind == Kind::kStreamBack) {
    fmt::format_to(std::back_inserter(s), "{{\"event\":\"stream_back\",\"stream\":\"{}\",\"time_s\":{:.17g}}}\n",
                   stream, r.time_s);
  } else {
    fmt::format_to(std::back_inserter(s),
                   "{{\"event\":\"clock_reset\",\"stream\":\"{}\",\"time_s\":{:.17g},\"previous_s\":{:.17g}}}\n",
                   stream, r.time_s, r.since_s);
  }
  return s;
}

// ---- Lines

RecipeLineParser::RecipeLineParser(const Recipe& recipe, std::optional<std::size_t> stream)
    : recipe_(recipe),
      stream_(stream),
      layouts_(recipe.streams.size()),
      first_line_seen_(recipe.streams.size(), false) {
  for (std::size_t s = 0; s < recipe.streams.size(); ++s) {
    auto& l = layouts_[s];
    const auto& spec = recipe.streams[s];
    if (!spec.columns.empty()) {
      // The files have no header and the recipe names their columns: a replayed file's lines are
      // in that order (a header line, if one comes, still maps the columns by name).
      const auto at = [&](const std::string& name) {
        return static_cast<std::size_t>(std::find(spec.columns.begin(), spec.columns.end(), name) -
                                        spec.columns.begin());
      };
      l.header = true;
      l.fields = spec.columns.size();
      l.time_field = at(spec.time_column);
      for (const auto& c : spec.channels) l.channel_field.push_back(at(c));
      continue;
    }
    l.fields = 1 + spec.channels.size();
    l.time_field = 0;
    for (std::size_t c = 0; c < spec.channels.size(); ++c) l.channel_field.push_back(1 + c);
  }
}

RecipeLineParser::Result RecipeLineParser::Parse(std::string_view line) {
  Result r;
  using Problem = Result::Problem;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  line = WithoutByteOrderMark(line);  // a replayed file may begin with one
  if (line.empty() || line.front() == '#') return r;
  // A stream's own input is split at its delimiter (streams.*.delimiter); a shared input's lines
  // are comma-separated, the stream name first.
  SplitFields(line, stream_ ? recipe_.streams[*stream_].delimiter : ',', fields_);
  std::size_t first = 0;  // first field after the stream name
  std::size_t s = 0;
  if (stream_) {
    s = *stream_;
  } else {
    const std::string_view name = fields_[0];
    while (s < recipe_.streams.size() && recipe_.streams[s].name != name) ++s;
    if (s == recipe_.streams.size()) {
      r.status = Status::kBad;
      r.problem = Problem::kUnknownStream;
      r.column = 1;
      r.error = fmt::format("\"{}\" is not a stream of the model's recipe", io::ShownText(std::string(name)));
      return r;
    }
    first = 1;
  }
  const auto& spec = recipe_.streams[s];
  if (spec.trailing_delimiter && fields_.size() > first + 1 && fields_.back().empty()) fields_.pop_back();
  auto& layout = layouts_[s];
  const std::size_t n = fields_.size() - first;
  // A first line whose time field is not a number is a header: columns by name from here on. (A
  // shared-input line with nothing after the stream name has no time field: a field count error.)
  // With the recipe's columns the time field is where they put it.
  if (!first_line_seen_[s] && n > 0) {
    first_line_seen_[s] = true;
    double probe = 0.0;
    const auto f = fields_[first + (layout.time_field < n ? layout.time_field : 0)];
    const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), probe);
    if (ec != std::errc() || ptr != f.data() + f.size()) {
      Layout l;
      l.header = true;
      l.fields = n;
      const auto find = [&](const std::string& name) -> std::optional<std::size_t> {
        for (std::size_t i = first; i < fields_.size(); ++i) {
          if (fields_[i] == name) return i - first;
        }
        return std::nullopt;
      };
      const auto t = find(spec.time_column);
      if (!t) {
        r.status = Status::kBad;
        r.problem = Problem::kHeader;
        r.column = first + 1;
        r.error = fmt::format("header of stream {}: no column \"{}\" (its time column)", spec.name, spec.time_column);
        return r;
      }
      l.time_field = *t;
      for (const auto& c : spec.channels) {
        const auto at = find(c);
        if (!at) {
          r.status = Status::kBad;
          r.problem = Problem::kHeader;
          r.column = first + 1;
          r.error = fmt::format("header of stream {}: no column \"{}\"", spec.name, c);
          return r;
        }
        l.channel_field.push_back(*at);
      }
      layout = std::move(l);
      r.status = Status::kHeader;
      r.stream = s;
      return r;
    }
  }
  if (n != layout.fields) {
    r.status = Status::kBad;
    r.problem = Problem::kFieldCount;
    r.column = fields_.size();
    r.error = fmt::format("{} fields where stream {} has {}{}", n, spec.name, layout.fields,
                          layout.header ? (spec.columns.empty() ? " (its header)" : " (its recipe columns)")
                                        : fmt::format(" (time and {} channels)", spec.channels.size()));
    return r;
  }
  const auto number = [&](std::size_t field, double& v) {
    const auto f = fields_[first + field];
    const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), v);
    const bool is_number = ec == std::errc() && ptr == f.data() + f.size() && !f.empty();
    if (spec.skip_missing_rows && ((!is_number && IsMissingCell(f)) || (is_number && !std::isfinite(v)))) {
      // streams.*.missing = "skip_row": the line is dropped as the batch reader drops the row.
      r.status = Status::kMissing;
      r.column = first + field + 1;
      return false;
    }
    if (!is_number) {
      r.status = Status::kBad;
      r.problem = Problem::kNotANumber;
      r.column = first + field + 1;
      r.error = fmt::format("field {}: \"{}\" is not a number", first + field + 1, io::ShownText(std::string(f)));
      return false;
    }
    if (!std::isfinite(v)) {
      r.status = Status::kBad;
      r.problem = Problem::kNonFinite;
      r.column = first + field + 1;
      r.error = fmt::format("field {}: {} is not a finite value", first + field + 1, io::ShownText(std::string(f)));
      return false;
    }
    return true;
  };
  double t = 0.0;
  if (!number(layout.time_field, t)) return r;
  values_.resize(spec.channels.size());
  for (std::size_t c = 0; c < spec.channels.size(); ++c) {
    if (!number(layout.channel_field[c], values_[c])) return r;
  }
  r.status = Status::kSample;
  r.stream = s;
  r.time_s = t * spec.time_scale;
  r.values = values_;
  return r;
}

}  // namespace underfoot::pipelines
