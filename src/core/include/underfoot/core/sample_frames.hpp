#pragma once
/// Byte-stream framing for live sensor samples, heap-free (docs/stream.md, "Binary framing").
///
/// A frame carries consecutive rows of int16 samples with the sequence number of its first row and
/// a CRC-32, so a receiver on a noisy serial line can resynchronise after garbage, drop damaged
/// frames and count exactly how many samples it missed:
///
///   offset  size  field
///   0       2     sync bytes 0xA5 0x5A
///   2       1     payload type: 0x01 = rows of little-endian int16 samples
///   3       1     channels per row C, 1..kMaxFrameChannels
///   4       1     payload length L in bytes, a multiple of 2*C, 2*C..kMaxFramePayload
///   5       4     sequence number of the first row, little-endian uint32 (counts rows, wraps)
///   9       L     payload: L / (2*C) rows of C int16 values
///   9+L     4     CRC-32 (IEEE, as zlib) of bytes 2 .. 8+L, little-endian
///
/// The decoder keeps at most one frame of bytes. A header that cannot be valid or a checksum that
/// does not match drops only the first sync byte and rescans from the next byte, so a valid frame
/// that follows (or hides inside) a damaged one is never lost. Every byte pushed ends up in exactly
/// one of: a valid frame, the discarded count, or the pending buffer (a test checks the identity).
///
/// Also here: the text-line assembler (bounded line length, overlong lines discarded and counted)
/// and the sequence tracker (gaps, repeated and late rows), shared by the text and binary protocols.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace underfoot::core {

namespace detail {
constexpr std::array<std::uint32_t, 256> MakeCrc32Table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1U) ? (0xEDB88320U ^ (c >> 1)) : (c >> 1);
    t[i] = c;
  }
  return t;
}
inline constexpr std::array<std::uint32_t, 256> kCrc32Table = MakeCrc32Table();
}  // namespace detail

/// CRC-32, IEEE 802.3 polynomial (reflected 0xEDB88320), initial value and final xor 0xFFFFFFFF: the
/// checksum of zlib and PNG. Check value Crc32Table::Of("123456789") = 0xCBF43926.
struct Crc32Table {
  /// Continues a CRC over more bytes (start from 0).
  static constexpr std::uint32_t Update(std::uint32_t crc, std::span<const std::uint8_t> bytes) {
    crc = ~crc;
    for (const std::uint8_t b : bytes) crc = detail::kCrc32Table[(crc ^ b) & 0xFFU] ^ (crc >> 8);
    return ~crc;
  }
  static constexpr std::uint32_t Of(std::span<const std::uint8_t> bytes) { return Update(0U, bytes); }
};

inline constexpr std::uint8_t kFrameSync0 = 0xA5;
inline constexpr std::uint8_t kFrameSync1 = 0x5A;
inline constexpr std::uint8_t kFrameTypeInt16Rows = 0x01;
inline constexpr std::size_t kFrameHeaderBytes = 9;
inline constexpr std::size_t kFrameCrcBytes = 4;
inline constexpr std::size_t kMaxFrameChannels = 16;
inline constexpr std::size_t kMaxFramePayload = 240;
inline constexpr std::size_t kMaxFrameBytes = kFrameHeaderBytes + kMaxFramePayload + kFrameCrcBytes;

/// A decoded frame; valid until the next Push.
struct SampleFrame {
  std::uint32_t sequence = 0;
  std::uint8_t channels = 0;
  std::uint16_t rows = 0;
  std::span<const std::uint8_t> payload;
  [[nodiscard]] constexpr std::int16_t Sample(std::size_t row, std::size_t channel) const {
    const std::size_t i = 2 * (row * channels + channel);
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(payload[i] | (payload[i + 1] << 8)));
  }
};

/// Writes one frame of `rows` rows of `channels` samples (row-major in `samples`) into `out`;
/// returns the frame's size, or 0 if the arguments do not fit the format or `out` is too small.
constexpr std::size_t EncodeSampleFrame(std::uint32_t sequence, std::size_t channels,
                                        std::span<const std::int16_t> samples, std::span<std::uint8_t> out) {
  if (channels == 0 || channels > kMaxFrameChannels || samples.empty() || samples.size() % channels != 0) return 0;
  const std::size_t payload = 2 * samples.size();
  if (payload > kMaxFramePayload) return 0;
  const std::size_t total = kFrameHeaderBytes + payload + kFrameCrcBytes;
  if (out.size() < total) return 0;
  out[0] = kFrameSync0;
  out[1] = kFrameSync1;
  out[2] = kFrameTypeInt16Rows;
  out[3] = static_cast<std::uint8_t>(channels);
  out[4] = static_cast<std::uint8_t>(payload);
  for (int b = 0; b < 4; ++b) out[5 + b] = static_cast<std::uint8_t>(sequence >> (8 * b));
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const auto v = static_cast<std::uint16_t>(samples[i]);
    out[kFrameHeaderBytes + 2 * i] = static_cast<std::uint8_t>(v & 0xFFU);
    out[kFrameHeaderBytes + 2 * i + 1] = static_cast<std::uint8_t>(v >> 8);
  }
  const std::uint32_t crc = Crc32Table::Of(out.subspan(2, kFrameHeaderBytes - 2 + payload));
  for (int b = 0; b < 4; ++b) out[kFrameHeaderBytes + payload + b] = static_cast<std::uint8_t>(crc >> (8 * b));
  return total;
}

