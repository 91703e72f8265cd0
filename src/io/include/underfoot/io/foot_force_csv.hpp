#pragma once
/// The foot-force recording CSV (docs/formats.md):
///   time_s,left,right,label,trial
///   0.000,3,512,hard_smooth_wood,0
/// time_s: seconds (finite, strictly increasing within a trial, steps of 1/sample_rate with no gaps);
/// left, right: integer ADC counts 0..1023; label: surface name ([A-Za-z0-9_-]+); trial: integer walk
/// id >= 0 (a walk's rows are contiguous). Lines starting with '#' and blank lines are skipped.
/// Every problem is reported as "file:line: column 'name': what was expected, what was found"; a
/// header naming a column twice as "file:line:column: column 'name' appears twice in the header".
/// The file reader keeps the bounds of a recording CSV (io/input_file.hpp, docs/formats.md "Bounds").
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace underfoot::io {

class CsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct FootForceRow {
  double time_s;
  std::uint16_t left;
  std::uint16_t right;
};

/// One walk: contiguous rows of one trial on one surface.
struct FootForceTrial {
  std::string label;
  int trial = 0;
  std::vector<FootForceRow> rows;
  /// 1-based line in the file of the trial's first row (for messages).
  std::size_t first_line = 0;
};

struct FootForceRecording {
  std::vector<FootForceTrial> trials;
  /// Class names in order of first appearance.
  std::vector<std::string> classes;
};

struct FootForceCsvOptions {
  double sample_rate_hz = 20.0;
  /// A time step may differ from 1/sample_rate_hz by this fraction before it counts as a gap.
  double time_step_tolerance = 0.25;
  double adc_max = 1023.0;
};

FootForceRecording ReadFootForceCsv(const std::filesystem::path& path, const FootForceCsvOptions& options = {});
/// Parses CSV text; `name` is the file name used in messages.
FootForceRecording ParseFootForceCsv(std::string_view text, const std::string& name,
                                     const FootForceCsvOptions& options = {});
/// Writes atomically (io/output_file.hpp: the old file stays until the new one is complete), the
/// labels as CSV fields (io::CsvField). Throws io::OutputFileError naming the file on failure.
void WriteFootForceCsv(const std::filesystem::path& path, const FootForceRecording& recording,
                       double sample_rate_hz = 20.0);

/// The recording in a recipe's dataset layout (docs/recipes.md, `label = "folder"`): one folder
/// per surface, one file per walk, `dir/<label>/walk_<trial>.csv` (trial as two digits at least)
/// with the columns time_s,left,right. Creates the folders; each file is written atomically.
/// Throws CsvError naming the walk for a label that cannot be a folder name (io::CheckName's rule,
/// or ".") or for two walks of one surface with the same trial, before anything is written;
/// OutputFileError when a write fails.
/// Returns the files, in the recording's order.
std::vector<std::filesystem::path> WriteFootForceDataset(const std::filesystem::path& dir,
                                                         const FootForceRecording& recording,
                                                         double sample_rate_hz = 20.0);

/// One line of the foot-force stream's text protocol (docs/stream.md): "left,right" or
/// "seq,left,right" (seq: the sample's sequence number, 0..2^32-1, wrapping), integers, optional
/// spaces and '\r'.
struct FootForceStreamLine {
  enum class Status : std::uint8_t {
    kOk,
    kMalformed,   ///< not 2 or 3 comma-separated integers (text, NaN, Inf, garbage bytes, empty)
    kOutOfRange,  ///< integers, but a count outside 0..adc_max or a sequence number beyond uint32
  };
  Status status = Status::kOk;
  bool has_sequence = false;
  std::uint32_t sequence = 0;
  std::uint16_t left = 0;
  std::uint16_t right = 0;
  /// For a problem: its 1-based byte column in the line, and what was wrong (without the place).
  std::size_t column = 0;
  std::string error;
};

/// Parses one stream line; allocates only to describe a problem.
FootForceStreamLine ParseFootForceStreamLine(std::string_view line, double adc_max);

}  // namespace underfoot::io
