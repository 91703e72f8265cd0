#pragma once
/// SplitMix64 (Steele, Lea, Flood 2014, "Fast splittable pseudorandom number generators"): a tiny
/// seeded generator, identical on every platform and standard library.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>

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

/// Standard normal draws by the Box-Muller transform (G. E. P. Box and M. E. Muller, "A note on the
/// generation of random normal deviates", Ann. Math. Statist. 29, 1958, eq. 1): from two uniforms,
/// u1 = 1 - U in (0, 1] and u2 = U, r = sqrt(-2 ln u1) and a = 2 pi u2 give the independent normals
/// r cos a (returned) and r sin a (kept for the next call). Draws from the caller's generator, so
/// a simulator can interleave uniform and normal draws on one seeded stream.
class BoxMuller {
 public:
  double Next(SplitMix64& gen) {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - gen.Uniform();
    const double u2 = gen.Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 2.0 * std::numbers::pi * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

 private:
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace underfoot::core
