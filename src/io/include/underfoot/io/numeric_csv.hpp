#pragma once
/// A plain numeric CSV table with a header line (e.g. the HapMat recordings:
/// time,accel_x,...): every data line holds one finite number per header column. Used where a
/// recording is one file with named numeric columns; the recipe reader (pipelines/recipe_data.hpp)
/// handles folders of runs with resampling.
///
/// Accepted: a UTF-8 byte-order mark before the header, CRLF or LF line ends, spaces or tabs
/// around fields, blank lines anywhere (skipped: the HapMat files end with one). Refused with a
/// std::runtime_error "file:line:column: what, expected ...": an unreadable file, an empty or
/// duplicate header name, a line with too few or too many fields, a field that is not a number, a
/// NaN or infinite value, a line longer than 64 KiB, a missing required column. The file reader
/// keeps the bounds of a recording CSV (io/input_file.hpp, docs/formats.md "Bounds").
#include <cstddef>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::io {

struct NumericTable {
  std::filesystem::path path;
  std::vector<std::string> columns;
  std::size_t rows = 0;
  std::vector<double> values;     ///< row-major, rows x columns.size()
  std::vector<std::size_t> line;  ///< the file line (1-based) of each row, for messages

  /// Index of a column; throws std::runtime_error naming the file and the columns it has.
  [[nodiscard]] std::size_t Column(std::string_view name) const;
  [[nodiscard]] double At(std::size_t row, std::size_t column) const { return values[row * columns.size() + column]; }
};

/// Reads the table; every name in `required` must be a column.
NumericTable ReadNumericCsv(const std::filesystem::path& path, std::span<const std::string_view> required = {});
/// The same on text in memory; `path` is only used in messages and stored in the table.
NumericTable ParseNumericCsv(std::string_view content, const std::filesystem::path& path,
                             std::span<const std::string_view> required = {});

}  // namespace underfoot::io
