#include "underfoot/io/impact_pad_csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <iterator>
#include <system_error>
#include <unordered_map>

#include "csv_header.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {
namespace {

constexpr std::array<std::string_view, kImpactPadSlowFields> kSlowNames = {
    "clock",      "time_s",     "cell0_kpa", "cell1_kpa", "cell2_kpa", "cell3_kpa",
    "cell4_kpa",  "cell5_kpa",  "cell6_kpa", "cell7_kpa", "cell8_kpa", "cell9_kpa",
    "cell10_kpa", "cell11_kpa", "ax_g",      "ay_g",      "az_g",      "temperature_c"};
constexpr std::array<std::string_view, kImpactPadFastFields> kFastNames = {"clock", "time_s", "acoustic", "capacitive"};

constexpr bool IsSpace(char c) { return c == ' ' || c == '\t'; }

enum class NumberStatus { kOk, kNotANumber, kNonFinite };

// A decimal number filling the whole field (a leading '+' accepted); "nan", "inf" and values
// outside T's range are reported as non-finite.
template <class T>
NumberStatus ParseNumber(std::string_view s, T& out) {
  if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  if (s.empty()) return NumberStatus::kNotANumber;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (ptr != s.data() + s.size()) return NumberStatus::kNotANumber;
  if (ec == std::errc::result_out_of_range) return NumberStatus::kNonFinite;
  if (ec != std::errc()) return NumberStatus::kNotANumber;
  return std::isfinite(out) ? NumberStatus::kOk : NumberStatus::kNonFinite;
}

}  // namespace

std::string_view ImpactPadFieldName(char clock, std::size_t field) {
  if (field == 0) return {};
  if (clock == 's') return field <= kSlowNames.size() ? kSlowNames[field - 1] : std::string_view{};
  if (clock == 'f') return field <= kFastNames.size() ? kFastNames[field - 1] : std::string_view{};
  return field <= 2 ? kSlowNames[field - 1] : std::string_view{};
}

std::string ImpactPadLineError::Describe() const {
  if (field == 0) return fmt::format("{}:{}: {}", line, column, message);
  return fmt::format("{}:{}: field {} '{}': {}", line, column, field, field_name, message);
}

void ImpactPadLineParser::ResetTimes() {
  has_slow_ = has_fast_ = false;
  last_slow_s_ = last_fast_s_ = 0;
}

ImpactPadLineKind ImpactPadLineParser::Fail(ImpactPadLineProblem problem, std::size_t field, std::size_t column,
                                            std::string message) {
  error_.problem = problem;
  error_.line = line_;
  error_.column = column;
  error_.field = field;
  error_.field_name = field == 0 ? std::string() : std::string(ImpactPadFieldName(clock_, field));
  error_.message = std::move(message);
  return ImpactPadLineKind::kError;
}

ImpactPadLineKind ImpactPadLineParser::Parse(std::string_view line) {
  ++line_;
  std::size_t n = line.size();
  while (n > 0 && (line[n - 1] == '\r' || IsSpace(line[n - 1]))) --n;
  std::size_t i = 0;
  while (i < n && IsSpace(line[i])) ++i;
  if (i == n) return ImpactPadLineKind::kBlank;
  if (line[i] == '#') return ImpactPadLineKind::kComment;

  // Split into at most kImpactPadSlowFields stored fields (the count goes on past them).
  std::array<std::string_view, kImpactPadSlowFields> fields{};
  std::array<std::size_t, kImpactPadSlowFields> columns{};
  const std::size_t count = detail::SplitFields(line, i, n, fields, columns);

  const bool first_content = !seen_content_;
  seen_content_ = true;
  if (first_content && fields[0] == "clock") {  // the optional header: its names must differ
    if (const auto repeated = detail::FindRepeatedColumn(line, i, n)) {
      seen_content_ = false;  // a refused line changes no state
      return Fail(ImpactPadLineProblem::kBadHeader, 0, repeated->column, repeated->message);
    }
    return ImpactPadLineKind::kComment;
  }

  clock_ = fields[0].size() == 1 ? fields[0][0] : '?';
  if (clock_ != 's' && clock_ != 'f') {
    clock_ = '?';
    return Fail(
        ImpactPadLineProblem::kUnknownClock, 1, columns[0],
        fmt::format("expected the clock 's' (slow frame) or 'f' (fast frame), found '{}'", ShownText(fields[0])));
  }
  const bool is_slow = clock_ == 's';
  const std::size_t expected = is_slow ? kImpactPadSlowFields : kImpactPadFastFields;
  if (count != expected) {
    return Fail(
        ImpactPadLineProblem::kFieldCount, 0, 1,
        is_slow ? fmt::format(
                      "a slow frame has {} fields (s,time_s,12 tactile cells,ax_g,ay_g,az_g,temperature_c), found {}",
                      expected, count)
                : fmt::format("a fast frame has {} fields (f,time_s,acoustic,capacitive), found {}", expected, count));
  }
  const auto number_error = [&](NumberStatus status, std::size_t k, const char* what) {
    return Fail(
        status == NumberStatus::kNonFinite ? ImpactPadLineProblem::kNonFinite : ImpactPadLineProblem::kNotANumber,
        k + 1, columns[k], fmt::format("expected {}, found '{}'", what, ShownText(fields[k])));
  };
  double t = 0;
  if (const auto st = ParseNumber(fields[1], t); st != NumberStatus::kOk)
    return number_error(st, 1, "a finite time in seconds");
  if (is_slow) {
    core::ImpactPadSlowFrame f{};
    f.time_s = t;
    for (std::size_t c = 0; c < core::kImpactPadTactileCells; ++c) {
      if (const auto st = ParseNumber(fields[2 + c], f.tactile_kpa[c]); st != NumberStatus::kOk)
        return number_error(st, 2 + c, "a finite pressure in kPa (float)");
    }
    for (std::size_t a = 0; a < 3; ++a) {
      if (const auto st = ParseNumber(fields[14 + a], f.accel_g[a]); st != NumberStatus::kOk)
        return number_error(st, 14 + a, "a finite acceleration in g (float)");
    }
    if (const auto st = ParseNumber(fields[17], f.temperature_c); st != NumberStatus::kOk)
      return number_error(st, 17, "a finite temperature in deg C (float)");
    if (has_slow_ && !(t > last_slow_s_))
      return Fail(ImpactPadLineProblem::kTimeNotIncreasing, 2, columns[1],
                  fmt::format("time {} s is not after the previous slow frame's {} s", t, last_slow_s_));
    if (has_fast_ && t < last_fast_s_)
      return Fail(ImpactPadLineProblem::kTimeNotIncreasing, 2, columns[1],
                  fmt::format("time {} s is before the previous fast frame's {} s (frames must come in time order)", t,
                              last_fast_s_));
    slow_ = f;
    has_slow_ = true;
    last_slow_s_ = t;
    return ImpactPadLineKind::kSlow;
  }
  core::ImpactPadFastFrame f{};
  f.time_s = t;
  if (const auto st = ParseNumber(fields[2], f.acoustic); st != NumberStatus::kOk)
    return number_error(st, 2, "a finite microphone sample (float, full scale +-1)");
  if (const auto st = ParseNumber(fields[3], f.capacitive); st != NumberStatus::kOk)
    return number_error(st, 3, "a finite capacitive voltage (float, 0..1 of the supply)");
  if (has_fast_ && !(t > last_fast_s_))
    return Fail(ImpactPadLineProblem::kTimeNotIncreasing, 2, columns[1],
                fmt::format("time {} s is not after the previous fast frame's {} s", t, last_fast_s_));
  if (has_slow_ && t < last_slow_s_)
    return Fail(ImpactPadLineProblem::kTimeNotIncreasing, 2, columns[1],
                fmt::format("time {} s is before the previous slow frame's {} s (frames must come in time order)", t,
                            last_slow_s_));
  fast_ = f;
  has_fast_ = true;
  last_fast_s_ = t;
  return ImpactPadLineKind::kFast;
}

