// Plain numeric CSV tables (src/io/include/underfoot/io/numeric_csv.hpp).
#include "underfoot/io/numeric_csv.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <system_error>
#include <unordered_map>

#include "underfoot/io/input_file.hpp"
#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {
namespace {

constexpr std::size_t kMaxLine = kRecordingCsvLimits.max_line_bytes;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

[[noreturn]] void Fail(const std::filesystem::path& path, std::size_t line, std::size_t column,
                       const std::string& what) {
  throw std::runtime_error(fmt::format("{}:{}:{}: {}", path.string(), line, column, what));
}

}  // namespace

std::size_t NumericTable::Column(std::string_view name) const {
  for (std::size_t c = 0; c < columns.size(); ++c) {
    if (columns[c] == name) return c;
  }
  throw std::runtime_error(
      fmt::format("{}: no column '{}' (the header has: {})", path.string(), name, fmt::join(columns, ", ")));
}

NumericTable ReadNumericCsv(const std::filesystem::path& path, std::span<const std::string_view> required) {
  return ParseNumericCsv(ReadInputFile(path, kRecordingCsvLimits), path, required);
}

NumericTable ParseNumericCsv(std::string_view content, const std::filesystem::path& path,
                             std::span<const std::string_view> required) {
  NumericTable t;
  t.path = path;
  std::size_t line_no = 0;
  bool have_header = false;
  std::unordered_map<std::string_view, std::size_t> header_column;  // name -> its 1-based column
  std::size_t pos = 0;
  while (pos < content.size()) {
    // The lines std::getline would give: split at '\n', no empty line after a final '\n'.
    const std::size_t nl = content.find('\n', pos);
    const std::string_view raw = content.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? content.size() : nl + 1;
    ++line_no;
    if (raw.size() > kMaxLine)
      Fail(path, line_no, 1, fmt::format("line of {} bytes, expected at most {}", raw.size(), kMaxLine));
    std::string_view line(raw);
    if (line_no == 1 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
    if (Trim(line).empty()) continue;
    std::size_t start = 0, field = 0;
    const std::size_t width = t.columns.size();
    if (have_header) t.line.push_back(line_no);
    for (;;) {
      const std::size_t comma = line.find(',', start);
      const std::size_t end = comma == std::string_view::npos ? line.size() : comma;
      const std::string_view text = Trim(line.substr(start, end - start));
      if (!have_header) {
        if (text.empty())
          Fail(path, line_no, start + 1, fmt::format("header field {} is empty, expected a column name", field + 1));
        const std::size_t name_column = static_cast<std::size_t>(text.data() - line.data()) + 1;  // of the name itself
        const auto [it, added] = header_column.emplace(text, name_column);
        if (!added) {
          Fail(
              path, line_no, name_column,
              fmt::format("column '{}' appears twice in the header (first at column {})", ShownText(text), it->second));
        }
        t.columns.emplace_back(text);
      } else {
        if (field >= width) {
          Fail(path, line_no, start + 1, fmt::format("more than {} fields, expected one per header column", width));
        }
        double v = 0.0;
        std::string_view num = text;
        if (num.size() > 1 && num.front() == '+') num.remove_prefix(1);
        const auto [ptr, ec] = std::from_chars(num.data(), num.data() + num.size(), v);
        if (num.empty() || ptr != num.data() + num.size() ||
            (ec != std::errc() && ec != std::errc::result_out_of_range)) {
          Fail(path, line_no, start + 1,
               fmt::format("'{}' in column '{}' is not a number", ShownText(text), t.columns[field]));
        }
        if (ec == std::errc::result_out_of_range || !std::isfinite(v)) {
          Fail(path, line_no, start + 1,
               fmt::format("'{}' in column '{}' is not finite, expected a finite number", ShownText(text),
                           t.columns[field]));
        }
        t.values.push_back(v);
      }
      ++field;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    if (!have_header) {
      // A first line of numbers is data, not a header: read as one, its row would be lost and its
      // numbers would name the columns.
      const bool numbers = std::all_of(t.columns.begin(), t.columns.end(), [](const std::string& c) {
        double v = 0.0;
        const auto [ptr, ec] = std::from_chars(c.data(), c.data() + c.size(), v);
        return !c.empty() && ptr == c.data() + c.size() && ec == std::errc();
      });
      if (numbers) {
        Fail(path, line_no, 1,
             "the first line holds numbers, not column names: a CSV without a header row is refused (it would lose "
             "its first row); add a header line naming the columns");
      }
      have_header = true;
    } else {
      if (field < width) {
        Fail(path, line_no, line.size() + 1,
             fmt::format("{} fields, expected {} ({})", field, width, fmt::join(t.columns, ",")));
      }
      ++t.rows;
    }
  }
  if (!have_header) throw std::runtime_error(fmt::format("{}: empty file, expected a header line", path.string()));
  for (const auto name : required) (void)t.Column(name);
  return t;
}

}  // namespace underfoot::io
