#pragma once
// Private to io/: splitting a comma-separated line and the duplicate-column check, shared by the
// line readers whose lines are one comma-separated record (impact-pad and wheel-energy frames).
#include <fmt/format.h>

#include <array>
#include <cstddef>
#include <cstring>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>

#include "underfoot/io/shown_text.hpp"

namespace underfoot::io::detail {

struct RepeatedColumn {
  std::size_t column = 0;  ///< 1-based column of the second occurrence
  std::string message;     ///< "column 'x' appears twice in the header (first at column N)"
};

/// Calls `field(text, column)` for each field of line[start, end), split at commas, with spaces and
/// tabs around it trimmed (`column` is its 1-based first byte), until `field` returns false.
template <class F>
inline void ForEachField(std::string_view line, std::size_t start, std::size_t end, F&& field) {
  const auto space = [](char c) { return c == ' ' || c == '\t'; };
  for (std::size_t a = start;;) {
    const void* hit = std::memchr(line.data() + a, ',', end - a);
    const std::size_t stop =
        hit == nullptr ? end : static_cast<std::size_t>(static_cast<const char*>(hit) - line.data());
    std::size_t b = stop;
    while (a < b && space(line[a])) ++a;
    while (b > a && space(line[b - 1])) --b;
    if (!field(line.substr(a, b - a), a + 1) || hit == nullptr) return;
    a = stop + 1;
  }
}

/// The first N fields of line[start, end) (ForEachField) and their columns; returns how many
/// fields the line has, which may be more than N.
template <std::size_t N>
inline std::size_t SplitFields(std::string_view line, std::size_t start, std::size_t end,
                               std::array<std::string_view, N>& fields, std::array<std::size_t, N>& columns) {
  std::size_t count = 0;
  ForEachField(line, start, end, [&](std::string_view text, std::size_t column) {
    if (count < N) {
      fields[count] = text;
      columns[count] = column;
    }
    ++count;
    return true;
  });
  return count;
}

/// The first header name that appears twice in `line` (fields from byte `start` to `end`, as
/// ForEachField splits them, empty names skipped), or nullopt.
inline std::optional<RepeatedColumn> FindRepeatedColumn(std::string_view line, std::size_t start, std::size_t end) {
  std::unordered_map<std::string_view, std::size_t> first;  // name -> its 1-based column
  std::optional<RepeatedColumn> repeated;
  ForEachField(line, start, end, [&](std::string_view name, std::size_t column) {
    const auto [it, added] = first.emplace(name, column);
    if (!added && !name.empty()) {
      repeated = RepeatedColumn{column, fmt::format("column '{}' appears twice in the header (first at column {})",
                                                    ShownText(name), it->second)};
      return false;
    }
    return true;
  });
  return repeated;
}

}  // namespace underfoot::io::detail
