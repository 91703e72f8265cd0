#include "underfoot/io/foot_force_csv.hpp"
#include "underfoot/io/shown_text.hpp"

#include <fmt/format.h>

#include <array>
#include <cctype>
#include <charconv>
#include <iterator>
#include <cmath>
#include <fstream>
#include <sstream>

namespace underfoot::io {
namespace {

constexpr std::array<std::string_view, 5> kColumns = {"time_s", "left", "right", "label", "trial"};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    out.push_back(Trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

bool ParseInt(std::string_view s, long long& out) {
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool ParseDouble(std::string_view s, double& out) {
  if (s.empty()) return false;
  auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

bool ValidLabel(std::string_view s) {
  if (s.empty()) return false;
  for (const char c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

}  // namespace

FootForceRecording ReadFootForceCsv(const std::filesystem::path& path, const FootForceCsvOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CsvError(fmt::format("{}: cannot open for reading", path.string()));
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return ParseFootForceCsv(buffer.str(), path.string(), options);
}

FootForceRecording ParseFootForceCsv(std::string_view text, const std::string& name, const FootForceCsvOptions& options) {
  FootForceRecording rec;
  const double step = 1.0 / options.sample_rate_hz;
  std::size_t line_no = 0;
  bool header_seen = false;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const auto nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    line = Trim(line);
    if (line.empty() || line.front() == '#') continue;
    const auto where = [&](std::string_view column) {
      return column.empty() ? fmt::format("{}:{}", name, line_no) : fmt::format("{}:{}: column '{}'", name, line_no, column);
    };
    const auto fields = SplitCommas(line);
    if (!header_seen) {
      bool ok = fields.size() == kColumns.size();
      for (std::size_t i = 0; ok && i < kColumns.size(); ++i) ok = fields[i] == kColumns[i];
      if (!ok) {
        throw CsvError(fmt::format("{}: expected the header 'time_s,left,right,label,trial', found '{}'", where(""), ShownText(line)));
      }
      header_seen = true;
      continue;
    }
    if (fields.size() != kColumns.size()) {
      throw CsvError(fmt::format("{}: expected {} columns (time_s,left,right,label,trial), found {}", where(""),
                                 kColumns.size(), fields.size()));
    }
    double t = 0.0;
    if (!ParseDouble(fields[0], t) || !std::isfinite(t)) {
      throw CsvError(fmt::format("{}: expected a finite time in seconds, found '{}'", where("time_s"), ShownText(fields[0])));
    }
    std::uint16_t adc[2] = {0, 0};
    for (int c = 0; c < 2; ++c) {
      long long v = 0;
      if (!ParseInt(fields[1 + c], v) || v < 0 || static_cast<double>(v) > options.adc_max) {
        throw CsvError(fmt::format("{}: expected an integer ADC count 0..{}, found '{}'", where(kColumns[1 + c]),
                                   options.adc_max, ShownText(fields[1 + c])));
      }
      adc[c] = static_cast<std::uint16_t>(v);
    }
    if (!ValidLabel(fields[3])) {
      throw CsvError(fmt::format("{}: expected a surface name of letters, digits, '_' or '-', found '{}'", where("label"),
                                 ShownText(fields[3])));
    }
    long long trial = 0;
    if (!ParseInt(fields[4], trial) || trial < 0 || trial > 1000000000) {
      throw CsvError(fmt::format("{}: expected a trial id >= 0, found '{}'", where("trial"), ShownText(fields[4])));
    }
    const std::string label(fields[3]);
    if (rec.trials.empty() || rec.trials.back().trial != trial || rec.trials.back().label != label) {
      for (const auto& tr : rec.trials) {
        if (tr.trial == trial && tr.label == label) {
          throw CsvError(fmt::format("{}: trial {} on '{}' started at line {} and resumes here; a trial's rows must be contiguous",
                                     where("trial"), trial, label, tr.first_line));
        }
      }
      rec.trials.push_back({label, static_cast<int>(trial), {}, line_no});
      bool known = false;
      for (const auto& c : rec.classes) known = known || c == label;
      if (!known) rec.classes.push_back(label);
    } else {
      const double dt = t - rec.trials.back().rows.back().time_s;
      if (!(dt > 0.0)) {
        throw CsvError(fmt::format("{}: time must increase within a trial, found {} after {}", where("time_s"), t,
                                   rec.trials.back().rows.back().time_s));
      }
      if (std::fabs(dt - step) > options.time_step_tolerance * step) {
        throw CsvError(fmt::format("{}: gap in the recording: time step {:.4f} s, expected {:.4f} s ({} Hz); split the trial "
                                   "at the gap or resample", where("time_s"), dt, step, options.sample_rate_hz));
      }
    }
    rec.trials.back().rows.push_back({t, adc[0], adc[1]});
  }
  if (!header_seen) throw CsvError(fmt::format("{}: empty file, expected the header 'time_s,left,right,label,trial'", name));
  if (rec.trials.empty()) throw CsvError(fmt::format("{}: no data rows after the header", name));
  return rec;
}

void WriteFootForceCsv(const std::filesystem::path& path, const FootForceRecording& recording, double sample_rate_hz) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw CsvError(fmt::format("{}: cannot open for writing", path.string()));
  out << "time_s,left,right,label,trial\n";
  const int decimals = sample_rate_hz <= 1000.0 ? 3 : 6;
  std::string buf;
  for (const auto& tr : recording.trials) {
    for (const auto& r : tr.rows) {
      buf.clear();
      fmt::format_to(std::back_inserter(buf), "{:.{}f},{},{},{},{}\n", r.time_s, decimals, r.left, r.right, tr.label, tr.trial);
      out << buf;
    }
  }
  out.flush();
  if (!out) throw CsvError(fmt::format("{}: write failed", path.string()));
}

std::optional<std::pair<std::uint16_t, std::uint16_t>> ParseAdcPairLine(std::string_view line, double adc_max,
                                                                        std::string& error) {
  line = Trim(line);
  const auto fields = SplitCommas(line);
  if (fields.size() != 2) {
    error = fmt::format("expected 'left,right' (2 integers), found {} field(s) in '{}'", fields.size(), ShownText(line));
    return std::nullopt;
  }
  std::uint16_t v[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    long long x = 0;
    if (!ParseInt(fields[i], x) || x < 0 || static_cast<double>(x) > adc_max) {
      error = fmt::format("{} value '{}' is not an ADC count 0..{}", i == 0 ? "left" : "right", ShownText(fields[i]), adc_max);
      return std::nullopt;
    }
    v[i] = static_cast<std::uint16_t>(x);
  }
  return std::make_pair(v[0], v[1]);
}

}  // namespace underfoot::io
