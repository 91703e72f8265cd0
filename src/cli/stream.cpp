// `underfoot stream -m M [-i SPEC ...]`: live recognition as a service (docs/stream.md); the
// service itself is stream_service.cpp.
#include <stdexcept>

#include "command.hpp"
#include "stream_service.hpp"

namespace underfoot::cli {
namespace {

class StreamCommand final : public Command {
 public:
  explicit StreamCommand(CLI::App& app)
      : Command(app.add_subcommand(
            "stream",
            "Recognise live, as a service (docs/stream.md): strides (foot_force model), impacts "
            "(impact_pad) or surfaces (wheel_energy) from a file, stdin, a serial device or a UDP port")) {
    app_->add_option("-m,--model", so_.model, "Model file")->required();
    app_->add_option(
        "-i,--input,--in", so_.inputs,
        "Input: '-' for stdin, a file, a serial/pseudo-terminal device (reopened when it comes back), or udp:PORT / "
        "udp:ADDRESS:PORT. Recipe models: STREAM=SPEC once per stream (repeat --input), or one SPEC whose lines "
        "start with the stream name");
    app_->add_option("--optional-timeout", so_.optional_timeout_s,
                     "Recipe models: seconds (on the required streams' clock) after which a silent optional stream is "
                     "not waited "
                     "for and windows use the required-stream model (default max(1 s, 3 sample periods))")
        ->check(CLI::Range(0.0, 3600.0));
    app_->add_option("--clock-jump", so_.clock_jump_s,
                     "Recipe models: a time jump (s) that restarts the clock (default max(10 s, 10 windows))")
        ->check(CLI::Range(0.0, 1e9));
    app_->add_option("--framing", so_.framing,
                     "text (lines) or binary (checksummed frames of int16 rows with sequence numbers; foot_force, and "
                     "recipe models: one stream's rows)")
        ->check(CLI::IsMember({"text", "binary"}));
    app_->add_option("--baud", so_.baud, "Serial line speed for a terminal device (default 115200)");
    app_->add_option("--reconnect-ms", so_.reconnect_ms,
                     "Interval between attempts to reopen a device that went away (default 200)")
        ->check(CLI::Range(1, 600000));
    app_->add_option("--unix-socket", so_.unix_socket,
                     "Also write the JSON lines to every client of a Unix socket at this path");
    app_->add_flag("--no-stdout", no_stdout_, "Do not write the JSON lines to stdout (with --unix-socket)");
    app_->add_option("--max-fill", so_.max_fill,
                     "foot_force: bridge at most this many missing samples by interpolation; a longer gap restarts the "
                     "stride (default 8)")
        ->check(CLI::Range(0, 1000));
    app_->add_option("--health", so_.health_path,
                     "Write the health counters (JSON) here at exit; SIGUSR1 prints them on stderr any time");
    app_->add_option("--surface-db", so_.surface_db,
                     "wheel_energy: surface database file, loaded if it exists (else the model's) and saved after "
                     "every identification");
    app_->add_option(
        "--model-out", so_.model_out,
        "Recipe and impact-pad models: write the model here (atomically) after each !learn NAME [SECONDS] / "
        "!forget NAME control line (docs/open_set.md, \"Learning live\")");
    app_->add_option("--max-strides,--max-impacts,--max-recognitions", so_.max_events,
                     "Stop after this many recognitions (0 = until end of input, or SIGINT/SIGTERM)");
  }

  void DeclarePaths(CommandPaths& paths) const override {
    paths.In("-m", so_.model);
    for (const auto& spec : so_.inputs) {
      const auto eq = spec.find('=');
      const std::string path = eq != std::string::npos && !fs::exists(spec) ? spec.substr(eq + 1) : spec;
      if (path != "-" && path.rfind("udp:", 0) != 0) paths.In("-i", path);
    }
    paths.Out("--health", so_.health_path);
    paths.Out("--surface-db", so_.surface_db);
    paths.Out("--model-out", so_.model_out);  // written after identifications: never the model or the input
  }

  int Run(const RunContext& ctx) override {
    if (so_.inputs.empty()) so_.inputs.push_back("-");
    so_.input = so_.inputs.front();
    so_.quiet = ctx.quiet;
    so_.to_stdout = !no_stdout_;
    if (!so_.to_stdout && so_.unix_socket.empty())
      throw std::invalid_argument("--no-stdout needs --unix-socket (else nothing is written)");
    return RunStreamService(so_);
  }

 private:
  StreamServiceOptions so_;
  bool no_stdout_ = false;
};

}  // namespace

std::unique_ptr<Command> MakeStreamCommand(CLI::App& app) { return std::make_unique<StreamCommand>(app); }

}  // namespace underfoot::cli
