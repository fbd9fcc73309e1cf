// Framing: exact byte layout, CRC check, streaming decode in arbitrary chunks, resync after garbage,
// truncation, corrupted bytes and oversize lengths; every loss is counted.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "common/crc32.h"
#include "link/frame.h"

using namespace rins::link;

namespace {
std::vector<std::uint8_t> make(std::uint8_t id, std::uint16_t seq, std::size_t len, std::uint8_t fill) {
  std::vector<std::uint8_t> p(len);
  for (std::size_t i = 0; i < len; ++i) p[i] = static_cast<std::uint8_t>(fill + i);
  FrameHeader h;
  h.msg_id = id;
  h.seq = seq;
  std::vector<std::uint8_t> out(kMaxFrame);
  const std::size_t n = encode_frame(h, p.data(), len, out.data(), out.size());
  out.resize(n);
  return out;
}
struct Got {
  std::uint8_t id;
  std::uint16_t seq;
  std::vector<std::uint8_t> payload;
};
std::vector<Got> decode_all(FrameDecoder& d, const std::vector<std::uint8_t>& bytes, std::size_t chunk) {
  std::vector<Got> got;
  for (std::size_t off = 0; off < bytes.size(); off += chunk) {
    const std::uint8_t* p = bytes.data() + off;
    std::size_t n = std::min(chunk, bytes.size() - off);
    for (;;) {
      Frame f;
      bool ok = false;
      const std::size_t used = d.feed(p, n, &f, &ok);
      p += used;
      n -= used;
      if (ok) {
        got.push_back({f.hdr.msg_id, f.hdr.seq, std::vector<std::uint8_t>(f.payload, f.payload + f.hdr.len)});
      } else if (n == 0) {
        break;
      }
    }
  }
  return got;
}
}  // namespace

TEST(Frame, ByteLayout) {
  const std::uint8_t payload[3] = {0x11, 0x22, 0x33};
  FrameHeader h;
  h.msg_id = 0x81;
  h.payload_ver = 2;
  h.flags = kFlagResponse;
  h.seq = 0x1234;
  std::uint8_t out[32];
  ASSERT_EQ(encode_frame(h, payload, 3, out, sizeof out), 17u);
  const std::uint8_t expect_hdr[10] = {0xA5, 0x5A, 1, 0x81, 2, 1, 0x34, 0x12, 3, 0};
  for (int i = 0; i < 10; ++i) EXPECT_EQ(out[i], expect_hdr[i]) << i;
  const std::uint32_t crc = rins::crc32(out + 2, 11);
  EXPECT_EQ(out[13] | (out[14] << 8) | (out[15] << 16) | (static_cast<std::uint32_t>(out[16]) << 24), crc);
  EXPECT_EQ(encode_frame(h, payload, 3, out, 16), 0u);                    // too small
  EXPECT_EQ(encode_frame(h, payload, kMaxPayload + 1, out, 4096), 0u);  // too long
}

TEST(Frame, StreamsInAnyChunkSize) {
  std::vector<std::uint8_t> stream;
  for (int i = 0; i < 20; ++i) {
    auto f = make(static_cast<std::uint8_t>(i), static_cast<std::uint16_t>(1000 + i), (i * 53) % (kMaxPayload + 1), i);
    stream.insert(stream.end(), f.begin(), f.end());
  }
  for (std::size_t chunk : {1u, 2u, 7u, 64u, 1000u, 100000u}) {
    FrameDecoder d;
    auto got = decode_all(d, stream, chunk);
    ASSERT_EQ(got.size(), 20u) << "chunk " << chunk;
    for (int i = 0; i < 20; ++i) {
      EXPECT_EQ(got[i].id, i);
      EXPECT_EQ(got[i].seq, 1000 + i);
      ASSERT_EQ(got[i].payload.size(), static_cast<std::size_t>((i * 53) % (kMaxPayload + 1)));
      for (std::size_t k = 0; k < got[i].payload.size(); ++k)
        ASSERT_EQ(got[i].payload[k], static_cast<std::uint8_t>(i + k));
    }
    EXPECT_EQ(d.stats().crc_errors, 0u);
    EXPECT_EQ(d.stats().discarded_bytes, 0u);
  }
}

