#pragma once
/// Tactile descriptors of a patch of skin cells with 3-axis accelerometers (the skin-vibration
/// setup, issue 6), after M. Kaboli, A. Walker, G. Cheng et al., "Humanoids learn object properties
/// from robust tactile feature descriptors via multi-modal artificial skin", IEEE-RAS Humanoids 2015
/// (below "Kaboli 2015"), section III.
///
/// Per cell c and axis a of one record (a window of n samples), from the shared window library:
///   activity   A_ca = var(s)                                   (Hjorth 1970, Kaboli 2015 eq. 1)
///   mobility   M_ca = sqrt(var(s') / var(s))                   (eq. 2)
///   complexity C_ca = M(s') / M(s)                             (eq. 3)
/// with s' the first difference and population variances (features/window_descriptors.hpp), and
/// the linear correlation of each pair of axes (x,y), (x,z), (y,z) of the cell     (eq. 4, np.corrcoef).
/// Each is averaged over the cells of an arm (our choice, not a sentence of the method, which an
/// earlier version of this comment quoted wrongly: the mean keeps the vector's length independent
/// of the number of cells), giving per arm 3 values of A, M, C and 3 correlations. Arms are
/// concatenated (our choice: the two forearms touch opposite faces of the object, so averaging them
/// would hide a one-sided contact). The full vector of one record is, for arms r = 0..R-1,
///   [A_r0 A_r1 A_r2 ...] [M_r...] [C_r...] [Corr_r(xy) Corr_r(xz) Corr_r(yz) ...]
/// i.e. part-major, then arm, then axis/pair: 4 parts x R arms x 3 = 12 R values (24 for 2 arms).
///
/// The published descriptor sets (Kaboli 2015, table I) select parts of that vector: the single
/// parts, the inter-hybrids [A|M|C, Corr] and the intra-hybrids [A,M], [A,C], [M,C], [A,M,C]
/// (kSkinDescriptorSets); SelectSkinDescriptors copies the chosen columns.
///
/// Heap-free, no exceptions: host (T = double) and microcontroller (T = float). Batch
/// (ComputeSkinDescriptors over whole channels) and streaming (SkinDescriptorStream over frames)
/// call the same function on the same samples, so they agree bit for bit.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "underfoot/core/expected.hpp"
#include "underfoot/features/window_descriptors.hpp"

