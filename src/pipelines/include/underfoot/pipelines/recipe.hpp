#pragma once
/// A recipe (docs/recipes.md): the TOML description of a dataset and of the whole pipeline run on
/// it. Parsing checks every key; errors name the file, the line and the key path.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "underfoot/core/segmenter.hpp"
#include "underfoot/features/foot_force_descriptors.hpp"
#include "underfoot/features/window_descriptors.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/models/train/unknown_detector.hpp"
#include "underfoot/pipelines/expression.hpp"

namespace underfoot::pipelines {

/// Thrown for every recipe problem; what() is "file:line: key: problem".
class RecipeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr int kRecipeVersion = 1;

/// Bounds on what a recipe may ask for (docs/recipes.md, "Bounds"), checked before anything is
/// allocated; going past one is an error naming the file, the line, the key and the bound.
inline constexpr std::size_t kMaxRecipeClasses = 64;
inline constexpr std::size_t kMaxRecipeStreams = 16;  ///< stream sets are 32-bit masks
/// Every channel: the streams' channels plus the derived channels.
inline constexpr std::size_t kMaxRecipeChannels = 256;
/// Window length L in clock samples (also the largest FFT, nfft <= kMaxRecipeNfft).
inline constexpr std::size_t kMaxWindowSamples = std::size_t{1} << 20;
inline constexpr std::size_t kMaxRecipeNfft = std::size_t{1} << 20;
/// L x channels: the streaming windower keeps two windows of every channel.
inline constexpr std::size_t kMaxWindowValues = std::size_t{1} << 26;
inline constexpr std::size_t kMaxFeatureBlocks = 256;
inline constexpr std::size_t kMaxRecipeFeatures = 10000;
/// Hop and partition length in clock samples.
inline constexpr std::size_t kMaxHopSamples = std::size_t{1} << 30;
inline constexpr std::size_t kMaxMlpLayers = 16;
/// Clock samples of one run: at most max(kClockSamplesFloor, kClockSamplesPerInputSample x the
/// rows of the run's stream files), and channels x clock samples at most kMaxRunValues.
inline constexpr std::size_t kClockSamplesFloor = 1000000;
inline constexpr std::size_t kClockSamplesPerInputSample = 64;
inline constexpr std::size_t kMaxRunValues = std::size_t{1} << 28;
/// Windows x features of one evaluation (every run's window rows together).
inline constexpr std::size_t kMaxWindowFeatureValues = std::size_t{1} << 28;

struct StreamSpec {
  std::string name;
  /// Contains "{run}" (and "{class}" with label = "file_name"); either a file name, or
  /// "<folder>/<file>" with "{run}" in exactly one of the two (the folder-per-run layout,
  /// `{run}/wheels.csv`).
  std::string file_pattern;
  std::string time_column;
  /// The unit of the time column: "s" (default), "ms", "us" or "ns"; times are read as value x
  /// time_scale seconds.
  std::string time_unit = "s";
  double time_scale = 1.0;
  /// Rows (and the header) may end in one extra delimiter, as some loggers write them: an empty
  /// last field is then not a column.
  bool trailing_delimiter = false;
  /// The field separator: ',' (default), ';', '\t', '|', or ' ' for runs of spaces and tabs
  /// (delimiter = "whitespace": leading and trailing blanks ignored).
  char delimiter = ',';
  /// The names of the file's columns, in order, when it has no header row (empty: its first line
  /// that is not a '#' comment is the header).
  std::vector<std::string> columns;
  /// missing = "skip_row": a row whose used cell is missing (empty, nan, na, n/a, null, none, or a
  /// non-finite number) is dropped and counted, and the gap rule sees the hole; "refuse" (false,
  /// the default) refuses the file naming the cell.
  bool skip_missing_rows = false;
  std::vector<std::string> channels;
  /// A bag stream (docs/ros.md; key `bag` in place of `file`, whose pattern file_pattern holds):
  /// the topic, per channel the message field, and whether times are header stamps (else the
  /// bag's receive times). An empty topic = a CSV stream.
  std::string topic;
  std::vector<std::string> fields;
  bool stamp_from_header = true;
  [[nodiscard]] bool IsBag() const { return !topic.empty(); }
  std::optional<double> rate_hz;  ///< nullopt = measure from the time column
  bool required = true;
  int line = 0;       ///< of the [streams.<name>] table
  int rate_line = 0;  ///< of its rate_hz key (the table's line when absent)
};

enum class ClockMethod { kLinear, kHold };

struct DerivedSpec {
  std::string name;
  std::string text;
  Expression expression;  ///< over the recipe's channel indices (Recipe::channel_names)
  int line = 0;
};

struct FeatureBlock {
  enum class Kind { kStats, kBands, kCorrelations, kCurves };
  Kind kind = Kind::kStats;
  std::vector<std::size_t> channels;  ///< channel indices (stats, bands)
  std::vector<features::WindowStat> stats;
  std::vector<std::pair<double, double>> bands_hz;
  std::size_t nfft = 0;
  bool log = false;
  bool hann = false;
  std::vector<std::pair<std::size_t, std::size_t>> pairs;  ///< correlations
  /// Curves: each channel's descriptor curves over a `curve_window`-sample sliding window, sampled
  /// at `curve_points` points (features::DescriptorCurve).
  std::vector<features::Descriptor> curves;
  std::size_t curve_window = 0, curve_points = 0;
  int line = 0;
};

struct SmoothingSpec {
  enum class Type { kNone, kEma, kHmm };
  Type type = Type::kNone;
  double alpha = 0.1;
  double switch_probability = 0.01;
};

/// [segments] (docs/recipes.md): where a run is cut into the segments a model classifies. Fixed
/// windows by default ([windows]); or a key channel's steady strides, or its contacts with margins.
struct SegmentSpec {
  core::SegmenterConfig config;  ///< in clock samples (windows: [windows] length_s and hop_s)
  std::size_t key = 0;           ///< strides, contacts: the key channel (Recipe::channel_names)
  int line = 0;                  ///< of the [segments] table (0 when absent)
  [[nodiscard]] bool windows() const { return config.type == core::SegmentType::kWindows; }
};

/// [unknown] (docs/open_set.md): the calibrated "never seen this ground" of every model trained
/// from the recipe. `given` is whether the recipe has the table (its keys then enter the model
/// file's description of the recipe).
struct UnknownSpec {
  bool given = false;
  bool enabled = true;
  models::train::UnknownParams params;
  int line = 0;
};

enum class MissingStreams { kFallback, kSkip };

struct MixedSpec {
  bool enabled = false;
  std::string folder, run, label_column;
};

struct EvaluationSpec {
  std::size_t folds = 5;
  double partition_s = 5.0;
  std::size_t repetitions = 1;
  std::uint64_t seed = 1;
  MissingStreams missing = MissingStreams::kFallback;
  /// Protocols to run: 'a' (partitions, stratified) and/or 'b' (grouped by run), in this order.
  bool protocol_a = true, protocol_b = true;
  /// Free text naming published results on the same data, shown next to ours.
  std::string reference;
  MixedSpec mixed;
};

enum class LabelSource { kFolder, kFileName, kColumn };

struct Recipe {
  std::filesystem::path source;
  std::string name;
  /// kFolder: one folder per class; kFileName: files in the data folder, "{class}" in each pattern;
  /// kColumn: files in the data folder, a per-sample label column (label_column) in one stream.
  LabelSource label = LabelSource::kFolder;
  std::string label_column;  ///< kColumn only
  std::vector<std::string> classes;
  std::vector<StreamSpec> streams;
  /// Every channel: the streams' channels in stream order, then the derived channels.
  std::vector<std::string> channel_names;
  /// For each channel, the bit set of the streams it needs (bit s = streams[s]).
  std::vector<std::uint32_t> channel_streams;
  std::size_t num_stream_channels = 0;
  double clock_rate_hz = 100.0;
  int clock_rate_line = 0;  ///< of clock.rate_hz (for messages about the clock's size)
  ClockMethod clock_method = ClockMethod::kLinear;
  std::vector<DerivedSpec> derived;
  /// Fixed windows: their length and hop. Other segments: window_s and window_samples are the
  /// longest segment (what every buffer and FFT length is sized by), the hop is 0.
  double window_s = 1.0, hop_s = 0.5;
  std::size_t window_samples = 0, hop_samples = 0, partition_samples = 0;
  SegmentSpec segments;
  std::vector<FeatureBlock> features;
  models::train::ModelSpec model;
  SmoothingSpec smoothing;
  UnknownSpec unknown;
  EvaluationSpec evaluation;

