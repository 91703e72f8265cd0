// libFuzzer target: the heap-free stream framing of src/core/include/underfoot/core/sample_frames.hpp
// (SampleFrameDecoder, EncodeSampleFrame, Crc32Table, SequenceTracker, LineAssembler),
// docs/fuzzing.md.
//
// Input: bytes 0-1 seed the chunk sizes; byte 2 is the configuration (bits 0-1: line limit 1, 8,
// 64 or 200 bytes; bits 2-3: largest chunk 1, 7, 64 or 512 bytes; bit 4: Reset (a disconnect)
// between some chunks of the second decoder and line assembler); the rest is the byte stream.
// Checked (any violation aborts):
//  - Crc32Table::Of equals a bitwise CRC-32 written from the definition; Update continues a CRC.
//  - The decoder, fed in chunks, finds exactly the frames a direct reading of the format finds
//    (at each byte: a complete valid frame starts here -> take it, else drop the byte), with the
//    same bad-header, bad-checksum, discarded and pending counts; after every Push
//    bytes == frame_bytes + discarded_bytes + Pending(); each decoded frame re-encodes with
//    EncodeSampleFrame to exactly the bytes it was decoded from.
//  - With Resets in between, the identity still holds and frames still re-encode to their bytes.
//  - SequenceTracker: after every Offer, accepted_rows + missed_rows == (Expected() - first
//    accepted sequence) mod 2^32, and each verdict means what it says; fed the decoded frames and,
//    separately, (sequence, rows) records read from the stream.
//  - LineAssembler: the lines and counters are those of splitting the stream at '\n' (a piece
//    longer than the limit is discarded whole and counted, '\n' included); no line exceeds the
//    limit or holds a '\n'; Flush hands on the unterminated rest; with Resets the counts still add up.
#include <algorithm>
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "underfoot/core/random.hpp"
#include "underfoot/core/sample_frames.hpp"

namespace {

using namespace underfoot;
using core::SampleFrame;
using Bytes = std::span<const std::uint8_t>;

// ---- CRC-32 from its definition: reflected polynomial 0xEDB88320, init and final xor ~0.
std::uint32_t BitwiseCrc32(Bytes bytes) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (const std::uint8_t b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c & 1U) != 0 ? (c >> 1) ^ 0xEDB88320U : c >> 1;
  }
  return ~c;
}

// Chunk sizes from the seed: 1..max_chunk.
class Chunker {
 public:
  Chunker(std::uint64_t seed, std::size_t max_chunk) : rng_(seed), max_(max_chunk) {}
  std::size_t Next() { return 1 + rng_.UniformIndex(max_); }
  bool Coin(std::size_t one_in) { return rng_.UniformIndex(one_in) == 0; }

 private:
  core::SplitMix64 rng_;
  std::size_t max_;
};

// ---- The format read directly (the table in sample_frames.hpp).
struct FrameAt {
  std::size_t offset, size;
  bool operator==(const FrameAt&) const = default;
};

struct ReferenceDecode {
  std::vector<FrameAt> frames;
  std::uint64_t discarded = 0, bad_headers = 0, bad_checksums = 0;
  std::size_t pending = 0;
};

