#pragma once
/// CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF), the checksum
/// of zlib/PNG; check value Crc32("123456789") = 0xCBF43926.
#include <cstdint>
#include <string_view>

namespace underfoot::io {

std::uint32_t Crc32(std::string_view bytes);

}  // namespace underfoot::io
