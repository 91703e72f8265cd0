#include "underfoot/core/sample_frames.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string>
#include <vector>

namespace underfoot::core {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes Frame(std::uint32_t seq, std::size_t channels, const std::vector<std::int16_t>& samples) {
  Bytes out(kMaxFrameBytes);
  const std::size_t n = EncodeSampleFrame(seq, channels, samples, out);
  out.resize(n);
  return out;
}

struct Decoded {
  std::uint32_t sequence;
  std::vector<std::int16_t> samples;
  bool operator==(const Decoded&) const = default;
};

std::vector<Decoded> DecodeAll(SampleFrameDecoder& d, const Bytes& bytes, std::size_t chunk = 0) {
  std::vector<Decoded> out;
  const auto on = [&](const SampleFrame& f) {
    Decoded x{f.sequence, {}};
    for (std::size_t r = 0; r < f.rows; ++r)
      for (std::size_t c = 0; c < f.channels; ++c) x.samples.push_back(f.Sample(r, c));
    out.push_back(x);
  };
  if (chunk == 0) chunk = bytes.size();
  for (std::size_t i = 0; i < bytes.size(); i += chunk) {
    d.Push(std::span<const std::uint8_t>(bytes.data() + i, std::min(chunk, bytes.size() - i)), on);
  }
  return out;
}

void ExpectByteIdentity(const SampleFrameDecoder& d) {
  const auto& c = d.counters();
  EXPECT_EQ(c.bytes, c.frame_bytes + c.discarded_bytes + d.Pending());
}

TEST(Crc32Table, CheckValueAndContinuation) {
  const std::string s = "123456789";
  const std::span<const std::uint8_t> b(reinterpret_cast<const std::uint8_t*>(s.data()), s.size());
  EXPECT_EQ(Crc32Table::Of(b), 0xCBF43926U);  // the CRC-32/ISO-HDLC check value (zlib.crc32)
  EXPECT_EQ(Crc32Table::Update(Crc32Table::Of(b.first(4)), b.subspan(4)), 0xCBF43926U);
  static_assert(Crc32Table::Of({}) == 0U);
}

// The layout of docs/stream.md, byte for byte, on a hand-built frame; the CRC is zlib.crc32 of
// bytes 2..12 (python3 -c "import zlib; print(hex(zlib.crc32(bytes([1,2,4,7,0,0,0,0xe8,3,0xff,0xff]))))").
TEST(SampleFrames, EncodesTheDocumentedLayout) {
  const Bytes f = Frame(7, 2, {1000, -1});
  ASSERT_EQ(f.size(), 17U);
  const Bytes head = {0xA5, 0x5A, 0x01, 0x02, 0x04, 0x07, 0x00, 0x00, 0x00, 0xE8, 0x03, 0xFF, 0xFF};
  EXPECT_EQ(Bytes(f.begin(), f.begin() + 13), head);
  const std::uint32_t crc = Crc32Table::Of(std::span<const std::uint8_t>(f.data() + 2, 11));
  EXPECT_EQ(crc, 0x567E2375U);
  EXPECT_EQ(f[13] | (f[14] << 8) | (f[15] << 16) | (static_cast<std::uint32_t>(f[16]) << 24), crc);
}

TEST(SampleFrames, EncodeRefusesWhatTheFormatCannotHold) {
  Bytes out(kMaxFrameBytes);
  EXPECT_EQ(EncodeSampleFrame(0, 0, std::vector<std::int16_t>{1}, out), 0U);                         // no channels
  EXPECT_EQ(EncodeSampleFrame(0, 2, std::vector<std::int16_t>{1, 2, 3}, out), 0U);                   // partial row
  EXPECT_EQ(EncodeSampleFrame(0, 1, std::vector<std::int16_t>(kMaxFramePayload / 2 + 1), out), 0U);  // too long
  EXPECT_EQ(EncodeSampleFrame(0, 17, std::vector<std::int16_t>(17), out), 0U);  // too many channels
  Bytes small(10);
  EXPECT_EQ(EncodeSampleFrame(0, 1, std::vector<std::int16_t>{1}, small), 0U);
}

TEST(SampleFrames, RoundTripInAnyChunking) {
  Bytes stream;
  std::vector<Decoded> sent;
  for (std::uint32_t k = 0; k < 50; ++k) {
    std::vector<std::int16_t> s;
    for (std::uint32_t i = 0; i < 2 * (1 + k % 8); ++i) s.push_back(static_cast<std::int16_t>(k * 100 - i * 7 - 3000));
    const auto f = Frame(k * 8, 2, s);
    stream.insert(stream.end(), f.begin(), f.end());
    sent.push_back({k * 8, s});
  }
  for (const std::size_t chunk : {std::size_t{1}, std::size_t{3}, std::size_t{17}, std::size_t{0}}) {
    SampleFrameDecoder d;
    EXPECT_EQ(DecodeAll(d, stream, chunk), sent) << "chunk " << chunk;
    EXPECT_EQ(d.counters().frames, 50U);
    EXPECT_EQ(d.counters().discarded_bytes, 0U);
    ExpectByteIdentity(d);
  }
}

TEST(SampleFrames, ResynchronisesAfterGarbageAndDamage) {
  const auto a = Frame(0, 2, {1, 2}), b = Frame(1, 2, {3, 4}), c = Frame(2, 2, {5, 6});
  Bytes stream = {0x00, 0xA5, 0xA5, 0x13, 0x5A};  // garbage, including lone sync bytes
  stream.insert(stream.end(), a.begin(), a.end());
  Bytes damaged = b;
  damaged[10] ^= 0x40;  // a payload bit: checksum mismatch
  stream.insert(stream.end(), damaged.begin(), damaged.end());
  stream.insert(stream.end(), c.begin(), c.end());
  SampleFrameDecoder d;
  const auto got = DecodeAll(d, stream, 1);
  ASSERT_EQ(got.size(), 2U);
  EXPECT_EQ(got[0].sequence, 0U);
  EXPECT_EQ(got[1].sequence, 2U);
  EXPECT_EQ(d.counters().bad_checksums, 1U);
  EXPECT_EQ(d.counters().discarded_bytes, 5U + b.size());
  ExpectByteIdentity(d);
}

// A frame whose length byte is damaged to a larger value swallows the next frame while the decoder
// waits for its end; the checksum fails and the rescan must still find the swallowed frame.
TEST(SampleFrames, FindsAFrameHiddenInsideADamagedOne) {
  auto a = Frame(0, 1, {10});
  const auto b = Frame(1, 1, {11});
  a[4] = 40;  // claims 40 payload bytes
  Bytes stream(a);
  stream.insert(stream.end(), b.begin(), b.end());
  Bytes tail(60, 0x00);  // enough bytes to complete the false frame
  stream.insert(stream.end(), tail.begin(), tail.end());
  SampleFrameDecoder d;
  const auto got = DecodeAll(d, stream, 1);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].sequence, 1U);
  EXPECT_EQ(got[0].samples, std::vector<std::int16_t>{11});
  EXPECT_EQ(d.counters().bad_checksums, 1U);
  ExpectByteIdentity(d);
}

