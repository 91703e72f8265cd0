#pragma once
// Private to io/: the duplicate-column check shared by the line readers whose header is one
// comma-separated line (impact-pad and wheel-energy frames).
#include <fmt/format.h>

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

/// The first header name that appears twice in `line` (fields from byte `start` to `end`, split at
/// commas, spaces and tabs around a name ignored, empty names skipped), or nullopt.
inline std::optional<RepeatedColumn> FindRepeatedColumn(std::string_view line, std::size_t start, std::size_t end) {
  const auto space = [](char c) { return c == ' ' || c == '\t'; };
  std::unordered_map<std::string_view, std::size_t> first;  // name -> its 1-based column
  for (std::size_t a = start;;) {
    const void* hit = std::memchr(line.data() + a, ',', end - a);
    const std::size_t stop =
        hit == nullptr ? end : static_cast<std::size_t>(static_cast<const char*>(hit) - line.data());
    std::size_t b = stop;
    while (a < b && space(line[a])) ++a;
    while (b > a && space(line[b - 1])) --b;
    const std::string_view name = line.substr(a, b - a);
    const auto [it, added] = first.emplace(name, a + 1);
    if (!added && !name.empty()) {
      return RepeatedColumn{a + 1, fmt::format("column '{}' appears twice in the header (first at column {})",
                                               ShownText(name), it->second)};
    }
    if (hit == nullptr) return std::nullopt;
    a = stop + 1;
  }
}

}  // namespace underfoot::io::detail
