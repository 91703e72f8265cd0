// `underfoot stream` as a service (docs/stream.md): inputs, framing, handlers per model kind,
// health counters, signals.
#include "stream_service.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <system_error>
#include <vector>

#include "live_learning.hpp"
#include "underfoot/io/byte_source.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/line_outlet.hpp"
#include "underfoot/io/model_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"
#include "underfoot/pipelines/foot_force.hpp"
#include "underfoot/pipelines/impact_pad_model.hpp"
#include "underfoot/pipelines/recipe_live.hpp"
#include "underfoot/pipelines/recipe_model.hpp"
#include "underfoot/pipelines/wheel_energy_model.hpp"

namespace underfoot::cli {
namespace {

using Json = nlohmann::ordered_json;

/// Bad lines shown on stderr before the rest are only counted.
constexpr std::uint64_t kShownBadLines = 10;
/// The longest text line accepted; the impact pad's slow frames are about 200 bytes.
constexpr std::size_t kMaxStreamLine = 4096;

std::atomic<bool> g_stop{false};
std::atomic<int> g_stop_signal{0};  // the signal that asked to stop
std::atomic<bool> g_health{false};

/// Appends a class name as a JSON string. Names hold no control characters (io::CheckName, run by
/// every model loader), so a name without a quote or a backslash is written as it is; any other
/// goes through nlohmann::json, the one JSON writer, which escapes it.
void AppendJsonName(std::string& s, const std::string& name) {
  const bool plain =
      name.find_first_of("\"\\") == std::string::npos &&
      std::none_of(name.begin(), name.end(), [](char c) { return static_cast<unsigned char>(c) < 0x20; });
  if (plain) {
    s += '"';
    s += name;
    s += '"';
  } else {
    s += nlohmann::json(name).dump();
  }
}

/// `"name":{"class":p,...}` for the model's classes, appended.
void AppendClassProbabilities(std::string& s, const std::vector<std::string>& classes, std::span<const double> p) {
  s += '{';
  for (std::size_t c = 0; c < classes.size(); ++c) {
    if (c != 0) s += ',';
    AppendJsonName(s, classes[c]);
    fmt::format_to(std::back_inserter(s), ":{:.4f}", p[c]);
  }
  s += '}';
}

extern "C" void OnStopSignal(int signal) {
  g_stop_signal.store(signal);
  g_stop.store(true);
}
extern "C" void OnHealthSignal(int /*signal*/) { g_health.store(true); }

/// Installs the handlers without SA_RESTART, so a blocking poll returns at once; restores the
/// previous ones on destruction. SIGHUP (the terminal or the supervisor went away) stops the
/// service like SIGTERM; SIGPIPE is ignored, so a reader that went away is an EPIPE write error.
class SignalScope {
 public:
  SignalScope() {
    g_stop.store(false);
    g_stop_signal.store(0);
    g_health.store(false);
    Install(SIGINT, &OnStopSignal, 0);
    Install(SIGTERM, &OnStopSignal, 1);
    Install(SIGUSR1, &OnHealthSignal, 2);
    struct sigaction ignore {};
    ignore.sa_handler = SIG_IGN;
    ::sigaction(SIGPIPE, &ignore, &old_[3]);
    Install(SIGHUP, &OnStopSignal, 4);
  }
  ~SignalScope() {
    ::sigaction(SIGINT, &old_[0], nullptr);
    ::sigaction(SIGTERM, &old_[1], nullptr);
    ::sigaction(SIGUSR1, &old_[2], nullptr);
    ::sigaction(SIGPIPE, &old_[3], nullptr);
    ::sigaction(SIGHUP, &old_[4], nullptr);
  }
  SignalScope(const SignalScope&) = delete;
  SignalScope& operator=(const SignalScope&) = delete;

