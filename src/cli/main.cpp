// underfoot: the command-line tool. Each subcommand is one source file (command.hpp lists them);
// main() parses, refuses an output that names an input, runs the chosen command and turns every
// error into one line on stderr and exit status 1.
#include <CLI/CLI.hpp>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <new>
#include <string>

#include "command.hpp"

int main(int argc, char** argv) {
  namespace cli = underfoot::cli;
  CLI::App app{"underfoot: surface recognition from a robot's own body signals"};
  app.set_version_flag("--version", std::string("underfoot ") + UNDERFOOT_VERSION);
  app.require_subcommand(1);
  app.fallthrough(true);  // global options (-q) also after the subcommand
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "No progress output on stderr");
  const auto commands = cli::MakeCommands(app);

  CLI11_PARSE(app, argc, argv);
  cli::Progress progress(quiet);
  // A write past a file-size limit (ulimit -f) fails with EFBIG and is reported, instead of
  // killing the process with SIGXFSZ.
  std::signal(SIGXFSZ, SIG_IGN);
  int rc = 0;
  try {
    for (const auto& command : commands) {
      if (!command->Chosen()) continue;
      // Before anything is read or written (docs/formats.md, "Outputs").
      cli::CommandPaths paths;
      command->DeclarePaths(paths);
      paths.Refuse();
      rc = command->Run({.quiet = quiet, .progress = &progress});
      break;
    }
  } catch (const std::bad_alloc&) {
    // Every size an input can ask for is bounded before it is allocated (docs/formats.md, "Bounds");
    // this is the last resort when the machine itself runs out.
    std::fprintf(stderr,
                 "underfoot: error: out of memory: the machine has not enough memory for this input "
                 "(the bounds of docs/formats.md were not reached); nothing more was written\n");
    return 1;
  } catch (const std::exception& ex) {
    std::fprintf(stderr, "underfoot: error: %s\n", ex.what());
    return 1;
  }
  // What was printed must have reached standard output (`underfoot evaluate > /dev/full`).
  if (rc != 0) return rc;
  std::cout.flush();
  if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout) != 0) {
    std::fprintf(stderr, "underfoot: error: writing to standard output failed: %s\n",
                 std::strerror(errno != 0 ? errno : EIO));
    return 1;
  }
  return 0;
}
