#pragma once
/// The four foot-force descriptors (RMS, MAV, VAR, waveform length; Table 1 of the foot-force method,
/// features/foot_force_descriptors.hpp) of every sample of a stream of integer ADC counts, a block
/// at a time, in separate passes that SIMD units run (issue 26): bit for bit the values of
/// core::SlidingWindowStats<.., std::int32_t>::Step followed by ComputeDescriptor, heap-free.
///
/// Why the values are the same bits. The window sums are exact 64-bit integers on both sides (sum x,
/// sum x^2, sum |x| and sum |x_{k+1} - x_k| over the window), however they are computed: here as a
/// running sum of per-sample changes (incoming minus outgoing term, a prefix sum over the block),
/// there one Update at a time. The descriptors then come from the same integers by the same IEEE
/// operations: the conversion to double, the products with 1/N and 1/(N-1) (the same reciprocals,
/// 1.0 / n and 1.0 / (n - 1.0)), max(., 0) and a correctly rounded square root; a vector square root
/// or conversion rounds as the scalar one does. The first N-1 samples of a stream (the window still
/// filling, N changing) and windows of N = 1 take the scalar path, the one SlidingWindowStats takes.
///
/// Passes over a block of up to kBlock samples, with the last N samples before it kept in front:
///   1. changes (vectorised): for sample t, x = x_t, o = x_{t-N} (leaving), p = x_{t-1},
///      q = x_{t-N+1}: x - o, x^2 - o^2, |x| - |o|, |x - p| - |q - o|;
///   2. prefix sums of the four changes (8 lanes at a time, by shifted adds), from the running sums;
///   3. the four descriptors of each sample from its sums (vectorised: conversion, products, sqrt).
/// Same contract as SlidingWindowStats<.., int32>: |x| < 2^31 and N x^2 < 2^63.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <span>
#include <type_traits>

#include "underfoot/core/expected.hpp"
#include "underfoot/core/sliding_window_stats.hpp"

/// On x86-64 Linux hosts the passes are compiled for AVX-512, AVX2 and the baseline, chosen at load
/// time (GCC function multi-versioning), as models/knn.hpp does.
#if defined(__x86_64__) && defined(__linux__) && defined(__GNUC__) && !defined(__clang__)
#define UNDERFOOT_DESCRIPTOR_CLONES __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define UNDERFOOT_DESCRIPTOR_CLONES
#endif

