#include "underfoot/io/shown_text.hpp"

#include <fmt/format.h>

namespace underfoot::io {

std::string ShownText(std::string_view s) {
  std::string out;
  for (const char c : s.substr(0, 40)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      out += fmt::format("\\x{:02x}", u);
    }
  }
  return s.size() > 40 ? out + "..." : out;
}

}  // namespace underfoot::io
