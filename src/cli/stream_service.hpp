#pragma once
/// `underfoot stream` as a long-running service (docs/stream.md): bytes from a file, standard
/// input, a serial device (reconnecting) or a UDP port, cut into text lines or binary frames,
/// handed to the model kind's handler; JSON lines out to standard output and/or a Unix socket;
/// health counters on SIGUSR1 and at exit; clean shutdown on SIGINT, SIGTERM and SIGHUP. Every
/// write is checked: a failed write to standard output or to a file ends the service with a
/// message and a non-zero exit (docs/stream.md, "Outputs").
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/core/sample_frames.hpp"
#include "underfoot/pipelines/foot_force.hpp"

namespace underfoot::cli {

struct StreamServiceOptions {
  std::string model;
  std::string input = "-";
  /// Recipe models: every -i/--input given ("stream=SPEC" for a stream's own input, or one SPEC
  /// shared by every stream, its lines starting with the stream name).
  std::vector<std::string> inputs;
  /// Recipe models: the silence after which an optional stream is not waited for (0 = default).
  double optional_timeout_s = 0.0;
  /// Recipe models: a time jump that restarts the clock (0 = default).
  double clock_jump_s = 0.0;
  std::string framing = "text";  ///< "text" or "binary"
  int baud = 115200;
  int reconnect_ms = 200;
  bool to_stdout = true;
  std::string unix_socket;
  std::string health_path;
  std::size_t max_events = 0;  ///< stop after this many recognitions (0 = never)
  std::string surface_db;      ///< wheel_energy only
  /// Recipe models: after each !learn / !forget, the model is written here (atomically).
  std::string model_out;
  /// foot_force: the longest run of missing samples bridged by interpolation (docs/stream.md).
  std::uint32_t max_fill = 8;
  bool quiet = false;
};

/// Thrown by a handler when a write it does (the surface database) failed: the service stops,
/// writes its health report and exits non-zero with this message.
class StreamWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes one output line (ending in '\n').
using EmitLine = std::function<void(std::string_view)>;

/// What a model kind does with the stream. Lines arrive without '\n'; `line_no` is 1-based.
class StreamHandler {
 public:
  virtual ~StreamHandler() = default;
  virtual void OnLine(std::string_view line, std::uint64_t line_no, const EmitLine& emit) = 0;
  /// Binary frames (only for kinds whose AcceptsFrames() is true).
  virtual void OnFrame(const core::SampleFrame& /*frame*/, std::uint64_t /*frame_no*/, const EmitLine& /*emit*/) {}
  [[nodiscard]] virtual bool AcceptsFrames() const { return false; }
  /// The link went away: whatever spans the interruption is invalid.
  virtual void OnDisconnect() {}
  /// End of input (or shutdown): complete what can be completed.
  virtual void Finish(const EmitLine& /*emit*/) {}
  /// Counters for the health report: "input" (parsing, sequence) and "recognizer" parts, and any
  /// per-channel statistics.
  virtual void AppendHealth(nlohmann::ordered_json& health) const = 0;
  /// One or more summary lines for stderr at exit.
  [[nodiscard]] virtual std::string Summary(double wall_s) const = 0;
  /// Recognitions emitted so far.
  [[nodiscard]] virtual std::uint64_t Recognitions() const = 0;
};

/// The wheel-energy handler (wheel_energy_cli.cpp).
std::unique_ptr<StreamHandler> MakeWheelEnergyStreamHandler(const std::string& model_path,
                                                            const std::string& surface_db,
                                                            const std::string& source_name, bool quiet);

int RunStreamService(const StreamServiceOptions& options);

/// The JSON line of a recognised stride (docs/formats.md, "Stream output"): its number, the number
/// of samples so far, where it closed (at_key "line" or "frame", and its number), the label, the
/// samples filled by interpolation since the previous recognition, the label, the fused vote
/// shares, the stride length and the latency.
std::string FormatStrideRecognition(const pipelines::FootForceModel& model, const pipelines::StrideRecognition& r,
                                    std::uint64_t stride, std::uint64_t sample, const char* at_key, std::uint64_t at,
                                    std::uint64_t filled, double latency_us);

}  // namespace underfoot::cli