 private:
  void Install(int signal, void (*handler)(int), int slot) {
    struct sigaction a {};
    a.sa_handler = handler;
    sigemptyset(&a.sa_mask);
    a.sa_flags = 0;
    ::sigaction(signal, &a, &old_[slot]);
  }
  std::array<struct sigaction, 5> old_{};
};

/// Resident and peak resident memory of this process, KiB (/proc/self/status; 0 where absent).
std::pair<std::uint64_t, std::uint64_t> ResidentKib() {
  std::ifstream in("/proc/self/status");
  std::string key;
  std::uint64_t rss = 0, hwm = 0;
  while (in >> key) {
    if (key == "VmRSS:")
      in >> rss;
    else if (key == "VmHWM:")
      in >> hwm;
    in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return {rss, hwm};
}

/// Running count, mean, population variance, minimum and maximum of one channel: Welford's update
/// (Welford 1962; Knuth TAOCP vol. 2, 4.2.2 eq. 15-16): mean_k = mean_{k-1} + (x - mean_{k-1}) / k,
/// M2_k = M2_{k-1} + (x - mean_{k-1}) (x - mean_k), variance = M2 / n.
class RunningStats {
 public:
  void Add(double x) {
    ++n_;
    const double d = x - mean_;
    mean_ += d / static_cast<double>(n_);
    m2_ += d * (x - mean_);
    if (n_ == 1 || x < min_) min_ = x;
    if (n_ == 1 || x > max_) max_ = x;
  }
  [[nodiscard]] Json ToJson(const char* name) const {
    return Json{{"name", name}, {"count", n_}, {"mean", mean_}, {"variance", n_ ? m2_ / static_cast<double>(n_) : 0.0},
                {"min", min_},  {"max", max_}};
  }

 private:
  std::uint64_t n_ = 0;
  double mean_ = 0.0, m2_ = 0.0, min_ = 0.0, max_ = 0.0;
};

/// Reports the first kShownBadLines problems on stderr, then only counts them.
class BadLineReporter {
 public:
  BadLineReporter(std::string source, bool quiet, const char* unit = "lines")
      : source_(std::move(source)), quiet_(quiet), unit_(unit) {}
  void Report(const std::string& where_and_what) {
    ++shown_;
    if (quiet_ || shown_ > kShownBadLines + 1) return;
    if (shown_ == kShownBadLines + 1) {
      std::fprintf(stderr, "%s: further bad %s are skipped and counted, not shown\n", source_.c_str(), unit_);
      return;
    }
    std::fprintf(stderr, "%s:%s\n", source_.c_str(), where_and_what.c_str());
  }

 private:
  std::string source_;
  bool quiet_;
  const char* unit_;
  std::uint64_t shown_ = 0;
};

/// The foot-force stream: text lines ("left,right" or "seq,left,right") or binary frames of 2
/// channels, sequence-checked; samples go to the FootForceRecognizer.
class FootForceHandler final : public StreamHandler {
 public:
  FootForceHandler(const std::string& model_path, std::uint32_t max_fill, bool binary, const std::string& source,
                   bool quiet)
      : model_(pipelines::LoadFootForceModel(model_path)),
        recognizer_(model_),
        bad_(source, quiet, binary ? "frames" : "lines"),
        max_fill_(max_fill),
        binary_(binary) {}

  void OnLine(std::string_view line, std::uint64_t line_no, const EmitLine& emit) override {
    lines_ = line_no;
    const auto r = io::ParseFootForceStreamLine(line, model_.features.adc_max);
    using Status = io::FootForceStreamLine::Status;
    if (r.status != Status::kOk) {
      ++(r.status == Status::kMalformed ? malformed_ : out_of_range_);
      bad_.Report(fmt::format("{}:{}: {}; line skipped", line_no, r.column, r.error));
      // With a sequence number the missing sample shows as a gap at the next good line; without
      // one the line may be noise rather than a sample, so the stride goes on (docs/stream.md).
      return;
    }
    at_key_ = "line";
    at_ = line_no;
    if (r.has_sequence && !Sequence(r.sequence, 1)) return;
    Sample(r.left, r.right, emit);
  }

  [[nodiscard]] bool AcceptsFrames() const override { return true; }

  void OnFrame(const core::SampleFrame& f, std::uint64_t frame_no, const EmitLine& emit) override {
    frames_ = frame_no;
    frame_rows_ += f.rows;
    if (f.channels != 2) {
      ++wrong_channels_;
      dropped_rows_ += f.rows;
      bad_.Report(fmt::format("frame {}: {} channels, a foot_force stream has 2 (left, right); frame dropped", frame_no,
                              f.channels));
      return;
    }
    if (!Sequence(f.sequence, f.rows)) {
      dropped_rows_ += f.rows;
      return;
    }
    const auto adc_max = static_cast<std::int32_t>(model_.features.adc_max);
    for (std::size_t row = 0; row < f.rows; ++row) {
      const std::int32_t left = f.Sample(row, 0), right = f.Sample(row, 1);
      if (left < 0 || right < 0 || left > adc_max || right > adc_max) {
        ++out_of_range_;
        bad_.Report(fmt::format(
            "frame {} (seq {}), row {}: left {} right {} outside the ADC range 0..{}; treated as a missing sample",
            frame_no, f.sequence, row, left, right, adc_max));
        ++hole_;
        continue;
      }
      at_key_ = "frame";
      at_ = frame_no;
      Sample(left, right, emit);
    }
  }

  void OnDisconnect() override {
    // With sequence numbers the next row's gap tells how much the outage took (a hole like any
    // other); without them it is unknown, so the stride starts over now.
    if (!sequence_.counters().accepted_rows) Invalidate();
  }

  void AppendHealth(Json& h) const override {
    const auto& s = sequence_.counters();
    auto& in = h["input"];
    in["samples"] = samples_;
    in["malformed"] = malformed_;
    in["out_of_range"] = out_of_range_;
    in["frame_rows"] = frame_rows_;
    in["wrong_channels"] = wrong_channels_;
    in["dropped_rows"] = dropped_rows_;
    in["gaps"] = s.gaps;
    in["missed_samples"] = s.missed_rows;
    in["repeated"] = s.repeated;
    in["late"] = s.late;
    in["sequenced_rows"] = s.accepted_rows;
    in["filled_samples"] = filled_;
    h["recognizer"] = Json{{"kind", "foot_force"}, {"strides", strides_}, {"resets", resets_}, {"max_fill", max_fill_}};
    h["channels"] = Json::array({left_.ToJson("left"), right_.ToJson("right")});
  }

  [[nodiscard]] std::string Summary(double wall_s) const override {
    const auto& s = sequence_.counters();
    return fmt::format(
        "stream: {} {}, {} samples, {} strides recognised, {} bad {} skipped ({} malformed, {} out of range); "
        "sequence: {} gaps ({} "
        "samples missed, {} filled by interpolation), {} repeated, {} late; {} stride(s) dropped by resets; {:.0f} "
        "samples/s\n",
        binary_ ? frames_ : lines_, binary_ ? "frames" : "lines", samples_, strides_,
        binary_ ? wrong_channels_ + s.repeated + s.late : malformed_ + out_of_range_, binary_ ? "frames" : "lines",
        malformed_, out_of_range_, s.gaps, s.missed_rows, filled_, s.repeated, s.late, resets_,
        wall_s > 0 ? static_cast<double>(samples_) / wall_s : 0.0);
  }
  [[nodiscard]] std::uint64_t Recognitions() const override { return strides_; }

 private:
  // Applies the sequence rule; false: the rows are dropped (repeated or late).
  bool Sequence(std::uint32_t sequence, std::uint32_t rows) {
    switch (sequence_.Offer(sequence, rows)) {
      case core::SequenceVerdict::kInOrder:
        return true;
      case core::SequenceVerdict::kGap:
        bad_.Report(fmt::format("seq {}: {} sample(s) missing before it", sequence, sequence_.Missed()));
        hole_ += sequence_.Missed();
        return true;
      case core::SequenceVerdict::kRepeated:
        bad_.Report(fmt::format("seq {}: repeated; dropped", sequence));
        return false;
      case core::SequenceVerdict::kLate:
        bad_.Report(
            fmt::format("seq {}: older than the expected {} (out of order); dropped", sequence, sequence_.Expected()));
        return false;
    }
    return false;
  }

  // The samples around a long hole no longer form a stride on a uniform clock: start over.
  void Invalidate() {
    recognizer_.Reset();
    ++resets_;
    has_last_ = false;
  }

  // A received sample. A hole of at most max_fill samples before it (sequence gap or out-of-range
  // rows) is bridged by linear interpolation between the samples on either side, so one damaged
  // frame does not cost the stride; a longer hole, or a disconnect without sequence numbers,
  // starts the recognizer over.
  void Sample(std::int32_t left, std::int32_t right, const EmitLine& emit) {
    if (hole_ > 0) {
      if (hole_ <= max_fill_ && has_last_) {
        const double n = static_cast<double>(hole_) + 1.0;
        for (std::uint64_t k = 1; k <= hole_; ++k) {
          const double t = static_cast<double>(k) / n;
          const auto l = static_cast<std::int32_t>(std::lround(last_left_ + t * (left - last_left_)));
          const auto r = static_cast<std::int32_t>(std::lround(last_right_ + t * (right - last_right_)));
          ++filled_;
          ++filled_since_;
          Step(l, r, emit);
        }
      } else {
        Invalidate();
      }
      hole_ = 0;
    }
    ++samples_;
    left_.Add(left);
    right_.Add(right);
    last_left_ = left;
    last_right_ = right;
    has_last_ = true;
    Step(left, right, emit);
  }

  void Step(std::int32_t left, std::int32_t right, const EmitLine& emit) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = recognizer_.Step(left, right);
    if (!r) return;
    const double latency = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
    ++strides_;
    emit(FormatStrideRecognition(model_, *r, strides_, samples_, at_key_, at_, filled_since_, latency));
    filled_since_ = 0;
  }

  pipelines::FootForceModel model_;
  pipelines::FootForceRecognizer recognizer_;
  core::SequenceTracker sequence_;
  BadLineReporter bad_;
  RunningStats left_, right_;
  const char* at_key_ = "line";  // the recognition names the line or frame that closed the stride
  std::uint64_t at_ = 0;
  std::uint64_t samples_ = 0, malformed_ = 0, out_of_range_ = 0, frame_rows_ = 0, wrong_channels_ = 0,
                dropped_rows_ = 0;
  std::uint64_t strides_ = 0, resets_ = 0, filled_ = 0, filled_since_ = 0;
  std::uint32_t max_fill_;
  bool binary_;
  std::uint64_t lines_ = 0, frames_ = 0;
  std::uint64_t hole_ = 0;  // samples missing since the last received one
  bool has_last_ = false;
  std::int32_t last_left_ = 0, last_right_ = 0;
};

/// Appends `"name":{"class":p,...}` for the model's classes.
void AppendProbabilities(std::string& s, const char* name, const std::vector<std::string>& classes,
                         std::span<const double> p) {
  fmt::format_to(std::back_inserter(s), "\"{}\":", name);
  AppendClassProbabilities(s, classes, p);
}

/// The impact-pad stream: multi-rate frame lines (docs/formats.md, "Impact-pad frames").
class ImpactPadHandler final : public StreamHandler {
 public:
  ImpactPadHandler(const std::string& model_path, const std::string& source, bool quiet, const std::string& model_out)
      : model_(pipelines::LoadImpactPadModel(model_path)),
        recognizer_(model_),
        bad_(source, quiet),
        target_(*this),
        learning_(target_, model_out) {}