namespace underfoot::features {

/// The four descriptors of one block of samples, one array each (each at least the block's size).
struct DescriptorBlockOut {
  std::span<double> rms, mav, var, wl;
};

namespace detail {

inline constexpr std::size_t kDescriptorBlock = 256;

/// Inclusive prefix sums of the lanes of v (wrapping unsigned arithmetic), by shifted adds.
typedef std::uint64_t PrefixU64 __attribute__((vector_size(64)));  // NOLINT(modernize-use-using)
typedef std::uint32_t PrefixU32 __attribute__((vector_size(64)));  // NOLINT(modernize-use-using)
inline void PrefixLanes(PrefixU64& v) {
  const PrefixU64 zero = {};
  v += __builtin_shufflevector(zero, v, 0, 8, 9, 10, 11, 12, 13, 14);
  v += __builtin_shufflevector(zero, v, 0, 1, 8, 9, 10, 11, 12, 13);
  v += __builtin_shufflevector(zero, v, 0, 1, 2, 3, 8, 9, 10, 11);
}
inline void PrefixLanes(PrefixU32& v) {
  const PrefixU32 zero = {};
  v += __builtin_shufflevector(zero, v, 0, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30);
  v += __builtin_shufflevector(zero, v, 0, 1, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29);
  v += __builtin_shufflevector(zero, v, 0, 1, 2, 3, 16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27);
  v += __builtin_shufflevector(zero, v, 0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23);
}

/// Passes 1-3 over m samples z[n .. n + m) with the n samples before them in z[0 .. n), n >= 2 (the
/// window full). sums = {sum x, sum x^2, sum |x|, sum |dx|} of the window ending at z[n - 1], updated
/// to the window ending at z[n + m - 1]. Int is the integer type of the changes and sums inside the
/// block: std::int64_t always exact under the contract, std::int32_t when every window sum and change
/// of the block fits in 31 bits (n max|z|^2 < 2^31, which StepBlock checks: ADC counts), with twice
/// the lanes and native conversions to double.
template <class Int>
UNDERFOOT_DESCRIPTOR_CLONES inline void DescriptorPasses(const std::int32_t* z, std::size_t n, std::size_t m,
                                                         std::int64_t* sums, double inv, double inv1, double* rms,
                                                         double* mav, double* var, double* wl) {
  using U = std::make_unsigned_t<Int>;
  using V = std::conditional_t<sizeof(Int) == 8, PrefixU64, PrefixU32>;
  constexpr std::size_t kLanes = 64 / sizeof(Int);
  alignas(64) Int d[4][kDescriptorBlock];
  // 1. changes
  for (std::size_t i = 0; i < m; ++i) {
    const Int x = z[n + i], o = z[i], p = z[n + i - 1], q = z[i + 1];
    d[0][i] = x - o;
    d[1][i] = x * x - o * o;
    d[2][i] = (x < 0 ? -x : x) - (o < 0 ? -o : o);
    const Int dx = x - p, dq = q - o;
    d[3][i] = (dx < 0 ? -dx : dx) - (dq < 0 ? -dq : dq);
  }
  // 2. prefix sums, kLanes at a time, in unsigned arithmetic (wrapping; exact whenever the true window
  // sums fit in Int, which the contract or the check guarantees), the running sums carried on.
  for (std::size_t k = 0; k < 4; ++k) {
    auto carry = static_cast<U>(sums[k]);
    std::size_t i = 0;
    for (; i + kLanes <= m; i += kLanes) {
      V v;
      std::memcpy(&v, &d[k][i], sizeof v);
      PrefixLanes(v);
      v += carry;
      carry = v[kLanes - 1];
      std::memcpy(&d[k][i], &v, sizeof v);
    }
    for (; i < m; ++i) {
      carry += static_cast<U>(d[k][i]);
      d[k][i] = static_cast<Int>(carry);
    }
    sums[k] = static_cast<Int>(carry);
  }
  // 3. descriptors (ComputeDescriptor's operations on the same integers)
  for (std::size_t i = 0; i < m; ++i) {
    const auto sq = static_cast<double>(d[1][i]);
    rms[i] = std::sqrt(std::max(sq * inv, 0.0));
    mav[i] = static_cast<double>(d[2][i]) * inv;
    var[i] = sq * inv1;
    wl[i] = static_cast<double>(d[3][i]);
  }
}

}  // namespace detail

/// The descriptor stream: Make once, then StepBlock any number of blocks of any length.
template <std::size_t kMaxWindow>
class FootForceDescriptorBlock {
 public:
  static core::Expected<FootForceDescriptorBlock> Make(const core::SlidingWindowConfig& config) {
    if (config.window_length < 1 || config.window_length > kMaxWindow)
      return core::Error{"SlidingWindowConfig.window_length must be in 1..kMaxWindow"};
    return FootForceDescriptorBlock(config.window_length);
  }

  FootForceDescriptorBlock() : FootForceDescriptorBlock(1) {}