TEST(Frame, ResyncsAfterGarbageAndCorruption) {
  std::mt19937 rng(3);
  std::vector<std::uint8_t> stream;
  std::vector<int> expected;
  // garbage including fake sync bytes, a frame, a corrupted frame, a truncated frame, a frame
  for (int i = 0; i < 50; ++i) stream.push_back(static_cast<std::uint8_t>(rng()));
  stream.push_back(0xA5);
  stream.push_back(0x5A);  // fake sync, then a good frame must still be found
  auto a = make(1, 1, 40, 0);
  stream.insert(stream.end(), a.begin(), a.end());
  expected.push_back(1);
  auto b = make(2, 2, 100, 0);
  b[30] ^= 0x04;  // payload bit flip -> CRC error, dropped
  stream.insert(stream.end(), b.begin(), b.end());
  auto c = make(3, 3, 200, 0);
  stream.insert(stream.end(), c.begin(), c.begin() + 50);  // truncated
  auto e = make(4, 4, 5, 0);
  stream.insert(stream.end(), e.begin(), e.end());
  expected.push_back(4);
  auto g = make(5, 5, 0, 0);
  g[8] = 0xFF;
  g[9] = 0xFF;  // length 65535 > max
  stream.insert(stream.end(), g.begin(), g.end());
  auto h = make(6, 6, 1024, 9);
  stream.insert(stream.end(), h.begin(), h.end());
  expected.push_back(6);
  for (std::size_t chunk : {1u, 13u, 4096u}) {
    FrameDecoder d;
    auto got = decode_all(d, stream, chunk);
    ASSERT_EQ(got.size(), expected.size()) << "chunk " << chunk;
    for (std::size_t i = 0; i < expected.size(); ++i) EXPECT_EQ(got[i].id, expected[i]);
    EXPECT_GE(d.stats().crc_errors, 2u);  // the flipped frame and the truncated one (read past its end)
    EXPECT_GE(d.stats().length_errors, 1u);
    EXPECT_GT(d.stats().discarded_bytes, 50u);
  }
}

TEST(Frame, RandomNoiseNeverYieldsAFrameAndNeverStalls) {
  // 1 MB of noise: a false frame needs sync + CRC-32 match (probability ~2^-48 per position).
  std::mt19937 rng(11);
  std::vector<std::uint8_t> noise(1 << 20);
  for (auto& b : noise) b = static_cast<std::uint8_t>(rng());
  FrameDecoder d;
  auto got = decode_all(d, noise, 4093);
  EXPECT_EQ(got.size(), 0u);
  EXPECT_LE(d.buffered(), kMaxFrame);
  // and the decoder still works afterwards
  auto f = make(9, 9, 10, 1);
  std::vector<std::uint8_t> tail(kMaxFrame, 0);  // flush any partial candidate
  tail.insert(tail.end(), f.begin(), f.end());
  got = decode_all(d, tail, 100);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 9);
}

TEST(Frame, StraySyncOrTruncatedHeaderDoesNotHoldTheNextFrame) {
  // Two stray sync bytes make the next frame's seq bytes the fake header's length (seq 300 -> 300
  // payload bytes); a truncated header claims 1000. The good frame right after either is delivered
  // from the bytes fed so far, without waiting for the fake length to fill.
  std::vector<std::vector<std::uint8_t>> prefixes = {{0xA5, 0x5A}};
  auto t = make(7, 7, 1000, 0);
  prefixes.emplace_back(t.begin(), t.begin() + 10);
  for (const auto& pre : prefixes) {
    for (std::uint16_t seq : {std::uint16_t{1}, std::uint16_t{300}, std::uint16_t{1000}}) {
      std::vector<std::uint8_t> stream = pre;
      auto f = make(1, seq, 0, 0);
      stream.insert(stream.end(), f.begin(), f.end());
      for (std::size_t chunk : {1u, 5u, 4096u}) {
        FrameDecoder d;
        const auto got = decode_all(d, stream, chunk);
        ASSERT_EQ(got.size(), 1u) << "prefix " << pre.size() << " seq " << seq << " chunk " << chunk;
        EXPECT_EQ(got[0].seq, seq);
        EXPECT_EQ(d.stats().false_starts, seq > 3 || pre.size() > 2 ? 1u : 0u) << seq;
        EXPECT_EQ(d.buffered(), 0u);  // nothing left waiting
      }
    }
  }
}

TEST(Frame, LookaheadIsBoundedToItsCandidates) {
  // More complete bad candidates inside a false start than one search checks: the good frame after
  // them is found once the false start's own length is reached (the old rescan), not lost.
  std::vector<std::uint8_t> stream = {0xA5, 0x5A, 0x01, 0x01, 0x01, 0x00, 0x00, 0x00, 0x00, 0x02};  // len 512
  for (int i = 0; i < FrameDecoder::kMaxLookahead + 1; ++i) {
    auto bad = make(2, 2, 3, 0);
    bad[11] ^= 0x01;
    stream.insert(stream.end(), bad.begin(), bad.end());
  }
  auto f = make(3, 3, 4, 0);
  stream.insert(stream.end(), f.begin(), f.end());
  FrameDecoder d;
  EXPECT_EQ(decode_all(d, stream, 4096).size(), 0u);  // held: 5 bad candidates checked first
  std::vector<std::uint8_t> fill(600, 0x00);
  const auto got = decode_all(d, fill, 4096);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].id, 3);
}