  void OnLine(std::string_view line, std::uint64_t /*line_no*/, const EmitLine& emit) override {
    if (!line.empty() && line.front() == '!') {  // a control line (docs/open_set.md, "Learning live")
      ++command_lines_;
      learning_.Command(line, events_);
      Publish(emit);
      return;
    }
    const auto outcome = recognizer_.Step(line);
    if (outcome == pipelines::ImpactPadLineOutcome::kBad) {
      bad_.Report(fmt::format("{}; line skipped", recognizer_.error().Describe()));
      return;
    }
    if (outcome != pipelines::ImpactPadLineOutcome::kImpact) return;
    const auto& r = recognizer_.recognition();
    // A new session (the sender restarted after a gap) ends a learning under way, as a clock reset
    // does for a recipe model.
    if (session_ != 0 && r.session != session_ && learning_.learning()) learning_.Flush(events_);
    session_ = r.session;
    Publish(emit);
    const auto& classes = model_.classes;
    const std::size_t n = classes.size();
    std::string json = fmt::format(
        "{{\"impact\":{},\"line\":{},\"session\":{},\"onset_s\":{:.6f},\"offset_s\":{:.6f},\"label\":", r.impact,
        r.line, r.session, r.data.onset_s, r.data.offset_s);
    AppendJsonName(json, classes[static_cast<std::size_t>(r.label)]);
    json += ',';
    AppendProbabilities(json, "probabilities", classes, std::span<const double>(r.probabilities.data(), n));
    json += ",\"memory_label\":";
    AppendJsonName(json, classes[static_cast<std::size_t>(r.memory_label)]);
    json += ',';
    AppendProbabilities(json, "memory_probabilities", classes,
                        std::span<const double>(r.memory_probabilities.data(), n));
    // The unknown score (docs/open_set.md): null for a model file written before it existed.
    if (std::isnan(r.p_value))
      json += ",\"p_value\":null,\"unknown\":false";
    else
      json += fmt::format(",\"p_value\":{:.6g},\"unknown\":{}", r.p_value, r.unknown ? "true" : "false");
    flagged_ += r.unknown ? 1 : 0;
    json += fmt::format(",\"latency_us\":{:.1f}}}\n", r.latency_us);
    emit(json);
    // After the impact: it was classified before any learning it ends.
    if (learning_.OnExample(r.data.onset_s, r.data.offset_s, events_))
      gathered_.insert(gathered_.end(), r.data.features.begin(), r.data.features.end());
    Publish(emit);
  }

  void Finish(const EmitLine& emit) override {
    recognizer_.Finish();
    learning_.Flush(events_);  // the end of input: learn from what was gathered
    Publish(emit);
  }

  void AppendHealth(Json& h) const override {
    const auto c = recognizer_.counters();
    const auto& s = c.segmentation;
    auto& in = h["input"];
    in["malformed"] = c.bad_lines;
    in["slow_frames"] = c.slow_frames;
    in["fast_frames"] = c.fast_frames;
    in["comment_lines"] = c.comment_lines;
    in["command_lines"] = command_lines_;  // `in` refers into h: set before h grows (ordered_json is a vector)
    h["recognizer"] =
        Json{{"kind", "impact_pad"},     {"impacts", c.impacts},   {"sessions", c.sessions},  {"contacts", s.contacts},
             {"too_short", s.too_short}, {"too_long", s.too_long}, {"truncated", s.truncated}};
    h["recognizer"]["unknown_impacts"] = model_.unknown ? Json(flagged_) : Json(nullptr);
    h["learning"] = learning_.Health();
  }

  [[nodiscard]] std::string Summary(double /*wall_s*/) const override {
    const auto c = recognizer_.counters();
    const auto& s = c.segmentation;
    return fmt::format(
        "stream: {} lines ({} slow frames, {} fast frames, {} comment lines), {} impacts recognised, {} bad lines "
        "skipped, "
        "{} session(s); segmentation: {} contacts, {} too short, {} too long, {} truncated; {}\n",
        c.lines, c.slow_frames, c.fast_frames, c.comment_lines, c.impacts, c.bad_lines, c.sessions, s.contacts,
        s.too_short, s.too_long, s.truncated,
        model_.unknown ? fmt::format("unknown ground: {} of {} impacts flagged", flagged_, c.impacts)
                       : "no unknown score (" + model_.unknown_note + ")");
  }
  [[nodiscard]] std::uint64_t Recognitions() const override { return recognizer_.counters().impacts; }