  /// Steps every sample of xs and writes its four descriptors to out.rms[i], out.mav[i], out.var[i]
  /// and out.wl[i] (each span at least xs.size() long). No allocation.
  void StepBlock(std::span<const std::int32_t> xs, const DescriptorBlockOut& out) {
    std::size_t i = 0;
    // The window still filling, or N = 1: Step's scalar path.
    for (; i < xs.size() && (count_ < n_ || n_ == 1); ++i) {
      StepScalar(xs[i]);
      WriteScalar(out, i);
    }
    while (i < xs.size()) {
      const std::size_t m = std::min(detail::kDescriptorBlock, xs.size() - i);
      std::memcpy(z_.data() + n_, xs.data() + i, m * sizeof(std::int32_t));
      // 32-bit arithmetic when every sum of the block fits: n max|z|^2 < 2^31 over the window before
      // the block and the block (then |sum x|, sum |x|, sum |dx| <= 2 n max|z| fit too).
      std::uint32_t big = 0;
      for (std::size_t j = 0; j < n_ + m; ++j) {
        const auto v = static_cast<std::uint32_t>(z_[j]);
        big = std::max(big, z_[j] < 0 ? 0U - v : v);
      }
      const bool narrow = big < 46341U && static_cast<std::uint64_t>(big) * big * n_ < (std::uint64_t{1} << 31);
      if (narrow)
        detail::DescriptorPasses<std::int32_t>(z_.data(), n_, m, sums_.data(), inv_, inv1_, out.rms.data() + i,
                                               out.mav.data() + i, out.var.data() + i, out.wl.data() + i);
      else
        detail::DescriptorPasses<std::int64_t>(z_.data(), n_, m, sums_.data(), inv_, inv1_, out.rms.data() + i,
                                               out.mav.data() + i, out.var.data() + i, out.wl.data() + i);
      std::memmove(z_.data(), z_.data() + m, n_ * sizeof(std::int32_t));  // the last N samples to the front
      i += m;
    }
  }

  [[nodiscard]] std::size_t window_length() const { return n_; }
  /// Samples in the window: min(samples stepped, N).
  [[nodiscard]] std::size_t count() const { return count_; }

 private:
  explicit FootForceDescriptorBlock(std::size_t n) : n_(n) {}

  // SlidingWindowStats::Advance while the window fills (nothing leaves): the same sums, the same
  // reciprocals. For N = 1 every sample replaces the last.
  void StepScalar(std::int32_t x) {
    const std::int64_t xa = x;
    if (n_ == 1) {
      if (count_ == 1) {
        const std::int64_t old = z_[0];
        sums_[0] += xa - old;
        sums_[1] += xa * xa - old * old;
        sums_[2] += std::abs(xa) - std::abs(old);
      } else {
        sums_[0] += xa;
        sums_[1] += xa * xa;
        sums_[2] += std::abs(xa);
        count_ = 1;
        inv_ = 1.0;
        inv1_ = 0.0;
      }
      z_[0] = x;
      return;
    }
    if (count_ != 0) sums_[3] += std::abs(xa - static_cast<std::int64_t>(z_[count_ - 1]));
    sums_[0] += xa;
    sums_[1] += xa * xa;
    sums_[2] += std::abs(xa);
    z_[count_] = x;
    ++count_;
    const auto c = static_cast<double>(count_);
    inv_ = 1.0 / c;
    inv1_ = count_ >= 2 ? 1.0 / (c - 1.0) : 0.0;
  }

  void WriteScalar(const DescriptorBlockOut& out, std::size_t i) const {
    const auto sq = static_cast<double>(sums_[1]);
    out.rms[i] = std::sqrt(std::max(sq * inv_, 0.0));
    out.mav[i] = static_cast<double>(sums_[2]) * inv_;
    out.var[i] = sq * inv1_;
    out.wl[i] = static_cast<double>(sums_[3]);
  }

  // z_[0 .. N): the window's samples, oldest first (while filling: the count_ samples so far), then
  // room for one block.
  std::array<std::int32_t, kMaxWindow + detail::kDescriptorBlock> z_{};
  std::array<std::int64_t, 4> sums_{};
  std::size_t n_ = 1;
  std::size_t count_ = 0;
  double inv_ = 0.0, inv1_ = 0.0;
};

}  // namespace underfoot::features