ImpactPadFrames ParseImpactPadCsv(std::string_view text, const std::string& name) {
  ImpactPadFrames out;
  ImpactPadLineParser parser;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const void* hit = std::memchr(text.data() + pos, '\n', text.size() - pos);
    const std::size_t end =
        hit == nullptr ? text.size() : static_cast<std::size_t>(static_cast<const char*>(hit) - text.data());
    switch (parser.Parse(text.substr(pos, end - pos))) {
      case ImpactPadLineKind::kSlow:
        out.slow.push_back(parser.slow());
        break;
      case ImpactPadLineKind::kFast:
        out.fast.push_back(parser.fast());
        break;
      case ImpactPadLineKind::kComment:
      case ImpactPadLineKind::kBlank:
        break;
      case ImpactPadLineKind::kError:
        throw ImpactPadCsvError(fmt::format("{}:{}", name, parser.error().Describe()));
    }
    pos = end + 1;
  }
  if (out.slow.empty() && out.fast.empty())
    throw ImpactPadCsvError(fmt::format("{}: no frames (expected 's,...' and 'f,...' lines)", name));
  return out;
}

ImpactPadFrames ReadImpactPadCsv(const std::filesystem::path& path) {
  return ParseImpactPadCsv(ReadInputFileAs<ImpactPadCsvError>(path, kImpactPadCsvLimits), path.string());
}

void AppendImpactPadLine(std::string& out, const core::ImpactPadSlowFrame& f) {
  auto it = std::back_inserter(out);
  it = fmt::format_to(it, "s,{}", f.time_s);
  for (const float v : f.tactile_kpa) it = fmt::format_to(it, ",{}", v);
  fmt::format_to(it, ",{},{},{},{}\n", f.accel_g[0], f.accel_g[1], f.accel_g[2], f.temperature_c);
}

void AppendImpactPadLine(std::string& out, const core::ImpactPadFastFrame& f) {
  fmt::format_to(std::back_inserter(out), "f,{},{},{}\n", f.time_s, f.acoustic, f.capacitive);
}

void WriteImpactPadCsv(const std::filesystem::path& path, std::span<const core::ImpactPadSlowFrame> slow,
                       std::span<const core::ImpactPadFastFrame> fast, std::span<const std::string> comments) {
  // Atomic (output_file.hpp): a failed write leaves the old file, never a part of the new one.
  AtomicOutputFile out(path);
  std::string buf;
  for (const auto& c : comments) buf += fmt::format("# {}\n", c);
  buf += "clock,time_s,values\n";
  constexpr std::size_t kFlushBytes = 1 << 20;
  std::size_t m = 0;
  const auto flush = [&](bool always) {
    if (!always && buf.size() < kFlushBytes) return;
    out.Write(buf);
    buf.clear();
  };
  for (const auto& s : slow) {
    while (m < fast.size() && fast[m].time_s < s.time_s) {
      AppendImpactPadLine(buf, fast[m++]);
      flush(false);
    }
    AppendImpactPadLine(buf, s);
    flush(false);
  }
  while (m < fast.size()) {
    AppendImpactPadLine(buf, fast[m++]);
    flush(false);
  }
  flush(true);
  out.Commit();
}

}  // namespace underfoot::io