/// Counters of a SampleFrameDecoder. bytes == frame_bytes + discarded_bytes + Pending() always.
struct SampleFrameCounters {
  std::uint64_t bytes = 0;            ///< bytes pushed
  std::uint64_t frames = 0;           ///< valid frames decoded
  std::uint64_t frame_bytes = 0;      ///< bytes inside valid frames
  std::uint64_t discarded_bytes = 0;  ///< bytes that belong to no valid frame (garbage, damage, cut-off)
  std::uint64_t bad_headers = 0;      ///< sync found but type, channels or length impossible
  std::uint64_t bad_checksums = 0;    ///< complete frame whose CRC-32 does not match
  std::uint64_t cut_frames = 0;       ///< partial frame dropped by Reset (a disconnect)
};

/// Finds frames in a byte stream (format above); one frame of buffer, no allocation.
class SampleFrameDecoder {
 public:
  /// Feeds bytes; calls on_frame(const SampleFrame&) for every valid frame, in order.
  template <class OnFrame>
  constexpr void Push(std::span<const std::uint8_t> bytes, OnFrame&& on_frame) {
    counters_.bytes += bytes.size();
    for (const std::uint8_t b : bytes) {
      buffer_[size_++] = b;
      Scan(on_frame);
    }
  }

  /// Drops a partial frame (the link went away); its bytes count as discarded.
  constexpr void Reset() {
    if (size_ > 0) ++counters_.cut_frames;
    counters_.discarded_bytes += size_;
    size_ = 0;
  }

  [[nodiscard]] constexpr std::size_t Pending() const { return size_; }
  [[nodiscard]] constexpr const SampleFrameCounters& counters() const { return counters_; }

 private:
  // Removes the first n buffered bytes.
  constexpr void Consume(std::size_t n) {
    for (std::size_t i = n; i < size_; ++i) buffer_[i - n] = buffer_[i];
    size_ -= n;
  }
  // Drops the first n buffered bytes as discarded.
  constexpr void Drop(std::size_t n) {
    counters_.discarded_bytes += n;
    Consume(n);
  }

  // Consumes what the buffer holds: leading bytes that cannot start a frame, complete frames, and
  // (after a bad header or checksum) the first sync byte, then rescans. Stops when more bytes are
  // needed.
  template <class OnFrame>
  constexpr void Scan(OnFrame& on_frame) {
    while (size_ > 0) {
      if (buffer_[0] != kFrameSync0) {
        std::size_t skip = 1;
        while (skip < size_ && buffer_[skip] != kFrameSync0) ++skip;
        Drop(skip);
        continue;
      }
      if (size_ < 2) return;
      if (buffer_[1] != kFrameSync1) {
        Drop(1);
        continue;
      }
      if (size_ < 5) return;
      const std::size_t channels = buffer_[3];
      const std::size_t payload = buffer_[4];
      if (buffer_[2] != kFrameTypeInt16Rows || channels == 0 || channels > kMaxFrameChannels || payload == 0 ||
          payload > kMaxFramePayload || payload % (2 * channels) != 0) {
        ++counters_.bad_headers;
        Drop(1);
        continue;
      }
      const std::size_t total = kFrameHeaderBytes + payload + kFrameCrcBytes;
      if (size_ < total) return;
      std::uint32_t stored = 0;
      for (int b = 0; b < 4; ++b)
        stored |= static_cast<std::uint32_t>(buffer_[kFrameHeaderBytes + payload + b]) << (8 * b);
      const std::span<const std::uint8_t> covered(buffer_.data() + 2, kFrameHeaderBytes - 2 + payload);
      if (Crc32Table::Of(covered) != stored) {
        ++counters_.bad_checksums;
        Drop(1);
        continue;
      }
      SampleFrame f;
      for (int b = 0; b < 4; ++b) f.sequence |= static_cast<std::uint32_t>(buffer_[5 + b]) << (8 * b);
      f.channels = static_cast<std::uint8_t>(channels);
      f.rows = static_cast<std::uint16_t>(payload / (2 * channels));
      f.payload = std::span<const std::uint8_t>(buffer_.data() + kFrameHeaderBytes, payload);
      ++counters_.frames;
      counters_.frame_bytes += total;
      on_frame(static_cast<const SampleFrame&>(f));
      Consume(total);  // bytes after it remain when it was found by a rescan
    }
  }

  std::array<std::uint8_t, kMaxFrameBytes> buffer_{};
  std::size_t size_ = 0;
  SampleFrameCounters counters_{};
};

/// What the sequence tracker decided about a frame or line of rows.
enum class SequenceVerdict : std::uint8_t {
  kInOrder,   ///< the next expected rows (or the first rows seen)
  kGap,       ///< rows were missed before these; Missed() says how many
  kRepeated,  ///< the same sequence number as the previous accepted rows: dropped
  kLate,      ///< older than expected (out of order): dropped
};