 private:
  /// The impact pad's part of learning live: its impacts, LearnImpactPadClass / ForgetImpactPadClass.
  class Target final : public LearningTarget {
   public:
    explicit Target(ImpactPadHandler& h) : h_(h) {}
    [[nodiscard]] const std::vector<std::string>& Classes() const override { return h_.model_.classes; }
    void CheckCanLearn() const override {
      if (!h_.model_.unknown)
        throw std::invalid_argument(
            fmt::format("the model has no reservoir of training impacts to learn from ({}); train it again",
                        h_.model_.unknown_note));
    }
    [[nodiscard]] double ClockTime() const override { return h_.recognizer_.last_frame_s(); }
    [[nodiscard]] double ClockStart() const override { return h_.recognizer_.first_frame_s(); }
    void Gathering(bool /*on*/) override { h_.gathered_.clear(); }
    [[nodiscard]] std::size_t Gathered() const override {
      return h_.gathered_.size() / features::kImpactPadFeatureCount;
    }
    [[nodiscard]] const char* Unit() const override { return "impacts"; }
    std::string Learn(const std::string& name, double seconds) override {
      const std::vector<double> rows = std::move(h_.gathered_);
      h_.gathered_.clear();
      const std::size_t n = rows.size() / features::kImpactPadFeatureCount;
      if (n == 0)
        throw std::invalid_argument(
            fmt::format("learn: no impact to learn {} from in the {} s since !learn {}", name, seconds, name));
      const auto start = std::chrono::steady_clock::now();
      const std::string how = pipelines::LearnImpactPadClass(h_.model_, name, rows, n);
      h_.recognizer_.ModelChanged(h_.model_);
      return fmt::format("\"impacts\":{},\"how\":{},\"seconds\":{:.3f}", n, nlohmann::json(how).dump(),
                         std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    void Forget(const std::string& name) override {
      (void)pipelines::ForgetImpactPadClass(h_.model_, name);
      h_.recognizer_.ModelChanged(h_.model_);
    }
    void Save(const std::string& path) const override { pipelines::SaveImpactPadModel(path, h_.model_); }

   private:
    ImpactPadHandler& h_;
  };

  void Publish(const EmitLine& emit) {
    for (const auto& e : events_) emit(e);
    events_.clear();
  }

  pipelines::ImpactPadModel model_;
  std::uint64_t flagged_ = 0;  // impacts flagged unknown
  pipelines::ImpactPadRecognizer recognizer_;
  BadLineReporter bad_;
  Target target_;
  LiveLearning learning_;
  std::vector<std::string> events_;
  std::vector<double> gathered_;  // impacts x 81 features, while learning
  std::size_t session_ = 0;
  std::uint64_t command_lines_ = 0;
};

std::unique_ptr<StreamHandler> MakeHandler(const StreamServiceOptions& o, const std::string& source_name) {
  const std::string kind = io::ReadModelFileKind(o.model);
  if (kind != pipelines::kWheelEnergyModelKind && !o.surface_db.empty()) {
    throw std::invalid_argument("--surface-db is for wheel_energy models");
  }
  if (kind == pipelines::kImpactPadModelKind)
    return std::make_unique<ImpactPadHandler>(o.model, source_name, o.quiet, o.model_out);
  if (kind == pipelines::kWheelEnergyModelKind)
    return MakeWheelEnergyStreamHandler(o.model, o.surface_db, source_name, o.quiet);
  if (kind != pipelines::kFootForceModelKind) {
    throw io::ModelFileError(
        fmt::format("{}: a '{}' model; stream takes foot_force, impact_pad, wheel_energy or recipe_model models",
                    o.model, io::ShownText(kind)));
  }
  return std::make_unique<FootForceHandler>(o.model, o.max_fill, o.framing == "binary", source_name, o.quiet);
}

const char* SignalName(int signal) {
  switch (signal) {
    case SIGINT:
      return "SIGINT";
    case SIGTERM:
      return "SIGTERM";
    case SIGHUP:
      return "SIGHUP";
    default:
      return "a signal";
  }
}

std::string ErrnoText(int error) { return std::error_code(error, std::generic_category()).message(); }

const char* KindName(io::ByteSourceKind k) {
  switch (k) {
    case io::ByteSourceKind::kStandardInput:
      return "stdin";
    case io::ByteSourceKind::kFile:
      return "file";
    case io::ByteSourceKind::kDevice:
      return "device";
    case io::ByteSourceKind::kUdp:
      return "udp";
  }
  return "?";
}

}  // namespace

std::string FormatStrideRecognition(const pipelines::FootForceModel& model, const pipelines::StrideRecognition& r,
                                    std::uint64_t stride, std::uint64_t sample, const char* at_key, std::uint64_t at,
                                    std::uint64_t filled, double latency_us) {
  std::string s = fmt::format("{{\"stride\":{},\"sample\":{},\"{}\":{},\"filled_samples\":{},\"label\":", stride,
                              sample, at_key, at, filled);
  AppendJsonName(s, model.classes[static_cast<std::size_t>(r.label)]);
  s += ",\"probabilities\":";
  AppendClassProbabilities(s, model.classes, r.probabilities);
  fmt::format_to(std::back_inserter(s), ",\"stride_samples\":{},\"latency_us\":{:.2f}}}\n", r.stride_samples,
                 latency_us);
  return s;
}

namespace {

/// One input of a recipe model's stream: a byte source, its lines, and the samples parsed from it
/// that wait for the merge (replayed inputs: in time order across inputs).
struct RecipeInput {
  std::string spec;
  std::optional<std::size_t> stream;  // nullopt: shared by every stream
  std::unique_ptr<io::ByteSource> source;
  std::unique_ptr<core::LineAssembler<kMaxStreamLine>> lines;
  std::unique_ptr<pipelines::RecipeLineParser> parser;
  std::unique_ptr<BadLineReporter> bad;
  struct Sample {
    std::size_t stream;
    double time_s;
    std::vector<double> values;
    std::string command;  // a control line (!learn ...), run in its place among the input's samples
  };
  double last_line_time_s = -std::numeric_limits<double>::infinity();  // the input's latest sample (text)
  std::uint64_t commands = 0;
  std::deque<Sample> pending;
  bool ended = false;
  std::uint64_t samples = 0, headers = 0, wrong_fields = 0, not_numbers = 0, non_finite = 0, unknown_streams = 0,
                bad_headers = 0;
  std::uint64_t skipped = 0;  // empty and comment lines: lines == samples + headers + bad_lines() + skipped + missing
  std::uint64_t missing = 0;  // lines with a missing cell under streams.*.missing = "skip_row" (dropped)
  // --framing binary (one input, one stream): frames of int16 rows, timed by their sequence numbers
  // (docs/stream.md, "Binary frames for a recipe model"): frame_rows == samples + dropped_rows.
  std::unique_ptr<core::SampleFrameDecoder> frames;
  core::SequenceTracker sequence;
  core::SequenceCounters sequence_before{};  // the trackers' counters before the last restart
  std::uint64_t next_row = 0;  // the row index of the next in-order row: its time is time_base_s + row / rate
  double time_base_s = 0.0, last_time_s = 0.0;
  std::uint32_t late_run = 0;  // consecutive late frames: kLateFramesToRestart of them are a restarted sender
  std::uint64_t frame_rows = 0, wrong_channels = 0, dropped_rows = 0, sequence_restarts = 0;
  [[nodiscard]] bool replay() const {
    return source->kind() == io::ByteSourceKind::kFile || source->kind() == io::ByteSourceKind::kStandardInput;
  }
  [[nodiscard]] core::SequenceCounters SequenceTotals() const {
    core::SequenceCounters t = sequence_before;
    const auto& c = sequence.counters();
    t.accepted_rows += c.accepted_rows;
    t.missed_rows += c.missed_rows;
    t.gaps += c.gaps;
    t.repeated += c.repeated;
    t.late += c.late;
    return t;
  }
  [[nodiscard]] std::uint64_t bad_lines() const {
    return wrong_fields + not_numbers + non_finite + unknown_streams + bad_headers;
  }
};

/// A sender whose sequence numbers fall behind for this many frames in a row has restarted (its
/// counter began again): the tracker follows it, on a new time base (docs/stream.md).
constexpr std::uint32_t kLateFramesToRestart = 8;

int RunRecipeStreamService(const StreamServiceOptions& o) {
  pipelines::RecipeModel model = pipelines::LoadRecipeModel(o.model);
  const auto& recipe = model.recipe();
  if (o.framing != "text" && o.framing != "binary")
    throw std::invalid_argument("--framing must be 'text' or 'binary', not '" + o.framing + "'");
  const bool binary = o.framing == "binary";
  if (!o.surface_db.empty()) throw std::invalid_argument("--surface-db is for wheel_energy models");
  pipelines::RecipeLiveConfig lo;
  lo.optional_timeout_s = o.optional_timeout_s;
  lo.clock_jump_s = o.clock_jump_s;
  pipelines::RecipeLiveRecognizer recognizer(model, lo);
  RecipeLearningTarget learning_target(model, recognizer);
  LiveLearning learning(learning_target, o.model_out);
  // The inputs: stream=SPEC each, or one shared SPEC.
  std::vector<RecipeInput> inputs;
  const std::vector<std::string> specs = o.inputs.empty() ? std::vector<std::string>{o.input} : o.inputs;
  std::vector<bool> covered(recipe.streams.size(), false);
  for (const auto& spec : specs) {
    RecipeInput in;
    const auto eq = spec.find('=');
    if (eq != std::string::npos) {
      const std::string name = spec.substr(0, eq);
      for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
        if (recipe.streams[st].name == name) in.stream = st;
      }
      if (in.stream) in.spec = spec.substr(eq + 1);
    }
    if (!in.stream) {
      if (eq != std::string::npos && spec.find('/') > eq) {
        std::vector<std::string> names;
        for (const auto& st : recipe.streams) names.push_back(st.name);
        throw std::invalid_argument(
            fmt::format("--input {}: \"{}\" is not a stream of the model's recipe (streams: {})", io::ShownText(spec),
                        io::ShownText(spec.substr(0, eq)), fmt::join(names, ", ")));
      }
      in.spec = spec;
      // A recipe of one stream: its one input is that stream's own (time,v1,...,vn lines, or a
      // recorded file with its header), as `-i walk.csv` means.
      if (recipe.streams.size() == 1 && specs.size() == 1) in.stream = 0;
      if (specs.size() != 1) {
        throw std::invalid_argument(
            fmt::format("--input {}: with several inputs each one is STREAM=SPEC (--input wheel=... --input imu=...)",
                        io::ShownText(spec)));
      }
    }
    if (in.stream) {
      if (covered[*in.stream])
        throw std::invalid_argument(fmt::format("--input: stream {} given twice", recipe.streams[*in.stream].name));
      covered[*in.stream] = true;
    }
    in.source = std::make_unique<io::ByteSource>(
        io::ByteSourceConfig{.spec = in.spec, .baud = o.baud, .reconnect_ms = o.reconnect_ms});
    in.lines = std::make_unique<core::LineAssembler<kMaxStreamLine>>();
    in.parser = std::make_unique<pipelines::RecipeLineParser>(recipe, in.stream);
    in.bad = std::make_unique<BadLineReporter>(in.source->name(), o.quiet);
    inputs.push_back(std::move(in));
  }
  if (binary) {
    // A frame carries rows of one stream's channels, timed by its sequence numbers: one input, one
    // stream (the others optional and not given).
    std::vector<std::string> names;
    for (const auto& st : recipe.streams) names.push_back(st.name);
    if (inputs.size() != 1)
      throw std::invalid_argument(fmt::format(
          "--framing binary: one --input (a frame carries one stream's rows, timed by its sequence numbers), not {}",
          inputs.size()));
    if (!inputs.front().stream)
      throw std::invalid_argument(fmt::format(
          "--framing binary: the recipe has {} streams ({}); give the one the frames carry as --input STREAM=SPEC",
          recipe.streams.size(), fmt::join(names, ", ")));
    inputs.front().frames = std::make_unique<core::SampleFrameDecoder>();
  }
  if (inputs.front().stream) {
    for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
      if (recipe.streams[st].required && !covered[st]) {
        throw std::invalid_argument(fmt::format("--input: no input for the required stream {} (--input {}=SPEC)",
                                                recipe.streams[st].name, recipe.streams[st].name));
      }
    }
  }
  std::vector<pipelines::LiveRecord> records;
  if (inputs.front().stream) {
    // An optional stream without an input never comes: windows do not wait for it.
    for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
      if (!covered[st]) recognizer.EndStream(st, records);
    }
  }
  if (!o.health_path.empty()) {
    const io::AtomicOutputFile probe(o.health_path);
  }
  const SignalScope signals;
  io::LineOutlet outlet({.to_stdout = o.to_stdout, .unix_socket = o.unix_socket, .stop = &g_stop});
  const auto t_start = std::chrono::steady_clock::now();
  bool output_open = true, enough = false;
  std::uint64_t windows_out = 0;
  std::vector<std::string> events;
  const auto publish_events = [&]() {
    for (const auto& e : events) {
      if (output_open && !outlet.Publish(e)) output_open = false;
    }
    events.clear();
  };
  const auto deliver = [&]() {
    for (const auto& r : records) {
      if (!output_open || enough) break;
      if (!outlet.Publish(pipelines::FormatRecipeRecord(model, r))) output_open = false;
      if (r.kind == pipelines::LiveRecord::Kind::kWindow) {
        ++windows_out;
        if (o.max_events != 0 && windows_out >= o.max_events) enough = true;
        if (learning.OnExample(r.window.start_s, r.window.end_s, events)) learning_target.Add(r.window);
      } else if (r.kind == pipelines::LiveRecord::Kind::kClockReset) {
        learning.Flush(events);  // the time base changed: learn from what was gathered
      }
      publish_events();
    }
    records.clear();
  };
  const auto push = [&](std::size_t stream, double t, std::span<const double> v) {
    recognizer.Step(stream, t, v, records);
    deliver();
  };
  const auto command = [&](std::string_view line) {
    learning.Command(line, events);
    publish_events();
  };
  // Replayed inputs (files, stdin) are merged in time order, sample by sample, as the robot would
  // have sent them; live inputs (devices, UDP) are handled as they arrive.
  const bool merging = inputs.size() > 1;
  const auto merge = [&]() {
    for (;;) {
      RecipeInput* next = nullptr;
      for (auto& in : inputs) {
        if (!in.replay()) continue;
        if (in.pending.empty()) {
          if (!in.ended) return;  // its next sample may be the earliest
          continue;
        }
        if (next == nullptr || in.pending.front().time_s < next->pending.front().time_s) next = &in;
      }
      if (next == nullptr || !output_open || enough) return;
      const auto sample = std::move(next->pending.front());
      next->pending.pop_front();
      if (!sample.command.empty())
        command(sample.command);
      else
        push(sample.stream, sample.time_s, sample.values);
    }
  };
  const auto on_line = [&](RecipeInput& in, std::string_view line) {
    if (!line.empty() && line.front() == '!') {
      // A control line: in a merged replay it keeps its place among the input's samples (it runs
      // after the sample before it), live it runs as it arrives.
      ++in.commands;
      if (in.replay() && merging)
        in.pending.push_back({0, in.last_line_time_s, {}, std::string(line)});
      else
        command(line);
      return;
    }
    const auto r = in.parser->Parse(line);
    using Problem = pipelines::RecipeLineParser::Result::Problem;
    switch (r.status) {
      case pipelines::RecipeLineParser::Status::kSkipped:
        ++in.skipped;
        return;
      case pipelines::RecipeLineParser::Status::kHeader:
        ++in.headers;
        return;
      case pipelines::RecipeLineParser::Status::kMissing:
        ++in.missing;
        return;
      case pipelines::RecipeLineParser::Status::kBad:
        switch (r.problem) {
          case Problem::kFieldCount:
            ++in.wrong_fields;
            break;
          case Problem::kNotANumber:
            ++in.not_numbers;
            break;
          case Problem::kNonFinite:
            ++in.non_finite;
            break;
          case Problem::kUnknownStream:
            ++in.unknown_streams;
            break;
          default:
            ++in.bad_headers;
            break;
        }
        in.bad->Report(fmt::format("{}: {}; line skipped", in.lines->counters().lines, r.error));
        return;
      case pipelines::RecipeLineParser::Status::kSample:
        break;
    }
    ++in.samples;
    in.last_line_time_s = r.time_s;
    if (in.replay() && merging) {
      in.pending.push_back({r.stream, r.time_s, std::vector<double>(r.values.begin(), r.values.end()), {}});
    } else {
      push(r.stream, r.time_s, r.values);
    }
  };
  // A binary frame: its rows are the stream's samples at consecutive sequence numbers, so row r of
  // the sender is at time_base_s + r / rate (the rate the model checks the stream against). A gap
  // leaves its rows' times empty, and the front end's gap rule decides, as for a gap in a file.
  const auto on_frame = [&](RecipeInput& in, const core::SampleFrame& f) {
    const std::size_t st = *in.stream;
    const std::size_t width = recipe.streams[st].channels.size();
    in.frame_rows += f.rows;
    if (f.channels != width) {
      ++in.wrong_channels;
      in.dropped_rows += f.rows;
      in.bad->Report(fmt::format("frame {}: {} channels, stream {} has {} ({}); frame dropped",
                                 in.frames->counters().frames, f.channels, recipe.streams[st].name, width,
                                 fmt::join(recipe.streams[st].channels, ", ")));
      return;
    }
    auto verdict = in.sequence.Offer(f.sequence, f.rows);
    if (verdict == core::SequenceVerdict::kLate && ++in.late_run >= kLateFramesToRestart) {
      // The sender restarted: follow its new numbers after a clock jump (a clock_reset line).
      in.bad->Report(
          fmt::format("seq {}: {} frames in a row behind the expected {}; the sender restarted, "
                      "following its new sequence numbers on a new time base",
                      f.sequence, in.late_run, in.sequence.Expected()));
      ++in.sequence_restarts;
      in.sequence_before = in.SequenceTotals();  // this frame counted late: it was behind, and restarts the numbering
      in.sequence = core::SequenceTracker{};
      verdict = in.sequence.Offer(f.sequence, f.rows);
      in.time_base_s = in.last_time_s + recognizer.clock_jump_s() + 1.0 / model.stream_rate_hz[st];
      in.next_row = 0;
    }
    switch (verdict) {
      case core::SequenceVerdict::kRepeated:
        in.dropped_rows += f.rows;
        in.bad->Report(fmt::format("seq {}: repeated; dropped", f.sequence));
        return;
      case core::SequenceVerdict::kLate:
        in.dropped_rows += f.rows;
        in.bad->Report(fmt::format("seq {}: older than the expected {} (out of order); dropped", f.sequence,
                                   in.sequence.Expected()));
        return;
      case core::SequenceVerdict::kGap:
        in.bad->Report(fmt::format("seq {}: {} row(s) missing before it", f.sequence, in.sequence.Missed()));
        in.next_row += in.sequence.Missed();
        break;
      case core::SequenceVerdict::kInOrder:
        break;
    }
    in.late_run = 0;
    double values[core::kMaxFrameChannels];
    for (std::size_t row = 0; row < f.rows; ++row) {
      for (std::size_t c = 0; c < width; ++c) values[c] = f.Sample(row, c);
      const double t = in.time_base_s + static_cast<double>(in.next_row++) / model.stream_rate_hz[st];
      in.last_time_s = t;
      ++in.samples;
      push(st, t, std::span<const double>(values, width));
      if (!output_open || enough) return;
    }
  };
  std::string stop_reason;
  const auto health = [&]() {
    Json h;
    h["type"] = "health";
    h["uptime_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    h["stop"] = stop_reason.empty() ? Json(nullptr) : Json(stop_reason);
    Json ins = Json::array();
    for (const auto& in : inputs) {
      const auto& sc = in.source->counters();
      const auto& lc = in.lines->counters();
      Json j{{"source", in.source->name()},
             {"source_kind", KindName(in.source->kind())},
             {"stream", in.stream ? Json(recipe.streams[*in.stream].name) : Json("shared")},
             {"connected", in.source->connected()},
             {"connects", sc.connects},
             {"disconnects", sc.disconnects},
             {"reopen_attempts", sc.reopen_attempts},
             {"bytes", sc.bytes},
             {"lines", lc.lines},
             {"overlong_lines", lc.overlong_lines},
             {"cut", lc.cut_lines},
             {"pending_bytes", in.lines->Pending()},
             {"samples", in.samples},
             {"header_lines", in.headers},
             {"skipped_lines", in.skipped},
             {"missing_value_lines", in.missing},
             {"bad_lines", in.bad_lines()},
             {"wrong_field_count", in.wrong_fields},
             {"not_a_number", in.not_numbers},
             {"non_finite", in.non_finite},
             {"unknown_stream", in.unknown_streams},
             {"bad_header", in.bad_headers},
             {"command_lines", in.commands}};
      j["framing"] = in.frames ? "binary" : "text";
      if (in.frames) {
        const auto& f = in.frames->counters();
        const auto q = in.SequenceTotals();
        for (const char* key :
             {"lines", "overlong_lines", "cut", "header_lines", "skipped_lines", "missing_value_lines", "bad_lines",
              "wrong_field_count", "not_a_number", "non_finite", "unknown_stream", "bad_header"})
          j.erase(key);
        j["pending_bytes"] = in.frames->Pending();
        j["frames"] = f.frames;
        j["frame_bytes"] = f.frame_bytes;
        j["discarded_bytes"] = f.discarded_bytes;
        j["bad_headers"] = f.bad_headers;
        j["bad_checksums"] = f.bad_checksums;
        j["cut"] = f.cut_frames;
        j["frame_rows"] = in.frame_rows;
        j["wrong_channels"] = in.wrong_channels;
        j["dropped_rows"] = in.dropped_rows;
        j["gaps"] = q.gaps;
        j["missed_rows"] = q.missed_rows;
        j["repeated"] = q.repeated;
        j["late"] = q.late;
        j["sequence_restarts"] = in.sequence_restarts;
      }
      if (in.source->kind() == io::ByteSourceKind::kUdp) {
        j["datagrams"] = sc.datagrams;
        j["empty_datagrams"] = sc.empty_datagrams;
        j["oversize_datagrams"] = sc.oversize_datagrams;
      }
      ins.push_back(std::move(j));
    }
    h["inputs"] = std::move(ins);
    h["learning"] = learning.Health();
    Json streams = Json::array();
    for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
      const auto& c = recognizer.stream_counters()[st];
      streams.push_back(Json{{"name", recipe.streams[st].name},
                             {"required", recipe.streams[st].required},
                             {"samples", c.samples},
                             {"non_finite", c.non_finite},
                             {"not_increasing", c.not_increasing},
                             {"duplicate", c.duplicate},
                             {"overflow_dropped", c.overflow_dropped},
                             {"after_end", c.after_end},
                             {"silences", c.silences},
                             {"silent", c.silent},
                             {"started", c.started},
                             {"optional_timeout_s",
                              recipe.streams[st].required ? Json(nullptr) : Json(recognizer.optional_timeout_s(st))}});
    }
    const auto& rc = recognizer.counters();
    Json views = Json::object();
    for (std::size_t v = 0; v < model.views.size(); ++v) views[model.views[v].name] = rc.view_windows[v];
    h["recognizer"] = Json{{"kind", "recipe_model"},
                           {"recipe", recipe.name},
                           {"clock_samples", rc.clock_samples},
                           {"windows", rc.windows},
                           {"view_windows", views},
                           {"skipped_invalid", rc.skipped_invalid},
                           {"skipped_non_finite", rc.skipped_non_finite},
                           {"clock_resets", rc.clock_resets},
                           {"clock_jump_s", recognizer.clock_jump_s()},
                           {"streams", streams}};
    const auto& oc = outlet.counters();
    h["output"] = Json{{"lines", oc.lines},
                       {"stdout", o.to_stdout},
                       {"stdout_lines_written", oc.stdout_lines_written},
                       {"stdout_lines_undelivered", oc.stdout_lines_undelivered},
                       {"stdout_error", outlet.stdout_error() ? Json(ErrnoText(outlet.stdout_error())) : Json(nullptr)},
                       {"socket", o.unix_socket.empty() ? Json(nullptr) : Json(o.unix_socket)},
                       {"clients", outlet.clients()},
                       {"clients_accepted", oc.clients_accepted},
                       {"clients_lost", oc.clients_lost},
                       {"client_lines_dropped", oc.client_lines_dropped}};
    const auto [rss, hwm] = ResidentKib();
    h["memory"] = Json{{"rss_kib", rss}, {"peak_rss_kib", hwm}};
    return h;
  };

