// Wheel-energy frame lines (src/io/include/underfoot/io/wheel_energy_csv.hpp, docs/formats.md).
#include "underfoot/io/wheel_energy_csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <iterator>
#include <system_error>
#include <unordered_map>

#include "csv_header.hpp"
#include "underfoot/io/input_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {
namespace {

constexpr std::array<std::string_view, kWheelEnergyFieldsWithTruth> kNames = {
    "time_s",     "current_0",  "current_1",  "current_2", "speed_0", "speed_1", "speed_2",
    "setpoint_0", "setpoint_1", "setpoint_2", "set_vx",    "set_vy",  "surface"};

constexpr std::size_t kMaxNameLength = 64;

constexpr bool IsSpace(char c) { return c == ' ' || c == '\t'; }

bool IsNameChar(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-';
}

bool IsName(std::string_view s) {
  if (s.empty() || s.size() > kMaxNameLength) return false;
  for (const char c : s)
    if (!IsNameChar(c)) return false;
  return true;
}

enum class NumberStatus { kOk, kNotANumber, kNonFinite };

NumberStatus ParseNumber(std::string_view s, double& out) {
  if (s.size() > 1 && s.front() == '+' && s[1] != '-' && s[1] != '+') s.remove_prefix(1);
  if (s.empty()) return NumberStatus::kNotANumber;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  if (ptr != s.data() + s.size()) return NumberStatus::kNotANumber;
  if (ec == std::errc::result_out_of_range) return NumberStatus::kNonFinite;
  if (ec != std::errc()) return NumberStatus::kNotANumber;
  return std::isfinite(out) ? NumberStatus::kOk : NumberStatus::kNonFinite;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && IsSpace(s.front())) s.remove_prefix(1);
  while (!s.empty() && IsSpace(s.back())) s.remove_suffix(1);
  return s;
}

const char* Unit(std::size_t field) {
  if (field == 1) return "a finite time in seconds";
  if (field <= 4) return "a finite motor current in A";
  if (field <= 7) return "a finite wheel speed in rad/s";
  if (field <= 10) return "a finite speed set-point in rad/s";
  return "a finite set velocity in m/s";
}

}  // namespace

std::string_view WheelEnergyFieldName(std::size_t field) {
  return field >= 1 && field <= kNames.size() ? kNames[field - 1] : std::string_view{};
}

std::string WheelEnergyHeader(bool with_truth) {
  std::string h;
  const std::size_t n = with_truth ? kWheelEnergyFieldsWithTruth : kWheelEnergyFields;
  for (std::size_t k = 0; k < n; ++k) {
    if (k > 0) h += ',';
    h.append(kNames[k]);
  }
  return h;
}

std::string FormatWheelEnergyCommand(const WheelEnergyCommand& c) {
  switch (c.kind) {
    case WheelEnergyCommandKind::kIdentify:
      return "!identify " + c.surface;
    case WheelEnergyCommandKind::kIdentifyEnd:
      return "!identify-end";
    case WheelEnergyCommandKind::kIdentifyCancel:
      return "!identify-cancel";
  }
  return "!identify-cancel";
}

std::string WheelEnergyLineError::Describe() const {
  if (field == 0) return fmt::format("{}:{}: {}", line, column, message);
  return fmt::format("{}:{}: field {} '{}': {}", line, column, field, field_name, message);
}

WheelEnergyLineKind WheelEnergyLineParser::Fail(WheelEnergyLineProblem problem, std::size_t field, std::size_t column,
                                                std::string message) {
  error_.problem = problem;
  error_.line = line_;
  error_.column = column;
  error_.field = field;
  error_.field_name = std::string(WheelEnergyFieldName(field));
  error_.message = std::move(message);
  return WheelEnergyLineKind::kError;
}