/// Counters of a SequenceTracker. After any stream, accepted_rows + missed_rows == span of the
/// sequence numbers seen (last accepted end - first accepted start), exactly.
struct SequenceCounters {
  std::uint64_t accepted_rows = 0;
  std::uint64_t missed_rows = 0;
  std::uint64_t gaps = 0;
  std::uint64_t repeated = 0;  ///< frames or lines
  std::uint64_t late = 0;      ///< frames or lines
};

/// Follows the sequence numbers of incoming rows (uint32, wrapping). A jump forward of less than
/// 2^31 is a gap; anything else is behind the expected number: repeated if it equals the previous
/// accepted start, late otherwise.
class SequenceTracker {
 public:
  constexpr SequenceVerdict Offer(std::uint32_t sequence, std::uint32_t rows) {
    if (!started_) {
      started_ = true;
      return Accept(sequence, rows, 0);
    }
    const std::uint32_t ahead = sequence - expected_;  // wraps
    if (ahead == 0) return Accept(sequence, rows, 0);
    if (ahead < 0x80000000U) {
      ++counters_.gaps;
      return Accept(sequence, rows, ahead);
    }
    if (sequence == last_start_) {
      ++counters_.repeated;
      return SequenceVerdict::kRepeated;
    }
    ++counters_.late;
    return SequenceVerdict::kLate;
  }
  /// Rows missed before the rows of the last kGap verdict.
  [[nodiscard]] constexpr std::uint32_t Missed() const { return missed_; }
  /// The sequence number expected next.
  [[nodiscard]] constexpr std::uint32_t Expected() const { return expected_; }
  [[nodiscard]] constexpr const SequenceCounters& counters() const { return counters_; }

 private:
  constexpr SequenceVerdict Accept(std::uint32_t sequence, std::uint32_t rows, std::uint32_t missed) {
    missed_ = missed;
    counters_.missed_rows += missed;
    counters_.accepted_rows += rows;
    last_start_ = sequence;
    expected_ = sequence + rows;
    return missed ? SequenceVerdict::kGap : SequenceVerdict::kInOrder;
  }

  bool started_ = false;
  std::uint32_t expected_ = 0;
  std::uint32_t last_start_ = 0;
  std::uint32_t missed_ = 0;
  SequenceCounters counters_{};
};

/// Counters of a LineAssembler.
struct LineCounters {
  std::uint64_t bytes = 0;
  std::uint64_t lines = 0;           ///< complete lines handed on (overlong ones excluded)
  std::uint64_t overlong_lines = 0;  ///< lines longer than the limit: discarded up to their '\n'
  std::uint64_t overlong_bytes = 0;  ///< their bytes, '\n' included
  std::uint64_t cut_lines = 0;       ///< partial line dropped by Reset (a disconnect)
};

/// Splits a byte stream into lines at '\n' (a trailing '\r' is removed), at most kMaxLine bytes
/// each; a longer line is discarded whole, up to and including its '\n', and counted.
template <std::size_t kMaxLine>
class LineAssembler {
 public:
  /// Calls on_line(std::string_view) for each complete line.
  template <class OnLine>
  constexpr void Push(std::span<const std::uint8_t> bytes, OnLine&& on_line) {
    counters_.bytes += bytes.size();
    for (const std::uint8_t b : bytes) {
      if (overlong_) {
        ++counters_.overlong_bytes;
        if (b == '\n') overlong_ = false;
        continue;
      }
      if (b == '\n') {
        std::size_t n = size_;
        if (n > 0 && buffer_[n - 1] == '\r') --n;
        ++counters_.lines;
        size_ = 0;
        on_line(std::string_view(buffer_.data(), n));
        continue;
      }
      if (size_ == kMaxLine) {
        ++counters_.overlong_lines;
        counters_.overlong_bytes += size_ + 1;
        size_ = 0;
        overlong_ = true;
        continue;
      }
      buffer_[size_++] = static_cast<char>(b);
    }
  }
  /// Drops a partial line (the link went away) and counts it.
  constexpr void Reset() {
    if (size_ > 0 || overlong_) ++counters_.cut_lines;
    size_ = 0;
    overlong_ = false;
  }
  /// Hands on a final line without '\n' (end of a file); returns whether there was one.
  template <class OnLine>
  constexpr bool Flush(OnLine&& on_line) {
    if (overlong_ || size_ == 0) {
      overlong_ = false;
      return false;
    }
    std::size_t n = size_;
    if (buffer_[n - 1] == '\r') --n;
    ++counters_.lines;
    size_ = 0;
    on_line(std::string_view(buffer_.data(), n));
    return true;
  }
  [[nodiscard]] constexpr std::size_t Pending() const { return size_; }
  [[nodiscard]] constexpr const LineCounters& counters() const { return counters_; }

 private:
  std::array<char, kMaxLine> buffer_{};
  std::size_t size_ = 0;
  bool overlong_ = false;
  LineCounters counters_{};
};

}  // namespace underfoot::core