  std::vector<std::uint8_t> buffer(1 << 16);
  std::size_t live = 0;
  for (const auto& in : inputs) live += in.replay() ? 0 : 1;
  const auto wait = std::chrono::milliseconds(live > 1 ? 20 : 100);
  bool at_end = false;
  while (!g_stop.load() && output_open && !enough) {
    outlet.Poll();
    bool all_ended = true;
    for (auto& in : inputs) {
      if (in.ended) continue;
      all_ended = false;
      // A replayed input is read only while the merge needs its samples.
      if (in.replay() && merging && !in.pending.empty()) continue;
      const auto r = in.source->Read(buffer, in.replay() && live > 0 ? std::chrono::milliseconds(0) : wait);
      if (r.event == io::ReadEvent::kData && in.frames) {
        in.frames->Push(std::span<const std::uint8_t>(buffer.data(), r.bytes), [&](const core::SampleFrame& f) {
          if (output_open && !enough) on_frame(in, f);
        });
      } else if (r.event == io::ReadEvent::kData) {
        in.lines->Push(std::span<const std::uint8_t>(buffer.data(), r.bytes),
                       [&](std::string_view line) { on_line(in, line); });
      } else if (r.event == io::ReadEvent::kDisconnected) {
        in.lines->Reset();
        if (in.frames) in.frames->Reset();  // the next frame's sequence number tells what was lost
        if (!o.quiet)
          std::fprintf(stderr, "%s: the device went away; reopening it every %d ms\n", in.source->name().c_str(),
                       o.reconnect_ms);
      } else if (r.event == io::ReadEvent::kReconnected) {
        if (!o.quiet) std::fprintf(stderr, "%s: reconnected\n", in.source->name().c_str());
      } else if (r.event == io::ReadEvent::kEnd) {
        if (!in.frames) in.lines->Flush([&](std::string_view line) { on_line(in, line); });
        in.ended = true;
      }
      if (!output_open || enough || g_stop.load()) break;
    }
    merge();
    for (auto& in : inputs) {
      // A replayed stream whose samples are all in has no more.
      if (in.ended && in.pending.empty() && in.stream && !recognizer.stream_counters()[*in.stream].ended) {
        recognizer.EndStream(*in.stream, records);
        deliver();
      }
    }
    if (g_health.exchange(false)) std::fprintf(stderr, "%s\n", health().dump().c_str());
    if (all_ended) {
      at_end = true;
      break;
    }
  }
  if (output_open && !enough && at_end) {
    merge();
    recognizer.Finish(records);
    deliver();
    learning.Flush(events);
    publish_events();
  }
  const int stdout_error = outlet.stdout_error();
  if (stdout_error == EPIPE)
    stop_reason = "stdout closed";
  else if (stdout_error != 0 && stdout_error != EINTR)
    stop_reason = "stdout write failed";
  else if (g_stop.load())
    stop_reason = SignalName(g_stop_signal.load());
  else if (enough)
    stop_reason = "max recognitions";
  else if (at_end)
    stop_reason = "end of input";
  else
    stop_reason = "stopped";
  int rc = 0;
  const auto& oc = outlet.counters();
  if (stdout_error != 0 && stdout_error != EINTR && stdout_error != EPIPE) {
    std::fprintf(stderr,
                 "underfoot: error: standard output: cannot write: %s; the service stopped (%llu line(s) written, %llu "
                 "not delivered)\n",
                 ErrnoText(stdout_error).c_str(), static_cast<unsigned long long>(oc.stdout_lines_written),
                 static_cast<unsigned long long>(oc.stdout_lines_undelivered));
    rc = 1;
  }
  const Json final_health = health();
  if (!o.health_path.empty()) {
    try {
      io::WriteFileAtomically(o.health_path, final_health.dump(1) + '\n');
    } catch (const io::OutputFileError& e) {
      std::fprintf(stderr, "underfoot: error: the health report was not written: %s\n", e.what());
      rc = 1;
    }
  }
  if (!o.quiet) {
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    const auto& c = recognizer.counters();
    std::string per_stream;
    for (std::size_t st = 0; st < recipe.streams.size(); ++st) {
      const auto& sc = recognizer.stream_counters()[st];
      per_stream += fmt::format(
          "{}{}: {} samples ({} dropped: {} not increasing, {} duplicate, {} non-finite, {} overflow), {} silence(s)",
          st == 0 ? "" : "; ", recipe.streams[st].name, sc.samples,
          sc.not_increasing + sc.duplicate + sc.non_finite + sc.overflow_dropped + sc.after_end, sc.not_increasing,
          sc.duplicate, sc.non_finite, sc.overflow_dropped, sc.silences);
    }
    std::uint64_t bad = 0;
    for (const auto& in : inputs) bad += in.bad_lines();
    for (const auto& in : inputs) {
      if (!in.frames) continue;
      const auto& f = in.frames->counters();
      const auto q = in.SequenceTotals();
      std::fprintf(stderr,
                   "stream: %s: %llu frames (%llu bad checksums, %llu bad headers, %llu bytes discarded), %llu rows "
                   "(%llu dropped: wrong channels, repeated or late); sequence: %llu gaps (%llu rows missed), %llu "
                   "restart(s)\n",
                   in.source->name().c_str(), static_cast<unsigned long long>(f.frames),
                   static_cast<unsigned long long>(f.bad_checksums), static_cast<unsigned long long>(f.bad_headers),
                   static_cast<unsigned long long>(f.discarded_bytes), static_cast<unsigned long long>(in.frame_rows),
                   static_cast<unsigned long long>(in.dropped_rows), static_cast<unsigned long long>(q.gaps),
                   static_cast<unsigned long long>(q.missed_rows),
                   static_cast<unsigned long long>(in.sequence_restarts));
    }
    std::string views;
    for (std::size_t v = 0; v < model.views.size(); ++v)
      views += fmt::format("{}{} {}", v == 0 ? "" : ", ", c.view_windows[v], model.views[v].name);
    std::fprintf(stderr,
                 "stream: %s; %llu clock samples, %llu windows (%s), %llu skipped over gaps, %llu clock reset(s), %llu "
                 "bad line(s) "
                 "skipped; %.0f windows/s\n",
                 per_stream.c_str(), static_cast<unsigned long long>(c.clock_samples),
                 static_cast<unsigned long long>(c.windows), views.c_str(),
                 static_cast<unsigned long long>(c.skipped_invalid), static_cast<unsigned long long>(c.clock_resets),
                 static_cast<unsigned long long>(bad), wall > 0 ? static_cast<double>(c.windows) / wall : 0.0);
  }
  return rc;
}

}  // namespace

