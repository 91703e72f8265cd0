#pragma once
/// The impact pad's multi-rate frame file (docs/formats.md, "Impact-pad frames"): one frame per
/// line, in time order, the first field naming the clock:
///   s,<time_s>,<12 tactile kPa>,<ax_g>,<ay_g>,<az_g>,<temperature_c>   (18 fields, slow frame)
///   f,<time_s>,<acoustic>,<capacitive>                                   (4 fields, fast frame)
/// Lines starting with '#' are comments; the first line that is not a comment may be a header
/// whose first field is "clock" (its names must differ: a name given twice is refused, naming it
/// and its column). '\r' line endings and spaces around fields are accepted.
/// Times: finite seconds, strictly increasing per clock, never before the previous frame of the
/// other clock (so the two clocks arrive merged by time, as features::ImpactPadStream needs).
///
/// The same line parser serves the file reader (which throws on the first bad line) and the live
/// stream (which skips a bad line and reports it): every problem names the line, the byte column
/// and the field, and says what was expected.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/impact_pad_frames.hpp"

namespace underfoot::io {

/// Fields of a slow and of a fast line (the clock tag included).
inline constexpr std::size_t kImpactPadSlowFields = 2 + core::kImpactPadTactileCells + 3 + 1;  // 18
inline constexpr std::size_t kImpactPadFastFields = 4;

/// What one line turned out to be.
enum class ImpactPadLineKind : std::uint8_t {
  kSlow,     ///< a slow frame (ImpactPadLineParser::slow())
  kFast,     ///< a fast frame (ImpactPadLineParser::fast())
  kComment,  ///< a '#' line or the optional header
  kBlank,    ///< empty or only spaces (the file reader skips it; the stream counts it as bad)
  kError,    ///< not a frame (ImpactPadLineParser::error())
};

/// Why a line was refused.
enum class ImpactPadLineProblem : std::uint8_t {
  kNone,
  kUnknownClock,       ///< the first field is neither 's' nor 'f'
  kFieldCount,         ///< wrong number of fields for the clock
  kNotANumber,         ///< a field is not a decimal number
  kNonFinite,          ///< NaN or Inf (or a value outside the float range)
  kTimeNotIncreasing,  ///< not after the previous frame of its clock, or before the other clock's
  kBadHeader,          ///< the header names a column twice
};

struct ImpactPadLineError {
  ImpactPadLineProblem problem = ImpactPadLineProblem::kNone;
  /// 1-based line number and byte column (of the offending field; 1 for a whole-line problem).
  std::size_t line = 0, column = 0;
  /// 1-based field number (0 for a whole-line problem) and its name ("time_s", "cell3_kpa", ...).
  std::size_t field = 0;
  std::string field_name;
  /// "expected ..., found ..." (the offending text at most 40 bytes, non-printable bytes as \xNN).
  std::string message;
  /// "line:column: field N 'name': message".
  [[nodiscard]] std::string Describe() const;
};

/// Parses one line at a time and keeps what the ordering rule needs (the last time per clock).
/// A refused line changes no state. No allocation except for an error's message (and the header's
/// duplicate check).
class ImpactPadLineParser {
 public:
  /// `line` without its '\n' (a trailing '\r' is ignored).
  ImpactPadLineKind Parse(std::string_view line);

  [[nodiscard]] const core::ImpactPadSlowFrame& slow() const { return slow_; }
  [[nodiscard]] const core::ImpactPadFastFrame& fast() const { return fast_; }
  [[nodiscard]] const ImpactPadLineError& error() const { return error_; }
  /// Lines given to Parse so far (the number of the line just parsed).
  [[nodiscard]] std::size_t line_number() const { return line_; }
  /// Forgets the last times (a new recording follows); the line count continues.
  void ResetTimes();

 private:
  ImpactPadLineKind Fail(ImpactPadLineProblem problem, std::size_t field, std::size_t column, std::string message);

  core::ImpactPadSlowFrame slow_{};
  core::ImpactPadFastFrame fast_{};
  ImpactPadLineError error_;
  std::size_t line_ = 0;
  char clock_ = '?';           // of the line being parsed, for field names in errors
  bool seen_content_ = false;  // a non-comment line came before (the header may only be the first)
  bool has_slow_ = false, has_fast_ = false;
  double last_slow_s_ = 0, last_fast_s_ = 0;
};

/// Name of a field of a slow ("s") or fast ("f") line, 1-based: 1 "clock", 2 "time_s",
/// slow 3..14 "cell0_kpa".."cell11_kpa", 15..17 "ax_g", "ay_g", "az_g", 18 "temperature_c";
/// fast 3 "acoustic", 4 "capacitive"; "" out of range.
std::string_view ImpactPadFieldName(char clock, std::size_t field);

class ImpactPadCsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Both clocks of a recording, each in time order.
struct ImpactPadFrames {
  std::vector<core::ImpactPadSlowFrame> slow;
  std::vector<core::ImpactPadFastFrame> fast;
};

/// Reads a whole file within the bounds of an impact-pad frame file (io/input_file.hpp,
/// docs/formats.md "Bounds"); throws ImpactPadCsvError "file:line:column: field N 'name': ..." on
/// the first bad line (blank lines are skipped), or naming the file and the bound.
ImpactPadFrames ReadImpactPadCsv(const std::filesystem::path& path);
/// The same on text in memory; `name` is used in messages.
ImpactPadFrames ParseImpactPadCsv(std::string_view text, const std::string& name);

/// Writes the frames merged by time (a fast frame before a slow frame of a later time, a slow
/// frame first on equal times: the order features::ExtractImpacts feeds them), each number as
/// the shortest decimal that reads back to the same double / float, so write -> read is
/// lossless. `comments` (without '#') go first, then the header "clock,time_s,values". Written
/// atomically (io/output_file.hpp); throws io::OutputFileError naming the file on I/O failure.
void WriteImpactPadCsv(const std::filesystem::path& path, std::span<const core::ImpactPadSlowFrame> slow,
                       std::span<const core::ImpactPadFastFrame> fast, std::span<const std::string> comments = {});

/// Appends one frame as a line (with '\n') to `out`.
void AppendImpactPadLine(std::string& out, const core::ImpactPadSlowFrame& frame);
void AppendImpactPadLine(std::string& out, const core::ImpactPadFastFrame& frame);

}  // namespace underfoot::io
