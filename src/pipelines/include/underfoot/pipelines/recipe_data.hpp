#pragma once
/// The data side of a recipe (docs/recipes.md): finding the runs of a dataset, reading each run's
/// stream files by header name, measuring their rates, resampling every channel onto the common
/// clock, marking gaps, and computing the derived channels.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/pipelines/recipe.hpp"

namespace underfoot::pipelines {

/// Thrown for every data problem; what() names the file (and line and column where there is one).
class DataError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct RunInfo {
  std::string name;    ///< "CLASS/id"
  std::string folder;  ///< the class folder
  std::string id;
  std::int32_t label = -1;  ///< class index; -1 for a run with per-sample labels
  /// One entry per recipe stream: its file, or nullopt when the run lacks that stream.
  std::vector<std::optional<std::filesystem::path>> files;
  [[nodiscard]] std::uint32_t StreamsPresent() const;
};

/// One stream file as read, by header name: its rows in file order, times in seconds.
struct StreamTable {
  std::vector<double> time;
  std::vector<std::vector<double>> columns;  ///< one per channel of the stream, in its order
  std::vector<std::string> labels;           ///< per row, the label column's text (when it has one)
  std::vector<std::size_t> lines;            ///< the file line of each row
  /// Rows dropped for a missing value (streams.*.missing = "skip_row"), and the first one's line.
  std::size_t skipped_rows = 0, first_skipped_line = 0;
};

/// The fields of one line, split at `delimiter` (StreamSpec::delimiter; ' ' = runs of blanks, none
/// at either end). The one splitter of the batch reader and the live line parser.
void SplitFields(std::string_view line, char delimiter, std::vector<std::string_view>& out);
/// A cell that stands for a missing value: empty, or nan, na, n/a, null, none in any case.
bool IsMissingCell(std::string_view cell);
/// `text` without a leading UTF-8 byte-order mark.
std::string_view WithoutByteOrderMark(std::string_view text);

/// The source block: reads one stream file of a recipe (spec's time column, unit, delimiter,
/// columns and channels; `label_column`, when given and present, read as text and `has_label`
/// set). A leading byte-order mark, empty lines and '#' comment lines are skipped. Throws DataError
/// naming file:line(:column) for a file without a header (unless spec.columns names the columns),
/// a header of numbers, a header of one column that holds another separator, a name twice in the
/// header, a missing column, a field that is not a finite number (unless missing = "skip_row" and
/// it is a missing cell: the row is dropped and counted), a time that does not increase, a wrong
/// field count (with the trailing-delimiter hint), or fewer than 2 samples.
StreamTable ReadStreamTable(const std::filesystem::path& path, const StreamSpec& spec, const std::string* label_column,
                            bool& has_label);

/// Every run of the recipe's class folders under `data_dir`, sorted by class then id. Throws
/// DataError when `data_dir` or a class folder is missing or a class has no run.
std::vector<RunInfo> DiscoverRuns(const Recipe& recipe, const std::filesystem::path& data_dir);

/// One named run in any folder (the mixed run of protocol (c)).
RunInfo FindRun(const Recipe& recipe, const std::filesystem::path& data_dir, const std::string& folder,
                const std::string& id);

/// The runs of the recipe's streams inside one folder of any name (a recording to predict on): every
/// file matching the first required stream's pattern (with "{class}", each class's), or, with a
/// folder-per-run pattern, `folder` itself when it holds the run's files. A run's label is its class
/// when the folder (label = "folder") or the file name (label = "file_name") names one, else -1.
/// Sorted by id; empty when there is none.
std::vector<RunInfo> FindRunsIn(const Recipe& recipe, const std::filesystem::path& folder);

struct StreamStats {
  double measured_rate_hz = 0.0;
  std::size_t samples = 0;
  std::size_t gaps = 0;          ///< sample intervals longer than 3 nominal periods
  std::size_t skipped_rows = 0;  ///< rows dropped for a missing value (streams.*.missing = "skip_row")
};

/// A run on the common clock.
struct RunSignals {
  RunInfo info;
  std::uint32_t streams_present = 0;
  double t0 = 0.0;  ///< time of clock sample 0, in the run's own time
  double rate_hz = 0.0;
  std::size_t length = 0;  ///< clock samples
  /// One array per recipe channel (Recipe::channel_names); empty when its streams are missing.
  std::vector<std::vector<double>> channels;
  /// Per clock sample: 1 when every present stream has data there (no gap) and every derived value is finite.
  std::vector<std::uint8_t> valid;
  /// Per clock sample: the same over the required streams only (and the derived channels that need
  /// only those): where the required-stream view may use the sample.
  std::vector<std::uint8_t> valid_required;
  /// Per clock sample class index from a label column, -1 where unlabelled (only when asked for).
  std::vector<std::int32_t> labels;
  std::vector<StreamStats> streams;  ///< per recipe stream (zeros when missing)
  [[nodiscard]] double Time(std::size_t k) const { return t0 + static_cast<double>(k) / rate_hz; }
};

/// How LoadRun lays a run onto the clock.
struct LoadOptions {
  /// Read from the first stream that has it and held onto the clock as class indices (an empty
  /// cell = -1; a name not in the recipe's classes is an error naming the file and line).
  const std::string* label_column = nullptr;
  /// With label_column: a run whose files lack it is not an error (its labels stay -1).
  bool label_optional = false;
  /// The prediction clock (docs/recipes.md, "The clock"): it starts at the latest first sample of
  /// the required streams and ends at their earliest last sample; an optional stream is valid only
  /// where it has samples (elsewhere `valid` is 0, `valid_required` is not affected). Without it
  /// (the evaluation), the clock is the overlap of every present stream.
  bool required_clock = false;
  /// Per recipe stream, when not empty: the rate (Hz) for the gap rule and the window check, in
  /// place of the stream's measured or stated rate (a trained model's rates, so that batch and
  /// live prediction mark the same gaps). A measured rate more than 5 % away is still an error.
  std::vector<double> rate_hz;
};

/// Reads one run.
RunSignals LoadRun(const Recipe& recipe, const RunInfo& run, const LoadOptions& options);
/// The evaluation's reading: LoadRun with only `label_column` set.
RunSignals LoadRun(const Recipe& recipe, const RunInfo& run, const std::string* label_column = nullptr);

/// The rate a stream's samples are checked against (gap rule, window check): the stated rate, else
/// the measured one. Throws DataError naming the file (and the unit the time column was read in)
/// when a window holds fewer than 2 samples at that rate.
double CheckedStreamRate(const Recipe& recipe, std::size_t stream, const std::filesystem::path& file, double rate_hz);

}  // namespace underfoot::pipelines