ReferenceDecode DecodeDirectly(Bytes s) {
  ReferenceDecode r;
  const std::size_t n = s.size();
  std::size_t p = 0;
  while (p < n) {
    const std::size_t left = n - p;
    if (s[p] != core::kFrameSync0) {
      ++r.discarded, ++p;
      continue;
    }
    if (left < 2) break;
    if (s[p + 1] != core::kFrameSync1) {
      ++r.discarded, ++p;
      continue;
    }
    if (left < 5) break;
    const std::size_t channels = s[p + 3], payload = s[p + 4];
    const bool header_ok = s[p + 2] == core::kFrameTypeInt16Rows && channels >= 1 &&
                           channels <= core::kMaxFrameChannels && payload >= 2 * channels &&
                           payload <= core::kMaxFramePayload && payload % (2 * channels) == 0;
    if (!header_ok) {
      ++r.bad_headers, ++r.discarded, ++p;
      continue;
    }
    const std::size_t total = core::kFrameHeaderBytes + payload + core::kFrameCrcBytes;
    if (left < total) break;
    std::uint32_t stored = 0;
    for (std::size_t b = 0; b < 4; ++b)
      stored |= static_cast<std::uint32_t>(s[p + core::kFrameHeaderBytes + payload + b]) << (8 * b);
    if (BitwiseCrc32(s.subspan(p + 2, core::kFrameHeaderBytes - 2 + payload)) != stored) {
      ++r.bad_checksums, ++r.discarded, ++p;
      continue;
    }
    r.frames.push_back({p, total});
    p += total;
  }
  r.pending = n - p;
  return r;
}

// Checks a decoded frame against the stream bytes it came from and returns where it was.
FrameAt CheckFrame(const SampleFrame& f, const core::SampleFrameDecoder& decoder, Bytes stream) {
  const auto& c = decoder.counters();
  const std::size_t total = core::kFrameHeaderBytes + f.payload.size() + core::kFrameCrcBytes;
  UNDERFOOT_FUZZ_CHECK(f.channels >= 1 && f.channels <= core::kMaxFrameChannels);
  UNDERFOOT_FUZZ_CHECK(f.rows >= 1 && f.payload.size() == 2U * f.rows * f.channels);
  UNDERFOOT_FUZZ_CHECK(f.payload.size() <= core::kMaxFramePayload);
  // Bytes leave the decoder in stream order, so the frame starts after every byte counted so far.
  UNDERFOOT_FUZZ_CHECK(c.frame_bytes >= total);
  const std::uint64_t start = c.discarded_bytes + c.frame_bytes - total;
  UNDERFOOT_FUZZ_CHECK(start + total <= stream.size());
  std::vector<std::int16_t> samples;
  for (std::size_t r = 0; r < f.rows; ++r) {
    for (std::size_t ch = 0; ch < f.channels; ++ch) samples.push_back(f.Sample(r, ch));
  }
  std::array<std::uint8_t, core::kMaxFrameBytes> encoded{};
  UNDERFOOT_FUZZ_CHECK(core::EncodeSampleFrame(f.sequence, f.channels, samples, encoded) == total);
  for (std::size_t i = 0; i < total; ++i) UNDERFOOT_FUZZ_CHECK(encoded[i] == stream[start + i]);
  return {static_cast<std::size_t>(start), total};
}

void CheckIdentity(const core::SampleFrameDecoder& d) {
  const auto& c = d.counters();
  UNDERFOOT_FUZZ_CHECK(c.bytes == c.frame_bytes + c.discarded_bytes + d.Pending());
  UNDERFOOT_FUZZ_CHECK(d.Pending() <= core::kMaxFrameBytes);
}