  [[nodiscard]] std::optional<std::size_t> FindChannel(std::string_view channel) const;
  /// The streams every required stream together needs (bit set).
  [[nodiscard]] std::uint32_t RequiredStreams() const;
  [[nodiscard]] std::uint32_t AllStreams() const { return (1U << streams.size()) - 1U; }
};

/// "windows", "strides" or "contacts": the recipe's segments.type.
std::string SegmentsName(const Recipe& recipe);

/// Reads and validates a recipe file.
Recipe LoadRecipe(const std::filesystem::path& path);
/// The same on text; `name` is used in messages.
Recipe ParseRecipe(const std::string& text, const std::string& name);

/// A model spec from the text of a recipe's [model] table without its header (`type = "knn"\nk = 5`):
/// the same keys, defaults, ranges and messages as in a recipe (`name:2: model.k: 0 is out of range
/// [1, 1000]`). The Python estimators build their models through it.
models::train::ModelSpec ParseModelTable(const std::string& text, const std::string& name);

/// A sealed copy of recipe text (docs/recipes.md, "Sealing"): the first line becomes
///   # underfoot-checksum: crc32=<8 lowercase hex> bytes=<n>
/// covering the n bytes after it (CRC-32 as zlib's), replacing an earlier seal line, and the body
/// gets `sealed = true` if it has no `sealed` key, so that a sealed recipe whose seal line is later
/// damaged or removed is refused rather than read as unsealed. ParseRecipe verifies the seal and
/// refuses a sealed recipe that was truncated, damaged or edited since, naming the file.
std::string SealRecipe(const std::string& text);

/// Verifies the seal line of recipe text (either kind of recipe), if the text starts with one;
/// returns whether it does. Throws RecipeError naming `name` on a damaged seal or a body that does
/// not match it.
bool CheckRecipeSeal(const std::string& text, const std::string& name);

}  // namespace underfoot::pipelines