int RunStreamService(const StreamServiceOptions& o) {
  const std::string model_kind = io::ReadModelFileKind(o.model);
  if (model_kind == pipelines::kRecipeModelKind) return RunRecipeStreamService(o);
  if (!o.model_out.empty() && model_kind != pipelines::kImpactPadModelKind)
    throw std::invalid_argument(
        fmt::format("{}: --model-out is for recipe and impact-pad models (their !learn and !forget)", o.model));
  if (o.inputs.size() > 1)
    throw std::invalid_argument(
        fmt::format("{}: one --input for this model kind (several are for recipe models)", o.model));
  if (o.framing != "text" && o.framing != "binary")
    throw std::invalid_argument("--framing must be 'text' or 'binary', not '" + o.framing + "'");
  const bool binary = o.framing == "binary";
  io::ByteSource source({.spec = o.input, .baud = o.baud, .reconnect_ms = o.reconnect_ms});
  auto handler = MakeHandler(o, source.name());
  if (binary && !handler->AcceptsFrames()) {
    throw std::invalid_argument(
        fmt::format("{}: --framing binary carries int16 sample rows, which only foot_force models read; "
                    "use --framing text for this model",
                    o.model));
  }
  if (!o.health_path.empty()) {
    // The health report is written at exit; a folder it cannot be written in is refused now, not
    // after hours of streaming (a temporary file is created there and removed).
    const io::AtomicOutputFile probe(o.health_path);
  }
  // SIGPIPE is ignored from here on (SignalScope), before the first write.
  const SignalScope signals;
  io::LineOutlet outlet({.to_stdout = o.to_stdout, .unix_socket = o.unix_socket, .stop = &g_stop});
  const auto t_start = std::chrono::steady_clock::now();

  bool output_open = true;
  // --max-recognitions stops at exactly that many, even within one read of many lines.
  bool enough = false;
  const EmitLine emit = [&](std::string_view line) {
    if (!outlet.Publish(line)) output_open = false;
    if (o.max_events != 0 && handler->Recognitions() >= o.max_events) enough = true;
  };
  core::LineAssembler<kMaxStreamLine> lines;
  core::SampleFrameDecoder frames;
  // Once standard output failed, the rest of the bytes read are not handled (their recognitions
  // could not be delivered).
  const auto on_line = [&](std::string_view line) {
    if (!enough && output_open) handler->OnLine(line, lines.counters().lines, emit);
  };
  const auto on_frame = [&](const core::SampleFrame& f) {
    if (!enough && output_open) handler->OnFrame(f, frames.counters().frames, emit);
  };
  std::string stop_reason;    // "" while running
  std::string write_failure;  // a failed write (other than standard output) that ended the service

  const auto health = [&]() {
    Json h;
    h["type"] = "health";
    h["uptime_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    h["stop"] = stop_reason.empty() ? Json(nullptr) : Json(stop_reason);
    const auto& sc = source.counters();
    Json in;
    in["source"] = source.name();
    in["source_kind"] = KindName(source.kind());
    in["framing"] = o.framing;
    in["connected"] = source.connected();
    in["connects"] = sc.connects;
    in["disconnects"] = sc.disconnects;
    in["reopen_attempts"] = sc.reopen_attempts;
    in["bytes"] = sc.bytes;
    if (source.kind() == io::ByteSourceKind::kUdp) {
      in["datagrams"] = sc.datagrams;
      in["empty_datagrams"] = sc.empty_datagrams;
      in["oversize_datagrams"] = sc.oversize_datagrams;
      in["oversize_bytes"] = sc.oversize_bytes;
      in["max_datagram_bytes"] = io::kMaxDatagramBytes;
    }
    if (binary) {
      const auto& f = frames.counters();
      in["frames"] = f.frames;
      in["frame_bytes"] = f.frame_bytes;
      in["discarded_bytes"] = f.discarded_bytes;
      in["pending_bytes"] = frames.Pending();
      in["bad_headers"] = f.bad_headers;
      in["bad_checksums"] = f.bad_checksums;
      in["cut"] = f.cut_frames;
    } else {
      const auto& l = lines.counters();
      in["lines"] = l.lines;
      in["overlong_lines"] = l.overlong_lines;
      in["overlong_bytes"] = l.overlong_bytes;
      in["pending_bytes"] = lines.Pending();
      in["cut"] = l.cut_lines;
    }
    h["input"] = std::move(in);
    handler->AppendHealth(h);
    const auto& oc = outlet.counters();
    h["output"] = Json{{"lines", oc.lines},
                       {"stdout", o.to_stdout},
                       {"stdout_lines_written", oc.stdout_lines_written},
                       {"stdout_lines_undelivered", oc.stdout_lines_undelivered},
                       {"stdout_error", outlet.stdout_error() ? Json(ErrnoText(outlet.stdout_error())) : Json(nullptr)},
                       {"socket", o.unix_socket.empty() ? Json(nullptr) : Json(o.unix_socket)},
                       {"clients", outlet.clients()},
                       {"clients_accepted", oc.clients_accepted},
                       {"clients_refused", oc.clients_refused},
                       {"clients_lost", oc.clients_lost},
                       {"client_lines_dropped", oc.client_lines_dropped}};
    if (!write_failure.empty()) h["output"]["write_failure"] = write_failure;
    const auto [rss, hwm] = ResidentKib();
    h["memory"] = Json{{"rss_kib", rss}, {"peak_rss_kib", hwm}};
    return h;
  };

  std::vector<std::uint8_t> buffer(1 << 16);
  bool at_end = false;
  try {
    while (!g_stop.load() && output_open) {
      outlet.Poll();
      const auto r = source.Read(buffer, std::chrono::milliseconds(100));
      if (r.event == io::ReadEvent::kData) {
        const std::span<const std::uint8_t> bytes(buffer.data(), r.bytes);
        if (binary)
          frames.Push(bytes, on_frame);
        else
          lines.Push(bytes, on_line);
      } else if (r.event == io::ReadEvent::kDisconnected) {
        lines.Reset();
        frames.Reset();
        handler->OnDisconnect();
        if (!o.quiet)
          std::fprintf(stderr, "%s: the device went away; reopening it every %d ms\n", source.name().c_str(),
                       o.reconnect_ms);
      } else if (r.event == io::ReadEvent::kReconnected) {
        if (!o.quiet) std::fprintf(stderr, "%s: reconnected\n", source.name().c_str());
      } else if (r.event == io::ReadEvent::kEnd) {
        if (!binary) lines.Flush(on_line);
        at_end = true;
        break;
      }
      if (g_health.exchange(false)) std::fprintf(stderr, "%s\n", health().dump().c_str());
      if (enough) break;
    }
    handler->Finish(emit);
  } catch (const StreamWriteError& e) {
    write_failure = e.what();
  }
  // Why the service stopped, for the health report and the exit status.
  const int stdout_error = outlet.stdout_error();
  const auto& oc = outlet.counters();
  if (!write_failure.empty())
    stop_reason = "write failed";
  else if (stdout_error == EPIPE)
    stop_reason = "stdout closed";
  else if (stdout_error != 0 && stdout_error != EINTR)
    stop_reason = "stdout write failed";
  else if (g_stop.load())
    stop_reason = SignalName(g_stop_signal.load());
  else if (enough)
    stop_reason = "max recognitions";
  else if (at_end)
    stop_reason = "end of input";
  else
    stop_reason = "stopped";
  int rc = 0;
  if (!write_failure.empty()) {
    std::fprintf(stderr, "underfoot: error: %s; the service stopped\n", write_failure.c_str());
    rc = 1;
  } else if (stdout_error == EPIPE) {
    // The reader (e.g. `head`) went away: the documented way to stop a stream early, not an error.
    if (!o.quiet) {
      std::fprintf(stderr,
                   "stream: standard output was closed by its reader; stopping (%llu line(s) written, %llu not "
                   "delivered)\n",
                   static_cast<unsigned long long>(oc.stdout_lines_written),
                   static_cast<unsigned long long>(oc.stdout_lines_undelivered));
    }
  } else if (stdout_error != 0 && stdout_error != EINTR) {
    std::fprintf(stderr,
                 "underfoot: error: standard output: cannot write: %s; the service stopped (%llu line(s) written, %llu "
                 "not delivered)\n",
                 ErrnoText(stdout_error).c_str(), static_cast<unsigned long long>(oc.stdout_lines_written),
                 static_cast<unsigned long long>(oc.stdout_lines_undelivered));
    rc = 1;
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  const Json final_health = health();
  if (!o.health_path.empty()) {
    try {
      io::WriteFileAtomically(o.health_path, final_health.dump(1) + '\n');
    } catch (const io::OutputFileError& e) {
      std::fprintf(stderr, "underfoot: error: the health report was not written: %s\n", e.what());
      rc = 1;
    }
  }
  if (!o.quiet) {
    std::fputs(handler->Summary(wall).c_str(), stderr);
    const auto& in = final_health["input"];
    if (binary) {
      std::fprintf(stderr,
                   "stream: %s: %llu bytes, %llu frames, %llu bytes discarded (%llu bad checksums, %llu bad headers), "
                   "%llu cut\n",
                   source.name().c_str(), static_cast<unsigned long long>(in["bytes"].get<std::uint64_t>()),
                   static_cast<unsigned long long>(in["frames"].get<std::uint64_t>()),
                   static_cast<unsigned long long>(in["discarded_bytes"].get<std::uint64_t>()),
                   static_cast<unsigned long long>(in["bad_checksums"].get<std::uint64_t>()),
                   static_cast<unsigned long long>(in["bad_headers"].get<std::uint64_t>()),
                   static_cast<unsigned long long>(in["cut"].get<std::uint64_t>()));
    } else if (lines.counters().overlong_lines > 0) {
      std::fprintf(stderr, "stream: %llu overlong line(s) (over %zu bytes) discarded\n",
                   static_cast<unsigned long long>(lines.counters().overlong_lines), kMaxStreamLine);
    }
    if (source.counters().disconnects > 0) {
      std::fprintf(stderr, "stream: %llu disconnect(s), %llu connect(s)\n",
                   static_cast<unsigned long long>(source.counters().disconnects),
                   static_cast<unsigned long long>(source.counters().connects));
    }
    const auto& sc = source.counters();
    if (sc.empty_datagrams > 0 || sc.oversize_datagrams > 0) {
      std::fprintf(stderr, "stream: %s: %llu empty and %llu oversize datagram(s) (over %zu bytes) ignored\n",
                   source.name().c_str(), static_cast<unsigned long long>(sc.empty_datagrams),
                   static_cast<unsigned long long>(sc.oversize_datagrams), io::kMaxDatagramBytes);
    }
  }
  return rc;
}

}  // namespace underfoot::cli
