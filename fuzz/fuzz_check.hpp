#pragma once
// Shared by the fuzz targets (docs/fuzzing.md): the invariant check that turns a violated property
// into a crash libFuzzer records, and a reader that hands out the input's bytes.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>
#include <string_view>

namespace underfoot::fuzz {

/// Prints what was violated and where, then aborts (libFuzzer saves the input as crash-*).
[[noreturn]] inline void Violated(const char* what, const char* file, int line) {
  std::fprintf(stderr, "\n*** fuzz invariant violated at %s:%d: %s\n", file, line, what);
  std::fflush(stderr);
  std::abort();
}

/// The input as text.
inline std::string_view AsText(std::span<const std::uint8_t> bytes) {
  return {reinterpret_cast<const char*>(bytes.data()), bytes.size()};
}

/// Calls on_line(std::string_view) for each '\n'-separated piece of `text` (without the '\n'; the
/// piece after a final '\n' is not a line).
template <class OnLine>
void ForEachLine(std::string_view text, OnLine&& on_line) {
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::size_t end = nl == std::string_view::npos ? text.size() : nl;
    on_line(text.substr(pos, end - pos));
    pos = end + 1;
  }
}

}  // namespace underfoot::fuzz

#define UNDERFOOT_FUZZ_CHECK(cond)                                       \
  do {                                                                   \
    if (!(cond)) ::underfoot::fuzz::Violated(#cond, __FILE__, __LINE__); \
  } while (false)