WheelEnergyLineKind WheelEnergyLineParser::ParseCommand(std::string_view text, std::size_t column) {
  // text starts after the '!'.
  std::size_t i = 0;
  while (i < text.size() && !IsSpace(text[i])) ++i;
  const std::string_view word = text.substr(0, i);
  const std::string_view rest = Trim(text.substr(i));
  const std::size_t rest_column = column + 1 + static_cast<std::size_t>(rest.data() - text.data());
  constexpr const char* kKnown = "expected '!identify <name>', '!identify-end' or '!identify-cancel'";
  if (word == "identify") {
    if (rest.empty())
      return Fail(WheelEnergyLineProblem::kBadCommand, 0, column, "'!identify' needs the new surface's name");
    if (!IsName(rest))
      return Fail(WheelEnergyLineProblem::kBadCommand, 0, rest_column,
                  fmt::format("expected a surface name of 1..{} characters [A-Za-z0-9_-], found '{}'", kMaxNameLength,
                              ShownText(rest)));
    command_ = {WheelEnergyCommandKind::kIdentify, std::string(rest)};
    return WheelEnergyLineKind::kCommand;
  }
  if (word == "identify-end" || word == "identify-cancel") {
    if (!rest.empty())
      return Fail(WheelEnergyLineProblem::kBadCommand, 0, rest_column,
                  fmt::format("'!{}' takes no argument, found '{}'", word, ShownText(rest)));
    command_ = {word == "identify-end" ? WheelEnergyCommandKind::kIdentifyEnd : WheelEnergyCommandKind::kIdentifyCancel,
                {}};
    return WheelEnergyLineKind::kCommand;
  }
  return Fail(WheelEnergyLineProblem::kBadCommand, 0, column,
              fmt::format("unknown command '!{}', {}", ShownText(word), kKnown));
}

WheelEnergyLineKind WheelEnergyLineParser::Parse(std::string_view line) {
  ++line_;
  std::size_t n = line.size();
  while (n > 0 && (line[n - 1] == '\r' || IsSpace(line[n - 1]))) --n;
  std::size_t i = 0;
  while (i < n && IsSpace(line[i])) ++i;
  if (i == n) return WheelEnergyLineKind::kBlank;
  if (line[i] == '#') return WheelEnergyLineKind::kComment;
  if (line[i] == '!') return ParseCommand(line.substr(i + 1, n - i - 1), i + 1);

  std::array<std::string_view, kWheelEnergyFieldsWithTruth> fields{};
  std::array<std::size_t, kWheelEnergyFieldsWithTruth> columns{};
  const std::size_t count = detail::SplitFields(line, i, n, fields, columns);

  if (fields[0] == "time_s") {
    // A name given twice is named (with its column) before the header is compared.
    if (const auto repeated = detail::FindRepeatedColumn(line, i, n)) {
      return Fail(WheelEnergyLineProblem::kBadHeader, 0, repeated->column, repeated->message);
    }
    const bool ok_count = count == kWheelEnergyFields || count == kWheelEnergyFieldsWithTruth;
    bool ok = ok_count;
    for (std::size_t k = 0; ok && k < count; ++k) ok = fields[k] == kNames[k];
    if (!ok)
      return Fail(WheelEnergyLineProblem::kBadHeader, 0, 1,
                  fmt::format("expected the header '{}' (the ',surface' column optional)", WheelEnergyHeader(false)));
    if (seen_content_)
      return Fail(WheelEnergyLineProblem::kBadHeader, 0, 1, "a header is only allowed before the first frame");
    seen_content_ = true;
    header_fields_ = count;
    return WheelEnergyLineKind::kComment;
  }

  if (header_fields_ != 0 ? count != header_fields_
                          : (count != kWheelEnergyFields && count != kWheelEnergyFieldsWithTruth)) {
    return Fail(
        WheelEnergyLineProblem::kFieldCount, 0, 1,
        header_fields_ == kWheelEnergyFieldsWithTruth
            ? fmt::format("a frame has 13 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy, "
                          "surface) after this header, found {}",
                          count)
        : header_fields_ == kWheelEnergyFields
            ? fmt::format("a frame has 12 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy) "
                          "after this header, found {}",
                          count)
            : fmt::format("a frame has 12 fields (time_s, current_0..2, speed_0..2, setpoint_0..2, set_vx, set_vy) "
                          "or 13 (with surface), found {}",
                          count));
  }
  std::array<double, kWheelEnergyFields> v{};
  for (std::size_t k = 0; k < kWheelEnergyFields; ++k) {
    const auto st = ParseNumber(fields[k], v[k]);
    if (st != NumberStatus::kOk)
      return Fail(
          st == NumberStatus::kNonFinite ? WheelEnergyLineProblem::kNonFinite : WheelEnergyLineProblem::kNotANumber,
          k + 1, columns[k], fmt::format("expected {}, found '{}'", Unit(k + 1), ShownText(fields[k])));
  }
  std::string_view surface;
  if (count == kWheelEnergyFieldsWithTruth) {
    const std::string_view s = fields[kWheelEnergyFields];
    if (s != "-1" && s != "undefined") {
      if (!IsName(s))
        return Fail(WheelEnergyLineProblem::kBadSurface, kWheelEnergyFieldsWithTruth, columns[kWheelEnergyFields],
                    fmt::format("expected a surface name [A-Za-z0-9_-], -1 or undefined, found '{}'", ShownText(s)));
      surface = s;
    }
  }
  if (has_time_ && !(v[0] > last_time_s_))
    return Fail(WheelEnergyLineProblem::kTimeNotIncreasing, 1, columns[0],
                fmt::format("time {} s is not after the previous frame's {} s", v[0], last_time_s_));
  seen_content_ = true;
  frame_fields_ = count;
  has_time_ = true;
  last_time_s_ = v[0];
  frame_.time_s = v[0];
  for (std::size_t m = 0; m < kWheelEnergyMotorCount; ++m) {
    frame_.current_a[m] = v[1 + m];
    frame_.speed_rad_s[m] = v[4 + m];
    frame_.setpoint_rad_s[m] = v[7 + m];
  }
  frame_.set_vx_m_s = v[10];
  frame_.set_vy_m_s = v[11];
  frame_.surface.assign(surface.data(), surface.size());  // reuses the capacity: no allocation per line
  return WheelEnergyLineKind::kFrame;
}

