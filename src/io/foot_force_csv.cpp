#include "underfoot/io/foot_force_csv.hpp"

#include <fmt/format.h>

#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <iterator>
#include <set>
#include <unordered_map>

#include "underfoot/io/input_file.hpp"
#include "underfoot/io/names.hpp"
#include "underfoot/io/output_file.hpp"
#include "underfoot/io/shown_text.hpp"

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
  return ParseFootForceCsv(ReadInputFileAs<CsvError>(path, kRecordingCsvLimits), path.string(), options);
}

FootForceRecording ParseFootForceCsv(std::string_view text, const std::string& name,
                                     const FootForceCsvOptions& options) {
  FootForceRecording rec;
  const double step = 1.0 / options.sample_rate_hz;
  std::size_t line_no = 0;
  bool header_seen = false;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const auto nl = text.find('\n', pos);
    std::string_view line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    const char* const line_start = line.data();
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    ++line_no;
    line = Trim(line);
    if (line.empty() || line.front() == '#') continue;
    const auto fields = SplitCommas(line);
    // "file:line" for a whole-line problem; "file:line:column: column 'name'" (1-based byte column
    // of the field) for a field's.
    const auto where = [&](int field) {
      if (field < 0) return fmt::format("{}:{}", name, line_no);
      const auto column = static_cast<std::size_t>(fields[static_cast<std::size_t>(field)].data() - line_start) + 1;
      return fmt::format("{}:{}:{}: column '{}'", name, line_no, column, kColumns[static_cast<std::size_t>(field)]);
    };
    if (!header_seen) {
      std::unordered_map<std::string_view, std::size_t> first;  // header name -> its field
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const auto [it, added] = first.emplace(fields[i], i);
        if (!added && !fields[i].empty()) {
          throw CsvError(fmt::format("{}:{}:{}: column '{}' appears twice in the header (first at column {})", name,
                                     line_no, fields[i].data() - line_start + 1, ShownText(fields[i]),
                                     fields[it->second].data() - line_start + 1));
        }
      }
      bool ok = fields.size() == kColumns.size();
      for (std::size_t i = 0; ok && i < kColumns.size(); ++i) ok = fields[i] == kColumns[i];
      if (!ok) {
        throw CsvError(fmt::format("{}: expected the header 'time_s,left,right,label,trial', found '{}'", where(-1),
                                   ShownText(line)));
      }
      header_seen = true;
      continue;
    }
    if (fields.size() != kColumns.size()) {
      throw CsvError(fmt::format("{}: expected {} columns (time_s,left,right,label,trial), found {}", where(-1),
                                 kColumns.size(), fields.size()));
    }
    double t = 0.0;
    if (!ParseDouble(fields[0], t) || !std::isfinite(t)) {
      throw CsvError(fmt::format("{}: expected a finite time in seconds, found '{}'", where(0), ShownText(fields[0])));
    }
    std::uint16_t adc[2] = {0, 0};
    for (int c = 0; c < 2; ++c) {
      long long v = 0;
      if (!ParseInt(fields[1 + c], v) || v < 0 || static_cast<double>(v) > options.adc_max) {
        throw CsvError(fmt::format("{}: expected an integer ADC count 0..{}, found '{}'",
                                   where(static_cast<int>(1 + c)), options.adc_max, ShownText(fields[1 + c])));
      }
      adc[c] = static_cast<std::uint16_t>(v);
    }
    if (!ValidLabel(fields[3])) {
      throw CsvError(fmt::format("{}: expected a surface name of letters, digits, '_' or '-', found '{}'", where(3),
                                 ShownText(fields[3])));
    }
    long long trial = 0;
    if (!ParseInt(fields[4], trial) || trial < 0 || trial > 1000000000) {
      throw CsvError(fmt::format("{}: expected a trial id >= 0, found '{}'", where(4), ShownText(fields[4])));
    }
    const std::string label(fields[3]);
    if (rec.trials.empty() || rec.trials.back().trial != trial || rec.trials.back().label != label) {
      for (const auto& tr : rec.trials) {
        if (tr.trial == trial && tr.label == label) {
          throw CsvError(
              fmt::format("{}: trial {} on '{}' started at line {} and resumes here; a trial's rows must be contiguous",
                          where(4), trial, label, tr.first_line));
        }
      }
      rec.trials.push_back({label, static_cast<int>(trial), {}, line_no});
      bool known = false;
      for (const auto& c : rec.classes) known = known || c == label;
      if (!known) rec.classes.push_back(label);
    } else {
      const double dt = t - rec.trials.back().rows.back().time_s;
      if (!(dt > 0.0)) {
        throw CsvError(fmt::format("{}: time must increase within a trial, found {} after {}", where(0), t,
                                   rec.trials.back().rows.back().time_s));
      }
      if (std::fabs(dt - step) > options.time_step_tolerance * step) {
        throw CsvError(
            fmt::format("{}: gap in the recording: time step {:.4f} s, expected {:.4f} s ({} Hz); split the trial "
                        "at the gap or resample",
                        where(0), dt, step, options.sample_rate_hz));
      }
    }
    rec.trials.back().rows.push_back({t, adc[0], adc[1]});
  }
  if (!header_seen)
    throw CsvError(fmt::format("{}: empty file, expected the header 'time_s,left,right,label,trial'", name));
  if (rec.trials.empty()) throw CsvError(fmt::format("{}: no data rows after the header", name));
  return rec;
}

