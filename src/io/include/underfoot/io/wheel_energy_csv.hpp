#pragma once
/// The wheel-energy robot's frame lines (issue 5, docs/formats.md, "Wheel-energy frames"): the
/// recording format and the live stream's input alike. One 30 Hz frame of the three-wheel drive per
/// line, after an optional header naming the columns:
///
///   time_s,current_0,current_1,current_2,speed_0,speed_1,speed_2,setpoint_0,setpoint_1,setpoint_2,set_vx,set_vy[,surface]
///
/// currents in A (signed), measured and set wheel speeds in rad/s, the robot's set velocity in m/s
/// (its own frame). The optional 13th column `surface` is the ground truth (a surface name, or `-1` /
/// `undefined` while the wheels straddle two surfaces): used only to report agreement, never read by
/// the recognizer's features. Lines starting with '#' are comments; lines starting with '!' are
/// commands to the live recognizer:
///
///   !identify <name>    start identifying a new surface called <name> (drive the model's plan)
///   !identify-end       fit the surface now from the directions gathered so far (>= 3 needed)
///   !identify-cancel    drop the identification in progress
///
/// Rules: every value a finite decimal number (`std::from_chars` syntax, a leading '+' accepted,
/// spaces around fields and a '\r' before the '\n' accepted); time_s strictly increasing from frame
/// to frame. The header, if any, is the first line that is not a comment or a command and fixes the
/// column count (12 or 13); a header naming a column twice is refused naming it and its column;
/// without a header a frame may have either. Every refused line names the
/// line, the byte column and the field and says what was expected. The same line parser serves the
/// file reader (which throws on the first bad line) and the stream (which skips and counts).
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace underfoot::io {

inline constexpr std::size_t kWheelEnergyMotorCount = 3;
/// Fields of a frame without / with the ground-truth column.
inline constexpr std::size_t kWheelEnergyFields = 12;
inline constexpr std::size_t kWheelEnergyFieldsWithTruth = 13;

/// One frame as the drive reports it, plus the optional ground truth.
struct WheelEnergyCsvFrame {
  double time_s = 0.0;
  std::array<double, kWheelEnergyMotorCount> current_a{};
  std::array<double, kWheelEnergyMotorCount> speed_rad_s{};
  std::array<double, kWheelEnergyMotorCount> setpoint_rad_s{};
  double set_vx_m_s = 0.0;
  double set_vy_m_s = 0.0;
  /// Ground truth: the surface name, or "" when the column is absent or says -1 / undefined.
  std::string surface;

  bool operator==(const WheelEnergyCsvFrame&) const = default;
};

enum class WheelEnergyCommandKind : std::uint8_t { kIdentify, kIdentifyEnd, kIdentifyCancel };

struct WheelEnergyCommand {
  WheelEnergyCommandKind kind = WheelEnergyCommandKind::kIdentify;
  std::string surface;  ///< kIdentify: the new surface's name ([A-Za-z0-9_-]{1,64})

  bool operator==(const WheelEnergyCommand&) const = default;
};

/// The command as a line (without '\n'): "!identify NAME", "!identify-end", "!identify-cancel".
std::string FormatWheelEnergyCommand(const WheelEnergyCommand& command);

enum class WheelEnergyLineKind : std::uint8_t {
  kFrame,    ///< WheelEnergyLineParser::frame()
  kCommand,  ///< WheelEnergyLineParser::command()
  kComment,  ///< a '#' line or the header
  kBlank,    ///< empty or only spaces (the file reader skips it; the stream counts it as bad)
  kError,    ///< WheelEnergyLineParser::error()
};

enum class WheelEnergyLineProblem : std::uint8_t {
  kNone,
  kFieldCount,         ///< not 12 or 13 fields, or not the header's count
  kBadHeader,          ///< a line starting with "time_s" that is not one of the two headers
  kNotANumber,         ///< a field is not a decimal number
  kNonFinite,          ///< NaN, Inf or out of the double range
  kTimeNotIncreasing,  ///< time_s not after the previous frame's
  kBadSurface,         ///< the truth column is not a name, -1 or undefined
  kBadCommand,         ///< an unknown command or a bad argument
};

struct WheelEnergyLineError {
  WheelEnergyLineProblem problem = WheelEnergyLineProblem::kNone;
  /// 1-based line and byte column (of the offending field; 1 for a whole-line problem).
  std::size_t line = 0, column = 0;
  /// 1-based field number (0 for a whole-line problem) and its name ("time_s", "speed_2", ...).
  std::size_t field = 0;
  std::string field_name;
  /// "expected ..., found ..." (the offending text at most 40 bytes, non-printable bytes as \xNN).
  std::string message;
  /// "line:column: field N 'name': message" (or "line:column: message").
  [[nodiscard]] std::string Describe() const;
};

/// Name of a frame field, 1-based ("time_s", "current_0", ..., "set_vy", "surface"); "" out of range.
std::string_view WheelEnergyFieldName(std::size_t field);
/// The header line (without '\n').
std::string WheelEnergyHeader(bool with_truth);

/// Parses one line at a time; keeps the previous frame's time and whether a header fixed the
/// column count. A refused line changes no state.
class WheelEnergyLineParser {
 public:
  /// `line` without its '\n' (a trailing '\r' is ignored).
  WheelEnergyLineKind Parse(std::string_view line);

  [[nodiscard]] const WheelEnergyCsvFrame& frame() const { return frame_; }
  [[nodiscard]] const WheelEnergyCommand& command() const { return command_; }
  [[nodiscard]] const WheelEnergyLineError& error() const { return error_; }
  /// Lines given to Parse so far (the number of the line just parsed).
  [[nodiscard]] std::size_t line_number() const { return line_; }
  /// 0 until a header was read, then 12 or 13.
  [[nodiscard]] std::size_t header_fields() const { return header_fields_; }
  /// Fields of the last frame (12 or 13).
  [[nodiscard]] std::size_t frame_fields() const { return frame_fields_; }

 private:
  WheelEnergyLineKind Fail(WheelEnergyLineProblem problem, std::size_t field, std::size_t column, std::string message);
  WheelEnergyLineKind ParseCommand(std::string_view text, std::size_t column);

  WheelEnergyCsvFrame frame_;
  WheelEnergyCommand command_;
  WheelEnergyLineError error_;
  std::size_t line_ = 0;
  std::size_t header_fields_ = 0;
  std::size_t frame_fields_ = 0;
  bool seen_content_ = false;
  bool has_time_ = false;
  double last_time_s_ = 0.0;
};

class WheelEnergyCsvError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A recording: frames in time order and the commands between them.
struct WheelEnergyRecording {
  std::vector<WheelEnergyCsvFrame> frames;
  /// (i, command): the command's line comes right before frames[i] (i == frames.size(): after the
  /// last frame); in file order.
  std::vector<std::pair<std::size_t, WheelEnergyCommand>> commands;
  /// The truth column is present (the header names it, or the frames carry it).
  bool has_truth = false;

  bool operator==(const WheelEnergyRecording&) const = default;
};

/// Reads a whole file within the bounds of a recording CSV (io/input_file.hpp, docs/formats.md
/// "Bounds"); throws WheelEnergyCsvError "file:line:column: field N 'name': ..." on the first bad
/// line (blank lines are skipped), when there is no frame, or naming the file and the bound.
WheelEnergyRecording ReadWheelEnergyCsv(const std::filesystem::path& path);
/// The same on text in memory; `name` is used in messages.
WheelEnergyRecording ParseWheelEnergyCsv(std::string_view text, const std::string& name);

/// Appends one frame as a line (with '\n'): every number as the shortest decimal that reads back to
/// the same double (write -> read is lossless); with_truth adds the surface column ("-1" for "").
void AppendWheelEnergyLine(std::string& out, const WheelEnergyCsvFrame& frame, bool with_truth);

/// Writes `comments` (without '#'), the header, then the frames with the commands at their places,
/// atomically (io/output_file.hpp); throws io::OutputFileError naming the file on I/O failure.
void WriteWheelEnergyCsv(const std::filesystem::path& path, const WheelEnergyRecording& recording,
                         std::span<const std::string> comments = {});

}  // namespace underfoot::io