// ---- SequenceTracker
class TrackerCheck {
 public:
  void Offer(std::uint32_t sequence, std::uint32_t rows) {
    const auto before = tracker_.counters();
    const std::uint32_t expected = tracker_.Expected();
    const core::SequenceVerdict v = tracker_.Offer(sequence, rows);
    const auto& after = tracker_.counters();
    const bool accepted = v == core::SequenceVerdict::kInOrder || v == core::SequenceVerdict::kGap;
    if (!started_) {
      UNDERFOOT_FUZZ_CHECK(v == core::SequenceVerdict::kInOrder);
      started_ = true;
      first_ = sequence;
    }
    if (accepted) {
      UNDERFOOT_FUZZ_CHECK(tracker_.Expected() == static_cast<std::uint32_t>(sequence + rows));
      UNDERFOOT_FUZZ_CHECK(after.accepted_rows == before.accepted_rows + rows);
      UNDERFOOT_FUZZ_CHECK(after.repeated == before.repeated && after.late == before.late);
    } else {
      UNDERFOOT_FUZZ_CHECK(tracker_.Expected() == expected);
      UNDERFOOT_FUZZ_CHECK(after.accepted_rows == before.accepted_rows && after.missed_rows == before.missed_rows);
      UNDERFOOT_FUZZ_CHECK(after.gaps == before.gaps);
      // Behind the expected number: a forward distance of 2^31 or more.
      UNDERFOOT_FUZZ_CHECK(static_cast<std::uint32_t>(sequence - expected) >= 0x80000000U);
    }
    switch (v) {
      case core::SequenceVerdict::kInOrder:
        UNDERFOOT_FUZZ_CHECK(sequence == first_ || sequence == expected);
        UNDERFOOT_FUZZ_CHECK(after.missed_rows == before.missed_rows && after.gaps == before.gaps);
        break;
      case core::SequenceVerdict::kGap: {
        const std::uint32_t ahead = sequence - expected;
        UNDERFOOT_FUZZ_CHECK(ahead > 0 && ahead < 0x80000000U);
        UNDERFOOT_FUZZ_CHECK(tracker_.Missed() == ahead);
        UNDERFOOT_FUZZ_CHECK(after.missed_rows == before.missed_rows + ahead && after.gaps == before.gaps + 1);
        break;
      }
      case core::SequenceVerdict::kRepeated:
        UNDERFOOT_FUZZ_CHECK(sequence == last_start_);
        UNDERFOOT_FUZZ_CHECK(after.repeated == before.repeated + 1 && after.late == before.late);
        break;
      case core::SequenceVerdict::kLate:
        UNDERFOOT_FUZZ_CHECK(sequence != last_start_);
        UNDERFOOT_FUZZ_CHECK(after.late == before.late + 1 && after.repeated == before.repeated);
        break;
    }
    if (accepted) last_start_ = sequence;
    // The identity of SequenceCounters, modulo 2^32.
    UNDERFOOT_FUZZ_CHECK(static_cast<std::uint32_t>(after.accepted_rows + after.missed_rows) ==
                         static_cast<std::uint32_t>(tracker_.Expected() - first_));
  }

 private:
  core::SequenceTracker tracker_;
  bool started_ = false;
  std::uint32_t first_ = 0, last_start_ = 0;
};

// ---- LineAssembler against splitting at '\n'.
struct ReferenceLines {
  std::vector<std::string> lines;
  core::LineCounters counters;
  std::string rest;  // the unterminated piece at the end
};

ReferenceLines SplitDirectly(std::string_view s, std::size_t limit) {
  ReferenceLines r;
  r.counters.bytes = s.size();
  std::size_t pos = 0;
  for (;;) {
    const std::size_t nl = s.find('\n', pos);
    if (nl == std::string_view::npos) break;
    std::string_view piece = s.substr(pos, nl - pos);
    if (piece.size() > limit) {
      ++r.counters.overlong_lines;
      r.counters.overlong_bytes += piece.size() + 1;
    } else {
      if (!piece.empty() && piece.back() == '\r') piece.remove_suffix(1);
      r.lines.emplace_back(piece);
      ++r.counters.lines;
    }
    pos = nl + 1;
  }
  r.rest = std::string(s.substr(pos));
  if (r.rest.size() > limit) {  // being discarded: counted when the limit was passed
    ++r.counters.overlong_lines;
    r.counters.overlong_bytes += r.rest.size();
  }
  return r;
}

bool SameCounters(const core::LineCounters& a, const core::LineCounters& b) {
  return a.bytes == b.bytes && a.lines == b.lines && a.overlong_lines == b.overlong_lines &&
         a.overlong_bytes == b.overlong_bytes && a.cut_lines == b.cut_lines;
}