TEST(SampleFrames, RefusesImpossibleHeaders) {
  for (const Bytes& head :
       {Bytes{0xA5, 0x5A, 0x02, 1, 2}, Bytes{0xA5, 0x5A, 0x01, 0, 2}, Bytes{0xA5, 0x5A, 0x01, 17, 34},
        Bytes{0xA5, 0x5A, 0x01, 2, 6}, Bytes{0xA5, 0x5A, 0x01, 1, 0}, Bytes{0xA5, 0x5A, 0x01, 1, 242}}) {
    SampleFrameDecoder d;
    DecodeAll(d, head);
    EXPECT_EQ(d.counters().bad_headers, 1U);
    ExpectByteIdentity(d);
  }
}

TEST(SampleFrames, ResetDropsAPartialFrame) {
  const auto a = Frame(0, 2, {1, 2});
  SampleFrameDecoder d;
  DecodeAll(d, Bytes(a.begin(), a.begin() + 9));
  EXPECT_EQ(d.Pending(), 9U);
  d.Reset();
  EXPECT_EQ(d.counters().cut_frames, 1U);
  EXPECT_EQ(d.Pending(), 0U);
  EXPECT_EQ(DecodeAll(d, a).size(), 1U);
  ExpectByteIdentity(d);
}

// 1 % of the bytes of 2000 frames replaced by different values: every intact frame is decoded, no
// damaged one is, and the byte identity holds.
TEST(SampleFrames, RandomDamageLosesOnlyDamagedFrames) {
  std::mt19937 rng(7);
  Bytes stream;
  std::vector<std::size_t> frame_start;
  for (std::uint32_t k = 0; k < 2000; ++k) {
    frame_start.push_back(stream.size());
    const auto f = Frame(k, 2, {static_cast<std::int16_t>(k % 1024), static_cast<std::int16_t>((k * 7) % 1024)});
    stream.insert(stream.end(), f.begin(), f.end());
  }
  std::vector<bool> intact(2000, true);
  std::uniform_int_distribution<std::size_t> pos(0, stream.size() - 1);
  std::uniform_int_distribution<int> flip(1, 255);
  for (std::size_t i = 0; i < stream.size() / 100; ++i) {
    const std::size_t p = pos(rng);
    stream[p] ^= static_cast<std::uint8_t>(flip(rng));
    intact[p / 17] = false;  // every frame is 17 bytes
  }
  SampleFrameDecoder d;
  const auto got = DecodeAll(d, stream, 5);
  std::vector<std::uint32_t> expected;
  for (std::uint32_t k = 0; k < 2000; ++k)
    if (intact[k]) expected.push_back(k);
  std::vector<std::uint32_t> seqs;
  for (const auto& g : got) seqs.push_back(g.sequence);
  EXPECT_EQ(seqs, expected);
  ExpectByteIdentity(d);
}