WheelEnergyRecording ParseWheelEnergyCsv(std::string_view text, const std::string& name) {
  WheelEnergyRecording out;
  WheelEnergyLineParser parser;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const void* hit = std::memchr(text.data() + pos, '\n', text.size() - pos);
    const std::size_t end =
        hit == nullptr ? text.size() : static_cast<std::size_t>(static_cast<const char*>(hit) - text.data());
    const std::string_view line = text.substr(pos, end - pos);
    switch (parser.Parse(line)) {
      case WheelEnergyLineKind::kFrame:
        out.frames.push_back(parser.frame());
        if (parser.frame_fields() == kWheelEnergyFieldsWithTruth) out.has_truth = true;
        break;
      case WheelEnergyLineKind::kCommand:
        out.commands.emplace_back(out.frames.size(), parser.command());
        break;
      case WheelEnergyLineKind::kComment:
      case WheelEnergyLineKind::kBlank:
        break;
      case WheelEnergyLineKind::kError:
        throw WheelEnergyCsvError(fmt::format("{}:{}", name, parser.error().Describe()));
    }
    pos = end + 1;
  }
  if (parser.header_fields() == kWheelEnergyFieldsWithTruth) out.has_truth = true;
  if (out.frames.empty())
    throw WheelEnergyCsvError(fmt::format("{}: no frames (expected lines of '{}')", name, WheelEnergyHeader(true)));
  return out;
}

WheelEnergyRecording ReadWheelEnergyCsv(const std::filesystem::path& path) {
  return ParseWheelEnergyCsv(ReadInputFileAs<WheelEnergyCsvError>(path, kRecordingCsvLimits), path.string());
}

void AppendWheelEnergyLine(std::string& out, const WheelEnergyCsvFrame& f, bool with_truth) {
  auto it = std::back_inserter(out);
  it = fmt::format_to(it, "{}", f.time_s);
  for (const double x : f.current_a) it = fmt::format_to(it, ",{}", x);
  for (const double x : f.speed_rad_s) it = fmt::format_to(it, ",{}", x);
  for (const double x : f.setpoint_rad_s) it = fmt::format_to(it, ",{}", x);
  it = fmt::format_to(it, ",{},{}", f.set_vx_m_s, f.set_vy_m_s);
  if (with_truth) it = fmt::format_to(it, ",{}", f.surface.empty() ? std::string("-1") : CsvField(f.surface));
  out += '\n';
}

void WriteWheelEnergyCsv(const std::filesystem::path& path, const WheelEnergyRecording& r,
                         std::span<const std::string> comments) {
  // Atomic (output_file.hpp): a failed write leaves the old file, never a part of the new one.
  AtomicOutputFile out(path);
  std::string buf;
  for (const auto& c : comments) buf += fmt::format("# {}\n", c);
  buf += WheelEnergyHeader(r.has_truth) + "\n";
  std::size_t c = 0;
  for (std::size_t i = 0; i <= r.frames.size(); ++i) {
    while (c < r.commands.size() && r.commands[c].first <= i)
      buf += FormatWheelEnergyCommand(r.commands[c++].second) + "\n";
    if (i < r.frames.size()) AppendWheelEnergyLine(buf, r.frames[i], r.has_truth);
    if (buf.size() > (1u << 20)) {
      out.Write(buf);
      buf.clear();
    }
  }
  out.Write(buf);
  out.Commit();
}

}  // namespace underfoot::io