template <std::size_t kLimit>
void CheckLines(Bytes stream, std::uint64_t seed, std::size_t max_chunk, bool resets) {
  const std::string_view text(reinterpret_cast<const char*>(stream.data()), stream.size());
  const ReferenceLines expected = SplitDirectly(text, kLimit);
  {
    core::LineAssembler<kLimit> a;
    std::vector<std::string> lines;
    const auto on_line = [&](std::string_view line) {
      UNDERFOOT_FUZZ_CHECK(line.size() <= kLimit && line.find('\n') == std::string_view::npos);
      lines.emplace_back(line);
    };
    Chunker chunks(seed, max_chunk);
    for (std::size_t pos = 0; pos < stream.size();) {
      const std::size_t n = std::min(chunks.Next(), stream.size() - pos);
      a.Push(stream.subspan(pos, n), on_line);
      pos += n;
      UNDERFOOT_FUZZ_CHECK(a.Pending() <= kLimit);
    }
    UNDERFOOT_FUZZ_CHECK(lines == expected.lines);
    UNDERFOOT_FUZZ_CHECK(SameCounters(a.counters(), expected.counters));
    const bool pending_line = !expected.rest.empty() && expected.rest.size() <= kLimit;
    UNDERFOOT_FUZZ_CHECK(a.Pending() == (pending_line ? expected.rest.size() : 0));
    std::string flushed;
    const bool had = a.Flush([&](std::string_view line) { flushed = line; });
    UNDERFOOT_FUZZ_CHECK(had == pending_line);
    if (had) {
      std::string_view want = expected.rest;
      if (want.back() == '\r') want.remove_suffix(1);
      UNDERFOOT_FUZZ_CHECK(flushed == want);
    }
    UNDERFOOT_FUZZ_CHECK(a.Pending() == 0);
  }
  if (resets) {
    core::LineAssembler<kLimit> a;
    std::uint64_t line_bytes = 0, resets_done = 0, dropped = 0;
    const auto on_line = [&](std::string_view line) {
      UNDERFOOT_FUZZ_CHECK(line.size() <= kLimit && line.find('\n') == std::string_view::npos);
      line_bytes += line.size();
    };
    Chunker chunks(seed ^ 0x5eedU, max_chunk);
    for (std::size_t pos = 0; pos < stream.size();) {
      const std::size_t n = std::min(chunks.Next(), stream.size() - pos);
      a.Push(stream.subspan(pos, n), on_line);
      pos += n;
      UNDERFOOT_FUZZ_CHECK(a.Pending() <= kLimit);
      if (chunks.Coin(4)) {
        dropped += a.Pending();
        a.Reset();
        ++resets_done;
        UNDERFOOT_FUZZ_CHECK(a.Pending() == 0);
      }
    }
    const auto& c = a.counters();
    UNDERFOOT_FUZZ_CHECK(c.bytes == stream.size());
    UNDERFOOT_FUZZ_CHECK(c.cut_lines <= resets_done);
    UNDERFOOT_FUZZ_CHECK(c.overlong_bytes >= c.overlong_lines * (kLimit + 1));
    // Every byte is in a handed-on line (its text, its '\n' and perhaps a '\r' removed), an
    // overlong line, the pending buffer, or a partial line dropped by a Reset.
    UNDERFOOT_FUZZ_CHECK(c.bytes >= c.overlong_bytes + a.Pending() + dropped);
    const std::uint64_t in_lines = c.bytes - c.overlong_bytes - a.Pending() - dropped;
    UNDERFOOT_FUZZ_CHECK(in_lines >= line_bytes + c.lines && in_lines <= line_bytes + 2 * c.lines);
  }
}

