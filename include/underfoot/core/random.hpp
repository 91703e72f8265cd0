#pragma once
/// SplitMix64 (Steele, Lea, Flood 2014, "Fast splittable pseudorandom number generators"): a tiny
/// seeded generator, identical on every platform and standard library.
#include <cstddef>
#include <cstdint>

namespace underfoot::core {

class SplitMix64 {
 public:
  explicit constexpr SplitMix64(std::uint64_t seed = 0) : state_(seed) {}
  constexpr std::uint64_t Next() {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  /// Uniform in [0, 1) with 53 random bits.
  constexpr double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Uniform integer in [0, n), 0 < n < 2^32 (Lemire's multiply-shift on the top 32 bits;
  /// bias < n / 2^32). Portable: no 128-bit arithmetic, so it also runs on a Cortex-M.
  constexpr std::size_t UniformIndex(std::size_t n) {
    return static_cast<std::size_t>(((Next() >> 32) * static_cast<std::uint64_t>(n)) >> 32);
  }

 private:
  std::uint64_t state_;
};

}  // namespace underfoot::core