namespace underfoot::features {

/// Parts of the skin descriptor vector, as bits of a set.
enum SkinPart : std::uint8_t {
  kSkinActivity = 1U << 0U,
  kSkinMobility = 1U << 1U,
  kSkinComplexity = 1U << 2U,
  kSkinCorrelation = 1U << 3U,
};
inline constexpr std::size_t kSkinParts = 4;
inline constexpr std::size_t kSkinValuesPerPartPerArm = 3;  // 3 axes, or the 3 axis pairs
/// Cells a record may have (2 arms x 7 cells in the method; room for larger patches).
inline constexpr std::size_t kMaxSkinCells = 64;

struct SkinDescriptorSet {
  std::string_view name;
  std::uint8_t parts;
};

/// The descriptor sets of Kaboli 2015, table I, in the order the report prints them.
inline constexpr std::array<SkinDescriptorSet, 11> kSkinDescriptorSets = {{
    {"activity", kSkinActivity},
    {"mobility", kSkinMobility},
    {"complexity", kSkinComplexity},
    {"correlation", kSkinCorrelation},
    {"activity+correlation", kSkinActivity | kSkinCorrelation},
    {"mobility+correlation", kSkinMobility | kSkinCorrelation},
    {"complexity+correlation", kSkinComplexity | kSkinCorrelation},
    {"activity+mobility", kSkinActivity | kSkinMobility},
    {"activity+complexity", kSkinActivity | kSkinComplexity},
    {"mobility+complexity", kSkinMobility | kSkinComplexity},
    {"activity+mobility+complexity", kSkinActivity | kSkinMobility | kSkinComplexity},
}};

/// Length of the full vector for `arms` arms.
constexpr std::size_t SkinDescriptorLength(std::size_t arms) { return kSkinParts * arms * kSkinValuesPerPartPerArm; }

/// Length of a selection of `parts` for `arms` arms.
constexpr std::size_t SkinSelectionLength(std::uint8_t parts, std::size_t arms) {
  std::size_t count = 0;
  for (std::size_t p = 0; p < kSkinParts; ++p) count += (parts >> p) & 1U;
  return count * arms * kSkinValuesPerPartPerArm;
}

/// The geometry of a record: arms x cells_per_arm cells, 3 axes each.
struct SkinLayout {
  std::size_t arms = 2;
  std::size_t cells_per_arm = 7;
  [[nodiscard]] constexpr std::size_t Cells() const { return arms * cells_per_arm; }
  [[nodiscard]] constexpr std::size_t Channels() const { return Cells() * 3; }
};

namespace detail {

inline core::Expected<bool> ValidateSkinLayout(const SkinLayout& layout) {
  if (layout.arms < 1) return core::Error{"SkinLayout.arms must be >= 1"};
  if (layout.cells_per_arm < 1) return core::Error{"SkinLayout.cells_per_arm must be >= 1"};
  if (layout.Cells() > kMaxSkinCells) return core::Error{"SkinLayout: arms * cells_per_arm exceeds kMaxSkinCells"};
  return true;
}

}  // namespace detail

/// The full descriptor vector (SkinDescriptorLength(layout.arms) values, layout above) of one
/// record given as one span per channel: channel(cell, axis) = channels[cell * 3 + axis], cells
/// numbered arm-major (cell = arm * cells_per_arm + i). Every channel must hold the same n >= 3
/// samples. Errors: a bad layout, a wrong channel count, unequal or too short channels, a
/// non-finite sample (the message names the descriptor; the caller names the channel), out too
/// small.
template <class T>
core::Expected<std::size_t> ComputeSkinDescriptors(std::span<const std::span<const T>> channels,
                                                   const SkinLayout& layout, std::span<T> out) {
  if (auto ok = detail::ValidateSkinLayout(layout); !ok) return ok.error();
  if (channels.size() != layout.Channels()) return core::Error{"channels must hold arms * cells_per_arm * 3 spans"};
  const std::size_t length = SkinDescriptorLength(layout.arms);
  if (out.size() < length) return core::Error{"out must hold SkinDescriptorLength(arms) values"};
  const std::size_t n = channels[0].size();
  if (n < 3) return core::Error{"a skin record needs at least 3 samples per channel"};
  for (const auto& ch : channels) {
    if (ch.size() != n) return core::Error{"every channel of a skin record must have the same length"};
  }
  constexpr std::array<WindowStat, 3> kHjorth = {WindowStat::kHjorthActivity, WindowStat::kHjorthMobility,
                                                 WindowStat::kHjorthComplexity};
  constexpr std::array<std::array<std::size_t, 2>, 3> kPairs = {{{0, 1}, {0, 2}, {1, 2}}};
  const std::size_t per_part = layout.arms * kSkinValuesPerPartPerArm;
  for (std::size_t i = 0; i < length; ++i) out[i] = T(0);
  for (std::size_t arm = 0; arm < layout.arms; ++arm) {
    // Sums over the arm's cells, then one division: the mean of Kaboli 2015.
    std::array<T, 12> sum{};
    for (std::size_t k = 0; k < layout.cells_per_arm; ++k) {
      const std::size_t cell = arm * layout.cells_per_arm + k;
      for (std::size_t axis = 0; axis < 3; ++axis) {
        std::array<T, 3> h{};
        auto r = ComputeWindowStats<T>(channels[cell * 3 + axis], kHjorth, h);
        if (!r) return r.error();
        for (std::size_t p = 0; p < 3; ++p) sum[p * 3 + axis] += h[p];
      }
      for (std::size_t q = 0; q < 3; ++q) {
        auto r = PearsonCorrelation<T>(channels[cell * 3 + kPairs[q][0]], channels[cell * 3 + kPairs[q][1]]);
        if (!r) return r.error();
        sum[9 + q] += *r;
      }
    }
    const T cells = static_cast<T>(layout.cells_per_arm);
    for (std::size_t p = 0; p < kSkinParts; ++p) {
      for (std::size_t v = 0; v < kSkinValuesPerPartPerArm; ++v) {
        out[p * per_part + arm * kSkinValuesPerPartPerArm + v] = sum[p * 3 + v] / cells;
      }
    }
  }
  return length;
}

/// The same over a channel-major block: channel ch is data[ch * n .. (ch + 1) * n) (the layout of
/// sim::SkinRecording::accel).
template <class T>
core::Expected<std::size_t> ComputeSkinDescriptors(std::span<const T> data, std::size_t n, const SkinLayout& layout,
                                                   std::span<T> out) {
  if (auto ok = detail::ValidateSkinLayout(layout); !ok) return ok.error();
  if (data.size() != layout.Channels() * n) return core::Error{"data must hold arms * cells_per_arm * 3 * n samples"};
  std::array<std::span<const T>, kMaxSkinCells * 3> spans{};
  for (std::size_t ch = 0; ch < layout.Channels(); ++ch) spans[ch] = data.subspan(ch * n, n);
  return ComputeSkinDescriptors<T>(std::span<const std::span<const T>>(spans.data(), layout.Channels()), layout, out);
}

/// Copies the columns of `parts` from a full vector (part order A, M, C, Corr kept) into out;
/// returns SkinSelectionLength(parts, arms).
template <class T>
core::Expected<std::size_t> SelectSkinDescriptors(std::span<const T> full, std::size_t arms, std::uint8_t parts,
                                                  std::span<T> out) {
  if (full.size() != SkinDescriptorLength(arms)) return core::Error{"full must hold SkinDescriptorLength(arms) values"};
  if ((parts & 0x0FU) == 0 || (parts & ~0x0FU) != 0)
    return core::Error{"parts must be a non-empty set of SkinPart bits"};
  const std::size_t per_part = arms * kSkinValuesPerPartPerArm;
  if (out.size() < SkinSelectionLength(parts, arms)) return core::Error{"out must hold SkinSelectionLength values"};
  std::size_t o = 0;
  for (std::size_t p = 0; p < kSkinParts; ++p) {
    if (((parts >> p) & 1U) == 0) continue;
    for (std::size_t v = 0; v < per_part; ++v) out[o++] = full[p * per_part + v];
  }
  return o;
}

/// Streaming form: frames of Channels() values (cell-major, then axis, as the batch channels)
/// cut into windows of window_length samples every hop samples; at each completed window the full
/// descriptor vector of exactly the samples a batch slice would hold. Heap-free: 2 * kMaxLen
/// samples per channel live in the object (double, 14 cells, 250 samples: 168 KB).
/// SkinDescriptorStream's layout and windows.
struct SkinDescriptorStreamConfig {
  SkinLayout layout;
  std::size_t window_length = 0;  ///< samples per window, >= 3
  std::size_t hop = 0;            ///< samples between window starts, >= 1
};

template <class T, std::size_t kMaxCells, std::size_t kMaxLen>
class SkinDescriptorStream {
  static_assert(kMaxCells >= 1 && kMaxCells <= kMaxSkinCells, "SkinDescriptorStream: kMaxCells out of range");

