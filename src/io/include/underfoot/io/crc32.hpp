#pragma once
/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF), the checksum
/// of zlib/PNG; check value Crc32("123456789") = 0xCBF43926.
#include <charconv>
#include <cstdint>
#include <string_view>

namespace underfoot::io {

std::uint32_t Crc32(std::string_view bytes);

/// A CRC as the model-file and recipe-seal writers print it: exactly 8 lowercase hex digits.
inline bool ParseCrcText(std::string_view s, std::uint32_t& out) {
  if (s.size() != 8) return false;
  for (const char c : s)
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out, 16);
  return ec == std::errc() && ptr == s.data() + s.size();
}

/// A size or version as those writers print it: decimal digits only, no sign, no leading zero.
template <class T>
bool ParseDecimalText(std::string_view s, T& out) {
  if (s.empty() || (s.size() > 1 && s[0] == '0')) return false;
  for (const char c : s)
    if (c < '0' || c > '9') return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

}  // namespace underfoot::io
