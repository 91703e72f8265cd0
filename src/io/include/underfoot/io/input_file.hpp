#pragma once
/// The one way Underfoot reads an input file (recordings, model files, recipes; docs/formats.md,
/// "Bounds"). Every read has a bound, checked before the memory is taken:
///   - a regular file larger than `max_bytes` (its size from fstat) is refused before a byte is read;
///   - anything else (a pipe, a FIFO, /dev/zero, a character device, a file that grows while it is
///     read) is read in chunks and refused as soon as the total passes `max_bytes`;
///   - a line longer than `max_line_bytes` (bytes before its '\n') is refused as soon as it passes
///     the bound, so one endless line (`-i /dev/zero`) stops after about max_line_bytes.
/// Every refusal is an InputFileError whose what() names the file (and the line), the bound and
/// what it is the bound of; an open or read failure gives the operating system's reason
/// ("x.csv: cannot open: No such file or directory").
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

namespace underfoot::io {

/// The bounds of one kind of input.
struct InputLimits {
  std::uint64_t max_bytes = 0;     ///< the whole file
  std::size_t max_line_bytes = 0;  ///< one line, without its '\n'
  std::string_view kind;           ///< what the file is, for messages ("a recording CSV")
};

inline constexpr std::uint64_t kInputKiB = 1024;
inline constexpr std::uint64_t kInputMiB = 1024 * kInputKiB;

/// Recordings read whole: foot-force, numeric (HapMat), wheel-energy, recipe data runs (BorealTC)
/// and the impact-pad feature matrix. The largest real recording (../shared/data) is 0.7 MB with
/// lines of at most 139 bytes.
inline constexpr InputLimits kRecordingCsvLimits{256 * kInputMiB, 64 * kInputKiB, "a recording CSV"};
/// Impact-pad frame files (44.1 kHz fast frames: `simulate impact_pad` writes ~750 MB by default).
inline constexpr InputLimits kImpactPadCsvLimits{4096 * kInputMiB, 64 * kInputKiB, "an impact-pad frame file"};
/// Model files: JSON may be one long line (an xgboost booster is one base64 string).
inline constexpr InputLimits kModelFileLimits{256 * kInputMiB, 256 * kInputMiB, "a model file"};
/// Recipes (TOML; the shipped ones are under 4 KB).
inline constexpr InputLimits kRecipeLimits{1 * kInputMiB, 64 * kInputKiB, "a recipe"};

/// Thrown for every input problem; what() names the file and says why.
class InputFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The whole file, within `limits`. Throws InputFileError.
std::string ReadInputFile(const std::filesystem::path& path, const InputLimits& limits);

/// ReadInputFile, with any InputFileError rethrown as `Error` (same message), for readers whose
/// callers catch their own error type (CsvError, ModelFileError, RecipeError, ...).
template <class Error>
std::string ReadInputFileAs(const std::filesystem::path& path, const InputLimits& limits) {
  try {
    return ReadInputFile(path, limits);
  } catch (const InputFileError& e) {
    throw Error(e.what());
  }
}

/// At most the first `max_bytes` bytes of the file, stopping after the first '\n' (kept): enough
/// to read a header line of a file of any size or kind. Throws InputFileError (open/read failure).
std::string ReadInputHead(const std::filesystem::path& path, std::size_t max_bytes);

/// Reads a file line by line within `limits` (a line's memory is bounded by max_line_bytes, the
/// total by max_bytes). Lines as std::getline gives them: without the '\n', a last line without
/// '\n' included, no empty line after a final '\n'.
class InputLineReader {
 public:
  /// Opens the file; throws InputFileError (open failure, regular file over max_bytes).
  InputLineReader(std::filesystem::path path, const InputLimits& limits);
  ~InputLineReader();
  InputLineReader(const InputLineReader&) = delete;
  InputLineReader& operator=(const InputLineReader&) = delete;

  /// The next line into `line`; false at the end of the file. Throws InputFileError.
  bool Next(std::string& line);
  /// The 1-based number of the line Next() gave last.
  [[nodiscard]] std::size_t line_number() const { return line_; }

 private:
  bool Fill();
  std::filesystem::path path_;
  InputLimits limits_;
  int fd_ = -1;
  bool eof_ = false;
  std::uint64_t total_ = 0;
  std::size_t line_ = 0;
  std::string buffer_;
  std::size_t pos_ = 0;
};

}  // namespace underfoot::io
