#include "underfoot/io/crc32.hpp"

#include <span>

#include "underfoot/core/sample_frames.hpp"

namespace underfoot::io {

std::uint32_t Crc32(std::string_view bytes) {
  return core::Crc32Table::Of(
      std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()));
}

}  // namespace underfoot::io
