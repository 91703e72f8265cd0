#include "command.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <stdexcept>
#include <system_error>

#include "underfoot/eval/svg.hpp"
#include "underfoot/models/train/classifier.hpp"
#include "underfoot/pipelines/method.hpp"

namespace underfoot::cli {

Progress::Progress(bool quiet) : quiet_(quiet), tty_(isatty(fileno(stderr)) != 0) {}

void Progress::operator()(const std::string& stage, std::size_t done, std::size_t total) {
  if (quiet_) return;
  if (tty_) {
    // A bar redrawn in place: [#########...........] 12/50 stage
    constexpr std::size_t kWidth = 30;
    const std::size_t filled = total == 0 ? kWidth : done * kWidth / total;
    std::fprintf(stderr, "\r[%s%s] %zu/%zu %s\x1b[K%s", std::string(filled, '#').c_str(),
                 std::string(kWidth - filled, '.').c_str(), done, total, stage.c_str(), done == total ? "\n" : "");
  } else if (done == total) {
    std::fprintf(stderr, "[%s] %zu/%zu done\n", stage.c_str(), done, total);
  }
  std::fflush(stderr);
}

eval::ProgressFn Progress::Fn() {
  return [this](const std::string& s, std::size_t d, std::size_t t) { (*this)(s, d, t); };
}

void CommandPaths::In(const char* option, const std::string& path) {
  if (!path.empty()) inputs.push_back({option, path});
}

void CommandPaths::Out(const char* option, const std::string& path) {
  if (!path.empty()) outputs.push_back({option, path});
}

void CommandPaths::Refuse() const { io::RefuseOutputsThatAreInputs(inputs, outputs); }

std::vector<std::unique_ptr<Command>> MakeCommands(CLI::App& app) {
  std::vector<std::unique_ptr<Command>> c;
  for (const auto make :
       {MakeSimulateCommand, MakeTrainCommand, MakeEvaluateCommand, MakePredictCommand, MakeLearnCommand,
        MakeStreamCommand, MakeSealCommand, MakeExportCommand, MakeDemoCommand, MakeRecipesCommand, MakeRosCommand}) {
    c.push_back(make(app));
  }
  return c;
}

std::string ShippedRecipeNames() {
  std::string names;
  for (const auto& [name, text] : pipelines::BuiltInRecipes()) names += (names.empty() ? "" : ", ") + std::string(name);
  return names;
}

std::string SetOverrides(const std::vector<std::string>& sets, std::string_view example) {
  std::string toml;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument(fmt::format("--set {}: expected TABLE.KEY=VALUE ({})", s, example));
    toml += s.substr(0, eq) + " = " + s.substr(eq + 1) + "\n";
  }
  return toml;
}

void EnsureParent(const fs::path& p) {
  if (!p.has_parent_path()) return;
  std::error_code ec;
  fs::create_directories(p.parent_path(), ec);
  if (ec)
    throw std::runtime_error(
        fmt::format("{}: cannot create its folder {}: {}", p.string(), p.parent_path().string(), ec.message()));
}

void ResultFiles::WriteJson(const std::string& text, std::string_view label) const {
  if (json.empty()) return;
  EnsureParent(json);
  eval::WriteTextFile(json, text);
  std::cout << label << ": " << json << "\n";
}

void ResultFiles::WriteHtml(const std::function<void(const std::string&)>& write, std::string_view label) const {
  if (html.empty()) return;
  EnsureParent(html);
  write(html);
  std::cout << label << ": " << fs::absolute(html).string() << "\n";
}

const std::vector<std::string>& ModelNames() {
  static const std::vector<std::string> names(models::train::kClassifierKinds.begin(),
                                              models::train::kClassifierKinds.end());
  return names;
}

}  // namespace underfoot::cli
