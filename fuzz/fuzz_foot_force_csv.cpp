// libFuzzer target: the in-memory CSV and line parsers of src/io/include/underfoot/io/ (docs/fuzzing.md).
//
// Input: byte 0 chooses the parser (byte0 % 7) and a variant (byte0 / 7 % 4: the foot-force
// options, or the required numeric columns); the rest is the text. Every parser must either accept
// or refuse with its documented exception; on acceptance the documented properties of the result
// are checked, and where the header promises a lossless write -> read, the result is written back
// and read again and must come back identical.
#include <fmt/format.h>

#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/impact_pad_csv.hpp"
#include "underfoot/io/numeric_csv.hpp"
#include "underfoot/io/wheel_energy_csv.hpp"

namespace {

using namespace underfoot;
using underfoot::fuzz::ForEachLine;

enum Mode : unsigned {
  kFootForceCsv = 0,    // io::ParseFootForceCsv
  kStreamLines = 1,     // io::ParseFootForceStreamLine, line by line
  kNumericCsv = 2,      // io::ParseNumericCsv
  kImpactPadCsv = 3,    // io::ParseImpactPadCsv
  kImpactPadLines = 4,  // io::ImpactPadLineParser as the live stream uses it (a bad line is skipped)
  kWheelEnergyCsv = 5,  // io::ParseWheelEnergyCsv
  kWheelEnergyLines = 6,
  kModes = 7,
};

constexpr std::array<io::FootForceCsvOptions, 4> kFootForceOptions = {{
    {20.0, 0.25, 1023.0},
    {100.0, 0.1, 4095.0},
    {7.5, 0.5, 1023.0},
    {1000.0, 0.01, 65535.0},
}};

bool ValidLabel(std::string_view s) {
  if (s.empty()) return false;
  for (const char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

template <class T>
bool SameBits(T a, T b) {
  if constexpr (sizeof(T) == 8)
    return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
  else
    return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
}

void FootForceCsv(std::string_view text, const io::FootForceCsvOptions& options) {
  io::FootForceRecording rec;
  try {
    rec = io::ParseFootForceCsv(text, "fuzz.csv", options);
  } catch (const io::CsvError&) {
    return;
  }
  const double step = 1.0 / options.sample_rate_hz;
  UNDERFOOT_FUZZ_CHECK(!rec.trials.empty());
  std::vector<std::string> first_seen;
  std::set<std::pair<std::string, int>> ids;
  std::size_t previous_line = 0;
  for (const auto& tr : rec.trials) {
    UNDERFOOT_FUZZ_CHECK(!tr.rows.empty());
    UNDERFOOT_FUZZ_CHECK(ValidLabel(tr.label));
    UNDERFOOT_FUZZ_CHECK(tr.trial >= 0);
    UNDERFOOT_FUZZ_CHECK(tr.first_line > previous_line);
    previous_line = tr.first_line;
    UNDERFOOT_FUZZ_CHECK(ids.emplace(tr.label, tr.trial).second);  // a trial's rows are contiguous
    bool known = false;
    for (const auto& c : first_seen) known = known || c == tr.label;
    if (!known) first_seen.push_back(tr.label);
    for (std::size_t i = 0; i < tr.rows.size(); ++i) {
      const auto& r = tr.rows[i];
      UNDERFOOT_FUZZ_CHECK(std::isfinite(r.time_s));
      UNDERFOOT_FUZZ_CHECK(r.left <= options.adc_max && r.right <= options.adc_max);
      if (i > 0) {
        const double dt = r.time_s - tr.rows[i - 1].time_s;
        UNDERFOOT_FUZZ_CHECK(dt > 0.0);
        UNDERFOOT_FUZZ_CHECK(std::fabs(dt - step) <= options.time_step_tolerance * step);
      }
    }
  }
  UNDERFOOT_FUZZ_CHECK(rec.classes == first_seen);
}

void StreamLines(std::string_view text, double adc_max) {
  using Status = io::FootForceStreamLine::Status;
  ForEachLine(text, [&](std::string_view line) {
    const io::FootForceStreamLine r = io::ParseFootForceStreamLine(line, adc_max);
    if (r.status == Status::kOk) {
      UNDERFOOT_FUZZ_CHECK(r.error.empty());
      UNDERFOOT_FUZZ_CHECK(r.left <= adc_max && r.right <= adc_max);
      // The values written back as the protocol's text read back the same.
      const std::string again = r.has_sequence ? fmt::format(" {} ,{},{}\r", r.sequence, r.left, r.right)
                                               : fmt::format("{},\t{}", r.left, r.right);
      const io::FootForceStreamLine s = io::ParseFootForceStreamLine(again, adc_max);
      UNDERFOOT_FUZZ_CHECK(s.status == Status::kOk && s.has_sequence == r.has_sequence && s.sequence == r.sequence &&
                           s.left == r.left && s.right == r.right);
    } else {
      UNDERFOOT_FUZZ_CHECK(r.status == Status::kMalformed || r.status == Status::kOutOfRange);
      UNDERFOOT_FUZZ_CHECK(!r.error.empty());
      UNDERFOOT_FUZZ_CHECK(r.column >= 1 && r.column <= line.size() + 1);
    }
  });
}

void NumericCsv(std::string_view text, unsigned variant) {
  static constexpr std::array<std::string_view, 2> kTimeAccel = {"time", "accel_x"};
  std::span<const std::string_view> required;
  if (variant == 1) required = std::span(kTimeAccel).first(1);
  if (variant == 2) required = kTimeAccel;
  io::NumericTable t;
  try {
    t = io::ParseNumericCsv(text, "fuzz.csv", required);
  } catch (const std::runtime_error&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(!t.columns.empty());
  UNDERFOOT_FUZZ_CHECK(t.values.size() == t.rows * t.columns.size());
  UNDERFOOT_FUZZ_CHECK(t.line.size() == t.rows);
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    UNDERFOOT_FUZZ_CHECK(!t.columns[c].empty());
    UNDERFOOT_FUZZ_CHECK(t.Column(t.columns[c]) == c);  // names are unique
  }
  for (const auto name : required) (void)t.Column(name);
  for (std::size_t r = 0; r < t.rows; ++r) {
    UNDERFOOT_FUZZ_CHECK(t.line[r] >= 2 && (r == 0 || t.line[r] > t.line[r - 1]));
    for (std::size_t c = 0; c < t.columns.size(); ++c) UNDERFOOT_FUZZ_CHECK(std::isfinite(t.At(r, c)));
  }
}

bool SameSlow(const core::ImpactPadSlowFrame& a, const core::ImpactPadSlowFrame& b) {
  bool same = SameBits(a.time_s, b.time_s) && SameBits(a.temperature_c, b.temperature_c);
  for (std::size_t c = 0; c < a.tactile_kpa.size(); ++c) same = same && SameBits(a.tactile_kpa[c], b.tactile_kpa[c]);
  for (std::size_t c = 0; c < a.accel_g.size(); ++c) same = same && SameBits(a.accel_g[c], b.accel_g[c]);
  return same;
}

bool SameFast(const core::ImpactPadFastFrame& a, const core::ImpactPadFastFrame& b) {
  return SameBits(a.time_s, b.time_s) && SameBits(a.acoustic, b.acoustic) && SameBits(a.capacitive, b.capacitive);
}

bool FiniteSlow(const core::ImpactPadSlowFrame& f) {
  bool ok = std::isfinite(f.time_s) && std::isfinite(f.temperature_c);
  for (const float v : f.tactile_kpa) ok = ok && std::isfinite(v);
  for (const float v : f.accel_g) ok = ok && std::isfinite(v);
  return ok;
}

bool FiniteFast(const core::ImpactPadFastFrame& f) {
  return std::isfinite(f.time_s) && std::isfinite(f.acoustic) && std::isfinite(f.capacitive);
}

void ImpactPadCsv(std::string_view text) {
  io::ImpactPadFrames frames;
  try {
    frames = io::ParseImpactPadCsv(text, "fuzz.csv");
  } catch (const io::ImpactPadCsvError&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(!frames.slow.empty() || !frames.fast.empty());
  for (std::size_t i = 0; i < frames.slow.size(); ++i) {
    UNDERFOOT_FUZZ_CHECK(FiniteSlow(frames.slow[i]));
    if (i > 0) UNDERFOOT_FUZZ_CHECK(frames.slow[i].time_s > frames.slow[i - 1].time_s);
  }
  for (std::size_t i = 0; i < frames.fast.size(); ++i) {
    UNDERFOOT_FUZZ_CHECK(FiniteFast(frames.fast[i]));
    if (i > 0) UNDERFOOT_FUZZ_CHECK(frames.fast[i].time_s > frames.fast[i - 1].time_s);
  }
  // Written merged by time as WriteImpactPadCsv does (a fast frame before a slow frame of a later
  // time, the slow frame first on equal times), the text reads back to the very same frames.
  std::string out = "# again\nclock,time_s,values\n";
  std::size_t m = 0;
  for (const auto& s : frames.slow) {
    while (m < frames.fast.size() && frames.fast[m].time_s < s.time_s) io::AppendImpactPadLine(out, frames.fast[m++]);
    io::AppendImpactPadLine(out, s);
  }
  while (m < frames.fast.size()) io::AppendImpactPadLine(out, frames.fast[m++]);
  const io::ImpactPadFrames again = io::ParseImpactPadCsv(out, "again.csv");
  UNDERFOOT_FUZZ_CHECK(again.slow.size() == frames.slow.size() && again.fast.size() == frames.fast.size());
  for (std::size_t i = 0; i < frames.slow.size(); ++i) UNDERFOOT_FUZZ_CHECK(SameSlow(again.slow[i], frames.slow[i]));
  for (std::size_t i = 0; i < frames.fast.size(); ++i) UNDERFOOT_FUZZ_CHECK(SameFast(again.fast[i], frames.fast[i]));
}

// The header's names, split and trimmed as the line parsers do: each non-empty name once.
bool NamesUnique(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ' || line.back() == '\t')) line.remove_suffix(1);
  std::set<std::string_view> seen;
  for (std::size_t start = 0;;) {
    const std::size_t comma = line.find(',', start);
    std::string_view name =
        line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    while (!name.empty() && (name.front() == ' ' || name.front() == '\t')) name.remove_prefix(1);
    while (!name.empty() && (name.back() == ' ' || name.back() == '\t')) name.remove_suffix(1);
    if (!name.empty() && !seen.insert(name).second) return false;
    if (comma == std::string_view::npos) return true;
    start = comma + 1;
  }
}

void ImpactPadLines(std::string_view text) {
  io::ImpactPadLineParser parser;
  std::optional<double> last_slow, last_fast;
  std::size_t lines = 0;
  ForEachLine(text, [&](std::string_view line) {
    const io::ImpactPadLineKind kind = parser.Parse(line);
    ++lines;
    UNDERFOOT_FUZZ_CHECK(parser.line_number() == lines);
    switch (kind) {
      case io::ImpactPadLineKind::kSlow: {
        const auto& f = parser.slow();
        UNDERFOOT_FUZZ_CHECK(FiniteSlow(f));
        UNDERFOOT_FUZZ_CHECK(!last_slow || f.time_s > *last_slow);
        UNDERFOOT_FUZZ_CHECK(!last_fast || f.time_s >= *last_fast);
        last_slow = f.time_s;
        std::string again;
        io::AppendImpactPadLine(again, f);
        UNDERFOOT_FUZZ_CHECK(!again.empty() && again.back() == '\n');
        again.pop_back();
        io::ImpactPadLineParser fresh;
        UNDERFOOT_FUZZ_CHECK(fresh.Parse(again) == io::ImpactPadLineKind::kSlow && SameSlow(fresh.slow(), f));
        break;
      }
      case io::ImpactPadLineKind::kFast: {
        const auto& f = parser.fast();
        UNDERFOOT_FUZZ_CHECK(FiniteFast(f));
        UNDERFOOT_FUZZ_CHECK(!last_fast || f.time_s > *last_fast);
        UNDERFOOT_FUZZ_CHECK(!last_slow || f.time_s >= *last_slow);
        last_fast = f.time_s;
        std::string again;
        io::AppendImpactPadLine(again, f);
        again.pop_back();
        io::ImpactPadLineParser fresh;
        UNDERFOOT_FUZZ_CHECK(fresh.Parse(again) == io::ImpactPadLineKind::kFast && SameFast(fresh.fast(), f));
        break;
      }
      case io::ImpactPadLineKind::kError: {
        const auto& e = parser.error();
        UNDERFOOT_FUZZ_CHECK(e.problem != io::ImpactPadLineProblem::kNone);
        UNDERFOOT_FUZZ_CHECK(!e.message.empty() && e.line == lines);
        UNDERFOOT_FUZZ_CHECK(e.column >= 1 && e.column <= line.size() + 1);
        UNDERFOOT_FUZZ_CHECK(e.field == 0 || !e.field_name.empty() ||
                             e.problem == io::ImpactPadLineProblem::kUnknownClock);
        (void)e.Describe();
        break;
      }
      case io::ImpactPadLineKind::kComment:
        // A header (not a '#' line) is accepted only with names that differ.
        if (line.find_first_not_of(" \t") != std::string_view::npos && line[line.find_first_not_of(" \t")] != '#')
          UNDERFOOT_FUZZ_CHECK(NamesUnique(line));
        if (line == "#reset") {  // a new recording follows (as after a reconnect)
          parser.ResetTimes();
          last_slow.reset();
          last_fast.reset();
        }
        break;
      case io::ImpactPadLineKind::kBlank:
        break;
    }
  });
}

bool ValidSurface(std::string_view s) { return s.empty() || (s.size() <= 64 && ValidLabel(s)); }

bool FiniteFrame(const io::WheelEnergyCsvFrame& f) {
  bool ok = std::isfinite(f.time_s) && std::isfinite(f.set_vx_m_s) && std::isfinite(f.set_vy_m_s);
  for (std::size_t m = 0; m < io::kWheelEnergyMotorCount; ++m) {
    ok = ok && std::isfinite(f.current_a[m]) && std::isfinite(f.speed_rad_s[m]) && std::isfinite(f.setpoint_rad_s[m]);
  }
  return ok;
}

void WheelEnergyCsv(std::string_view text) {
  io::WheelEnergyRecording rec;
  try {
    rec = io::ParseWheelEnergyCsv(text, "fuzz.csv");
  } catch (const io::WheelEnergyCsvError&) {
    return;
  }
  UNDERFOOT_FUZZ_CHECK(!rec.frames.empty());
  for (std::size_t i = 0; i < rec.frames.size(); ++i) {
    UNDERFOOT_FUZZ_CHECK(FiniteFrame(rec.frames[i]));
    UNDERFOOT_FUZZ_CHECK(ValidSurface(rec.frames[i].surface));
    UNDERFOOT_FUZZ_CHECK(rec.has_truth || rec.frames[i].surface.empty());
    if (i > 0) UNDERFOOT_FUZZ_CHECK(rec.frames[i].time_s > rec.frames[i - 1].time_s);
  }
  for (std::size_t c = 0; c < rec.commands.size(); ++c) {
    UNDERFOOT_FUZZ_CHECK(rec.commands[c].first <= rec.frames.size());
    if (c > 0) UNDERFOOT_FUZZ_CHECK(rec.commands[c].first >= rec.commands[c - 1].first);
  }
  // Written back as WriteWheelEnergyCsv does, the text reads back to an equal recording.
  std::string out = "# again\n" + io::WheelEnergyHeader(rec.has_truth) + "\n";
  std::size_t c = 0;
  for (std::size_t i = 0; i <= rec.frames.size(); ++i) {
    while (c < rec.commands.size() && rec.commands[c].first <= i)
      out += io::FormatWheelEnergyCommand(rec.commands[c++].second) + "\n";
    if (i < rec.frames.size()) io::AppendWheelEnergyLine(out, rec.frames[i], rec.has_truth);
  }
  const io::WheelEnergyRecording again = io::ParseWheelEnergyCsv(out, "again.csv");
  UNDERFOOT_FUZZ_CHECK(again == rec);
}

void WheelEnergyLines(std::string_view text) {
  io::WheelEnergyLineParser parser;
  std::optional<double> last_time;
  std::size_t lines = 0;
  ForEachLine(text, [&](std::string_view line) {
    const io::WheelEnergyLineKind kind = parser.Parse(line);
    ++lines;
    UNDERFOOT_FUZZ_CHECK(parser.line_number() == lines);
    UNDERFOOT_FUZZ_CHECK(parser.header_fields() == 0 || parser.header_fields() == io::kWheelEnergyFields ||
                         parser.header_fields() == io::kWheelEnergyFieldsWithTruth);
    switch (kind) {
      case io::WheelEnergyLineKind::kFrame: {
        const auto& f = parser.frame();
        const std::size_t fields = parser.frame_fields();
        UNDERFOOT_FUZZ_CHECK(fields == io::kWheelEnergyFields || fields == io::kWheelEnergyFieldsWithTruth);
        UNDERFOOT_FUZZ_CHECK(parser.header_fields() == 0 || parser.header_fields() == fields);
        UNDERFOOT_FUZZ_CHECK(FiniteFrame(f) && ValidSurface(f.surface));
        UNDERFOOT_FUZZ_CHECK(fields == io::kWheelEnergyFieldsWithTruth || f.surface.empty());
        UNDERFOOT_FUZZ_CHECK(!last_time || f.time_s > *last_time);
        last_time = f.time_s;
        std::string again;
        io::AppendWheelEnergyLine(again, f, fields == io::kWheelEnergyFieldsWithTruth);
        UNDERFOOT_FUZZ_CHECK(!again.empty() && again.back() == '\n');
        again.pop_back();
        io::WheelEnergyLineParser fresh;
        UNDERFOOT_FUZZ_CHECK(fresh.Parse(again) == io::WheelEnergyLineKind::kFrame && fresh.frame() == f &&
                             fresh.frame_fields() == fields);
        break;
      }
      case io::WheelEnergyLineKind::kCommand: {
        const auto& cmd = parser.command();
        if (cmd.kind == io::WheelEnergyCommandKind::kIdentify) {
          UNDERFOOT_FUZZ_CHECK(!cmd.surface.empty() && ValidSurface(cmd.surface));
        } else {
          UNDERFOOT_FUZZ_CHECK(cmd.surface.empty());
        }
        io::WheelEnergyLineParser fresh;
        UNDERFOOT_FUZZ_CHECK(fresh.Parse(io::FormatWheelEnergyCommand(cmd)) == io::WheelEnergyLineKind::kCommand &&
                             fresh.command() == cmd);
        break;
      }
      case io::WheelEnergyLineKind::kError: {
        const auto& e = parser.error();
        UNDERFOOT_FUZZ_CHECK(e.problem != io::WheelEnergyLineProblem::kNone);
        UNDERFOOT_FUZZ_CHECK(!e.message.empty() && e.line == lines);
        UNDERFOOT_FUZZ_CHECK(e.column >= 1 && e.column <= line.size() + 1);
        UNDERFOOT_FUZZ_CHECK(e.field <= io::kWheelEnergyFieldsWithTruth);
        (void)e.Describe();
        break;
      }
      case io::WheelEnergyLineKind::kComment:
      case io::WheelEnergyLineKind::kBlank:
        break;
    }
  });
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const unsigned mode = data[0] % kModes;
  const unsigned variant = (data[0] / kModes) % 4;
  const std::string_view text = underfoot::fuzz::AsText(std::span(data + 1, size - 1));
  switch (mode) {
    case kFootForceCsv:
      FootForceCsv(text, kFootForceOptions[variant]);
      break;
    case kStreamLines:
      StreamLines(text, kFootForceOptions[variant].adc_max);
      break;
    case kNumericCsv:
      NumericCsv(text, variant);
      break;
    case kImpactPadCsv:
      ImpactPadCsv(text);
      break;
    case kImpactPadLines:
      ImpactPadLines(text);
      break;
    case kWheelEnergyCsv:
      WheelEnergyCsv(text);
      break;
    case kWheelEnergyLines:
      WheelEnergyLines(text);
      break;
    default:
      break;
  }
  return 0;
}
