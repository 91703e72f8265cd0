#include "underfoot/io/names.hpp"

#include <fmt/format.h>

#include "underfoot/io/shown_text.hpp"

namespace underfoot::io {

bool IsValidUtf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto b = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    unsigned cp = 0;
    if (b < 0x80) {
      ++i;
      continue;
    } else if (b >= 0xc2 && b <= 0xdf) {
      n = 1, cp = b & 0x1fu;
    } else if (b >= 0xe0 && b <= 0xef) {
      n = 2, cp = b & 0x0fu;
    } else if (b >= 0xf0 && b <= 0xf4) {
      n = 3, cp = b & 0x07u;
    } else {
      return false;
    }
    if (i + n >= s.size()) return false;  // the sequence runs past the end
    for (std::size_t k = 1; k <= n; ++k) {
      const auto c = static_cast<unsigned char>(s[i + k]);
      if ((c & 0xc0u) != 0x80u) return false;
      cp = (cp << 6) | (c & 0x3fu);
    }
    if ((n == 2 && (cp < 0x800 || (cp >= 0xd800 && cp <= 0xdfff))) || (n == 3 && (cp < 0x10000 || cp > 0x10ffff)))
      return false;
    i += n + 1;
  }
  return true;
}

std::string ValidUtf8Text(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  std::size_t i = 0;
  while (i < text.size()) {
    std::size_t len = 1;
    const auto b = static_cast<unsigned char>(text[i]);
    if (b >= 0xc2 && b <= 0xdf)
      len = 2;
    else if (b >= 0xe0 && b <= 0xef)
      len = 3;
    else if (b >= 0xf0 && b <= 0xf4)
      len = 4;
    if (i + len <= text.size() && IsValidUtf8(text.substr(i, len)) && (b < 0x80 || len > 1)) {
      out.append(text.substr(i, len));
      i += len;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

std::optional<std::string> NameProblem(std::string_view name) {
  if (name.empty()) return "is empty";
  if (name.size() > kMaxNameBytes) return fmt::format("is {} bytes long (at most {})", name.size(), kMaxNameBytes);
  for (const char c : name) {
    const auto b = static_cast<unsigned char>(c);
    if (c == '/' || c == '\\') return "contains a path separator ('/' or '\\')";
    if (b < 0x20 || b == 0x7f) return fmt::format("contains a control character (byte 0x{:02x})", b);
  }
  if (name.find("..") != std::string_view::npos) return "contains '..'";
  if (name.front() == ' ' || name.back() == ' ') return "starts or ends with a space";
  // Names are written into JSON (UTF-8) and HTML: a byte sequence that is not UTF-8 cannot be.
  if (!IsValidUtf8(name)) return "is not valid UTF-8";
  return std::nullopt;
}

void CheckName(std::string_view name, std::string_view what, std::string_view where) {
  if (const auto problem = NameProblem(name)) {
    throw NameError(
        fmt::format("{}: {} '{}' {}: names may not hold path separators, '..' or control characters, "
                    "and have 1 to {} bytes",
                    where, what, ShownText(name), *problem, kMaxNameBytes));
  }
}

std::string CsvField(std::string_view text) {
  const bool quote = text.find_first_of(",\"\r\n") != std::string_view::npos ||
                     (!text.empty() && (text.front() == ' ' || text.back() == ' '));
  if (!quote) return std::string(text);
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"') out += '"';
    out += c;
  }
  out += '"';
  return out;
}

}  // namespace underfoot::io