TEST(SequenceTracker, Verdicts) {
  SequenceTracker t;
  EXPECT_EQ(t.Offer(100, 8), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.Offer(108, 8), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.Offer(108, 8), SequenceVerdict::kRepeated);
  EXPECT_EQ(t.Offer(140, 8), SequenceVerdict::kGap);
  EXPECT_EQ(t.Missed(), 24U);
  EXPECT_EQ(t.Offer(124, 8), SequenceVerdict::kLate);
  EXPECT_EQ(t.Offer(148, 2), SequenceVerdict::kInOrder);
  const auto& c = t.counters();
  EXPECT_EQ(c.accepted_rows, 26U);
  EXPECT_EQ(c.missed_rows, 24U);
  EXPECT_EQ(c.accepted_rows + c.missed_rows, 150U - 100U);
  EXPECT_EQ(c.gaps, 1U);
  EXPECT_EQ(c.repeated, 1U);
  EXPECT_EQ(c.late, 1U);
}

TEST(SequenceTracker, WrapsAround) {
  SequenceTracker t;
  EXPECT_EQ(t.Offer(0xFFFFFFF8U, 8), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.Offer(0, 8), SequenceVerdict::kInOrder);
  EXPECT_EQ(t.Offer(16, 8), SequenceVerdict::kGap);
  EXPECT_EQ(t.Missed(), 8U);
  EXPECT_EQ(t.Offer(0xFFFFFFF8U, 8), SequenceVerdict::kLate);
}

TEST(LineAssembler, SplitsDiscardsOverlongAndCuts) {
  LineAssembler<8> a;
  std::vector<std::string> got;
  const auto on = [&](std::string_view l) { got.emplace_back(l); };
  const std::string in = "1,2\r\n12345678\n123456789abc\n3,4\npart";
  a.Push(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(in.data()), in.size()), on);
  EXPECT_EQ(got, (std::vector<std::string>{"1,2", "12345678", "3,4"}));
  EXPECT_EQ(a.counters().overlong_lines, 1U);
  EXPECT_EQ(a.counters().overlong_bytes, 13U);
  EXPECT_EQ(a.Pending(), 4U);
  a.Reset();
  EXPECT_EQ(a.counters().cut_lines, 1U);
  const std::string more = "5,6";
  a.Push(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(more.data()), more.size()), on);
  EXPECT_TRUE(a.Flush(on));
  EXPECT_EQ(got.back(), "5,6");
  EXPECT_EQ(a.counters().lines, 4U);
}

}  // namespace
}  // namespace underfoot::core