void WriteFootForceCsv(const std::filesystem::path& path, const FootForceRecording& recording, double sample_rate_hz) {
  // Atomic (output_file.hpp): a failed write leaves the old file, never a part of the new one.
  AtomicOutputFile file(path);
  std::ostream& out = file.stream();
  out << "time_s,left,right,label,trial\n";
  const int decimals = sample_rate_hz <= 1000.0 ? 3 : 6;
  std::string buf;
  for (const auto& tr : recording.trials) {
    const std::string label = CsvField(tr.label);
    for (const auto& r : tr.rows) {
      buf.clear();
      fmt::format_to(std::back_inserter(buf), "{:.{}f},{},{},{},{}\n", r.time_s, decimals, r.left, r.right, label,
                     tr.trial);
      out << buf;
    }
  }
  file.Commit();
}

std::vector<std::filesystem::path> WriteFootForceDataset(const std::filesystem::path& dir,
                                                         const FootForceRecording& recording, double sample_rate_hz) {
  // Every walk's file is named, and every name checked, before anything is written.
  std::vector<std::filesystem::path> files;
  std::set<std::filesystem::path> seen;
  for (std::size_t t = 0; t < recording.trials.size(); ++t) {
    const auto& tr = recording.trials[t];
    const std::string where =
        fmt::format("{}: walk {} (surface '{}', trial {})", dir.string(), t + 1, ShownText(tr.label), tr.trial);
    if (NameProblem(tr.label) || tr.label == ".") throw CsvError(where + ": the surface name cannot be a folder name");
    if (tr.trial < 0) throw CsvError(where + ": a negative trial number");
    files.push_back(dir / tr.label / fmt::format("walk_{:02}.csv", tr.trial));
    if (!seen.insert(files.back()).second) throw CsvError(where + ": a second walk of this surface with this trial");
  }
  const int decimals = sample_rate_hz <= 1000.0 ? 3 : 6;
  for (std::size_t t = 0; t < files.size(); ++t) {
    std::error_code ec;
    std::filesystem::create_directories(files[t].parent_path(), ec);
    if (ec) {
      throw OutputFileError(
          fmt::format("{}: cannot create the folder: {}", files[t].parent_path().string(), ec.message()));
    }
    AtomicOutputFile file(files[t]);
    std::string buf = "time_s,left,right\n";
    for (const auto& r : recording.trials[t].rows)
      fmt::format_to(std::back_inserter(buf), "{:.{}f},{},{}\n", r.time_s, decimals, r.left, r.right);
    file.Write(buf);
    file.Commit();
  }
  return files;
}

FootForceStreamLine ParseFootForceStreamLine(std::string_view line, double adc_max) {
  using Status = FootForceStreamLine::Status;
  FootForceStreamLine r;
  // Up to 3 fields, each with its 1-based start column (spaces and tabs around a field ignored).
  std::array<std::string_view, 3> field{};
  std::array<std::size_t, 3> column{};
  std::size_t fields = 0, start = 0;
  while (true) {
    const auto comma = line.find(',', start);
    const auto end = comma == std::string_view::npos ? line.size() : comma;
    if (fields == 3) {
      r.status = Status::kMalformed;
      r.column = start + 1;
      r.error =
          fmt::format("expected 'left,right' or 'seq,left,right', found more than 3 fields in '{}'", ShownText(line));
      return r;
    }
    std::size_t b = start, e = end;
    while (b < e && (line[b] == ' ' || line[b] == '\t')) ++b;
    while (e > b && (line[e - 1] == ' ' || line[e - 1] == '\t' || line[e - 1] == '\r')) --e;
    field[fields] = line.substr(b, e - b);
    column[fields] = b + 1;
    ++fields;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (fields < 2) {
    r.status = Status::kMalformed;
    r.column = 1;
    r.error = fmt::format("expected 'left,right' or 'seq,left,right' (integers), found {} field(s) in '{}'", fields,
                          ShownText(line));
    return r;
  }
  r.has_sequence = fields == 3;
  static constexpr std::array<std::string_view, 3> kNames2 = {"left", "right", ""};
  static constexpr std::array<std::string_view, 3> kNames3 = {"seq", "left", "right"};
  const auto& names = r.has_sequence ? kNames3 : kNames2;
  std::array<long long, 3> v{};
  for (std::size_t i = 0; i < fields; ++i) {
    if (!ParseInt(field[i], v[i])) {
      r.status = Status::kMalformed;
      r.column = column[i];
      r.error = fmt::format("{} value '{}' is not an integer", names[i], ShownText(field[i]));
      return r;
    }
    const bool is_seq = r.has_sequence && i == 0;
    const double max = is_seq ? 4294967295.0 : adc_max;
    if (v[i] < 0 || static_cast<double>(v[i]) > max) {
      r.status = Status::kOutOfRange;
      r.column = column[i];
      r.error = is_seq ? fmt::format("seq value '{}' is not a sequence number 0..4294967295", ShownText(field[i]))
                       : fmt::format("{} value '{}' is not an ADC count 0..{}", names[i], ShownText(field[i]), adc_max);
      return r;
    }
  }
  const std::size_t o = r.has_sequence ? 1 : 0;
  if (r.has_sequence) r.sequence = static_cast<std::uint32_t>(v[0]);
  r.left = static_cast<std::uint16_t>(v[o]);
  r.right = static_cast<std::uint16_t>(v[o + 1]);
  return r;
}

}  // namespace underfoot::io