void CheckFrames(Bytes stream, std::uint64_t seed, std::size_t max_chunk, bool resets) {
  // The CRC: table-driven == bitwise, and Update continues a CRC over a split.
  const std::uint32_t crc = core::Crc32Table::Of(stream);
  UNDERFOOT_FUZZ_CHECK(crc == BitwiseCrc32(stream));
  const std::size_t cut = static_cast<std::size_t>(seed % (stream.size() + 1));
  UNDERFOOT_FUZZ_CHECK(core::Crc32Table::Update(core::Crc32Table::Of(stream.first(cut)), stream.subspan(cut)) == crc);

  const ReferenceDecode expected = DecodeDirectly(stream);
  TrackerCheck from_frames;
  {
    core::SampleFrameDecoder d;
    std::vector<FrameAt> found;
    Chunker chunks(seed, max_chunk);
    for (std::size_t pos = 0; pos < stream.size();) {
      const std::size_t n = std::min(chunks.Next(), stream.size() - pos);
      d.Push(stream.subspan(pos, n), [&](const SampleFrame& f) {
        found.push_back(CheckFrame(f, d, stream));
        from_frames.Offer(f.sequence, f.rows);
      });
      pos += n;
      CheckIdentity(d);
    }
    const auto& c = d.counters();
    UNDERFOOT_FUZZ_CHECK(found == expected.frames);
    UNDERFOOT_FUZZ_CHECK(c.bytes == stream.size() && c.frames == found.size());
    UNDERFOOT_FUZZ_CHECK(c.discarded_bytes == expected.discarded && d.Pending() == expected.pending);
    UNDERFOOT_FUZZ_CHECK(c.bad_headers == expected.bad_headers && c.bad_checksums == expected.bad_checksums);
    UNDERFOOT_FUZZ_CHECK(c.cut_frames == 0);
    d.Reset();
    CheckIdentity(d);
    UNDERFOOT_FUZZ_CHECK(d.Pending() == 0 && d.counters().cut_frames == (expected.pending > 0 ? 1U : 0U));
  }
  if (resets) {
    core::SampleFrameDecoder d;
    std::uint64_t resets_done = 0;
    Chunker chunks(seed ^ 0xd15cU, max_chunk);
    for (std::size_t pos = 0; pos < stream.size();) {
      const std::size_t n = std::min(chunks.Next(), stream.size() - pos);
      d.Push(stream.subspan(pos, n), [&](const SampleFrame& f) { (void)CheckFrame(f, d, stream); });
      pos += n;
      CheckIdentity(d);
      if (chunks.Coin(3)) {
        d.Reset();
        ++resets_done;
        CheckIdentity(d);
        UNDERFOOT_FUZZ_CHECK(d.Pending() == 0);
      }
    }
    UNDERFOOT_FUZZ_CHECK(d.counters().bytes == stream.size() && d.counters().cut_frames <= resets_done);
  }
  // The tracker on arbitrary (sequence, rows) records: 4 bytes little-endian, then 1 byte of rows.
  TrackerCheck from_records;
  for (std::size_t p = 0; p + 5 <= stream.size(); p += 5) {
    std::uint32_t seq = 0;
    for (std::size_t b = 0; b < 4; ++b) seq |= static_cast<std::uint32_t>(stream[p + b]) << (8 * b);
    // Mostly small rows; 0xFF stands for a huge jump so that wrapping is reached.
    const std::uint32_t rows = stream[p + 4] == 0xFF ? 0x7FFFFFFFU : stream[p + 4];
    from_records.Offer(seq, rows);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 3) return 0;
  const std::uint64_t seed = data[0] | (static_cast<std::uint64_t>(data[1]) << 8);
  const unsigned config = data[2];
  static constexpr std::array<std::size_t, 4> kMaxChunk = {1, 7, 64, 512};
  const std::size_t max_chunk = kMaxChunk[(config >> 2) & 3U];
  const bool resets = (config & 0x10U) != 0;
  const Bytes stream(data + 3, size - 3);
  CheckFrames(stream, seed, max_chunk, resets);
  switch (config & 3U) {
    case 0:
      CheckLines<1>(stream, seed, max_chunk, resets);
      break;
    case 1:
      CheckLines<8>(stream, seed, max_chunk, resets);
      break;
    case 2:
      CheckLines<64>(stream, seed, max_chunk, resets);
      break;
    default:
      CheckLines<200>(stream, seed, max_chunk, resets);
      break;
  }
  return 0;
}
