#pragma once
// A test process's scratch directories: created under TMPDIR on first use and removed, with
// everything in them, when the process ends, so a run of the suite leaves nothing behind.

#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>
#include <system_error>

namespace underfoot::test_support {

/// `<TMPDIR>/<prefix>_<pid>`, created once per prefix and process, removed at exit.
inline std::filesystem::path ScratchDir(const std::string& prefix) {
  struct Scratches {
    Scratches() = default;
    Scratches(const Scratches&) = delete;
    Scratches& operator=(const Scratches&) = delete;
    ~Scratches() {
      for (const auto& [name, dir] : dirs) {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
      }
    }
    std::map<std::string, std::filesystem::path> dirs;
  };
  static Scratches scratches;
  auto [it, added] = scratches.dirs.try_emplace(prefix);
  if (added) {
    it->second = std::filesystem::temp_directory_path() / (prefix + "_" + std::to_string(::getpid()));
    std::filesystem::create_directories(it->second);
  }
  return it->second;
}

}  // namespace underfoot::test_support