 public:
  static core::Expected<SkinDescriptorStream> Make(const SkinDescriptorStreamConfig& config) {
    const SkinLayout& layout = config.layout;
    const std::size_t window_length = config.window_length, hop = config.hop;
    if (auto ok = detail::ValidateSkinLayout(layout); !ok) return ok.error();
    if (layout.Cells() > kMaxCells) return core::Error{"SkinLayout: more cells than the stream's kMaxCells"};
    if (window_length < 3) return core::Error{"window_length must be >= 3 samples"};
    auto m = MultiWindowStream<T, kMaxCells * 3, kMaxLen>::Make(
        {.channels = layout.Channels(), .window_length = window_length, .hop = hop});
    if (!m) return m.error();
    SkinDescriptorStream s;
    s.layout_ = layout;
    s.windows_ = *m;
    s.made_ = true;
    return s;
  }

  /// Appends one frame; when it completes a window, computes the descriptors (then Descriptors()
  /// holds them) and returns true. Errors: a wrong frame size, a non-finite sample in the window.
  core::Expected<bool> Step(std::span<const T> frame) {
    if (!made_) return core::Error{"SkinDescriptorStream: made by the default constructor, not by Make()"};
    if (frame.size() != layout_.Channels()) return core::Error{"frame must hold arms * cells_per_arm * 3 values"};
    if (!windows_.Step(frame)) return false;
    std::array<std::span<const T>, kMaxCells * 3> spans{};
    for (std::size_t ch = 0; ch < layout_.Channels(); ++ch) spans[ch] = windows_.Window(ch);
    auto r = ComputeSkinDescriptors<T>(std::span<const std::span<const T>>(spans.data(), layout_.Channels()), layout_,
                                       std::span<T>(out_.data(), out_.size()));
    if (!r) return r.error();
    return true;
  }

  /// The full vector of the last completed window.
  [[nodiscard]] std::span<const T> Descriptors() const {
    return std::span<const T>(out_.data(), SkinDescriptorLength(layout_.arms));
  }
  [[nodiscard]] const SkinLayout& layout() const { return layout_; }
  [[nodiscard]] std::size_t windows_completed() const { return windows_.windows_completed(); }

  /// An unusable stream (Step refuses every frame) until assigned from Make().
  SkinDescriptorStream() = default;

 private:
  SkinLayout layout_{1, 1};
  MultiWindowStream<T, kMaxCells * 3, kMaxLen> windows_{};
  std::array<T, kSkinParts * kMaxCells * kSkinValuesPerPartPerArm> out_{};
  bool made_ = false;
};

}  // namespace underfoot::features
