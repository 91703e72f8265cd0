#pragma once
/// The command-line tool's shared parts: a command (one per source file: simulate.cpp, train.cpp,
/// evaluate.cpp, predict.cpp, stream.cpp, seal.cpp, export.cpp, demo.cpp), progress on stderr,
/// the check that no output names an input, and the JSON / HTML tail every evaluation shares.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "underfoot/eval/foot_force_eval.hpp"
#include "underfoot/io/output_file.hpp"

namespace underfoot::cli {

namespace fs = std::filesystem;

/// Progress on stderr: a rewritten line on a terminal, one line per stage elsewhere.
class Progress {
 public:
  explicit Progress(bool quiet);
  void operator()(const std::string& stage, std::size_t done, std::size_t total);
  eval::ProgressFn Fn();

 private:
  bool quiet_;
  bool tty_;
};

/// What every command's Run sees besides its own options.
struct RunContext {
  bool quiet = false;
  Progress* progress = nullptr;
};

/// The files a command reads and writes, as its options name them. Every output that names the
/// same file as an input (or as another output) is refused before anything is read or written:
/// `train -i same.csv -o same.csv` must not replace the recording with the model.
struct CommandPaths {
  std::vector<io::NamedPath> inputs;
  std::vector<io::NamedPath> outputs;
  void In(const char* option, const std::string& path);
  void Out(const char* option, const std::string& path);
  void Refuse() const;
};

/// One subcommand: its options (registered on construction, on its own CLI::App), the paths it
/// will touch, and its work.
class Command {
 public:
  Command(const Command&) = delete;
  Command& operator=(const Command&) = delete;
  virtual ~Command() = default;
  [[nodiscard]] bool Chosen() const { return app_->parsed(); }
  /// The files named by the options; defaults that depend on what is read are checked again in Run.
  virtual void DeclarePaths(CommandPaths& paths) const = 0;
  virtual int Run(const RunContext& ctx) = 0;

 protected:
  explicit Command(CLI::App* app) : app_(app) {}
  CLI::App* app_;
};

/// The subcommands in the order of `underfoot --help`.
std::vector<std::unique_ptr<Command>> MakeCommands(CLI::App& app);

std::unique_ptr<Command> MakeSimulateCommand(CLI::App& app);
std::unique_ptr<Command> MakeTrainCommand(CLI::App& app);
std::unique_ptr<Command> MakeEvaluateCommand(CLI::App& app);
std::unique_ptr<Command> MakePredictCommand(CLI::App& app);
std::unique_ptr<Command> MakeLearnCommand(CLI::App& app);
std::unique_ptr<Command> MakeStreamCommand(CLI::App& app);
std::unique_ptr<Command> MakeSealCommand(CLI::App& app);
std::unique_ptr<Command> MakeExportCommand(CLI::App& app);
std::unique_ptr<Command> MakeDemoCommand(CLI::App& app);
std::unique_ptr<Command> MakeRecipesCommand(CLI::App& app);
std::unique_ptr<Command> MakeRosCommand(CLI::App& app);

/// The shipped recipes' names ("borealtc, foot_force, ..."), for the options' help.
std::string ShippedRecipeNames();

/// `--set TABLE.KEY=VALUE` options as the TOML lines ParseMethodRecipe reads over a method recipe
/// (docs/recipes.md); `example` is a key the command's message shows ("study.trees=50").
std::string SetOverrides(const std::vector<std::string>& sets, std::string_view example);

/// Creates the folder of p when p has one.
void EnsureParent(const fs::path& p);

/// A command's JSON result and HTML report ('' = not written): the tail every evaluation shares.
/// Write(json_text, html) writes the JSON (creating its folder) and says "JSON: PATH", then calls
/// html(path) for the report and says "Report: ABSOLUTE PATH" (the labels are parameters).
struct ResultFiles {
  std::string json;
  std::string html;
  void WriteJson(const std::string& text, std::string_view label = "JSON") const;
  void WriteHtml(const std::function<void(const std::string&)>& write, std::string_view label = "Report") const;
};

/// The model names `--model` accepts (the recipe models' registry).
const std::vector<std::string>& ModelNames();

}  // namespace underfoot::cli
