#include "common/fpga_frame.h"

#include <gtest/gtest.h>

#include <random>

#include "common/crc32.h"

namespace {

rins::FpgaFrame sample_frame() {
  rins::FpgaFrame f{};
  f.seq = 0xFFFEu;
  f.fog_counts[0] = -2147483647 - 1;  // INT32_MIN survives the round trip
  f.fog_counts[1] = 123456;
  f.fog_counts[2] = -1;
  f.fog_status[0] = 1;
  f.fog_status[1] = 1;
  f.fog_status[2] = 3;
  f.flags = rins::kFlagEncoderStale;
  f.piga_count[0] = 0x00FFFFFFu;
  f.piga_count[1] = 0;
  f.piga_count[2] = 0x00123456u;
  f.enc_outer = 0x40000000u;  // a quarter turn
  f.enc_inner = 0xFFFFFFFFu;
  f.enc_outer_age_us = 120;
  f.enc_inner_age_us = 65535;
  f.time_us = 0xDEADBEEFu;
  f.seq_tail = f.seq;
  return f;
}

void expect_same_fields(const rins::FpgaFrame& g, const rins::FpgaFrame& f) {
  EXPECT_EQ(g.seq, f.seq);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(g.fog_counts[i], f.fog_counts[i]);
    EXPECT_EQ(g.fog_status[i], f.fog_status[i]);
    EXPECT_EQ(g.piga_count[i], f.piga_count[i]);
  }
  EXPECT_EQ(g.flags, f.flags);
  EXPECT_EQ(g.enc_outer, f.enc_outer);
  EXPECT_EQ(g.enc_inner, f.enc_inner);
  EXPECT_EQ(g.enc_outer_age_us, f.enc_outer_age_us);
  EXPECT_EQ(g.enc_inner_age_us, f.enc_inner_age_us);
  EXPECT_EQ(g.time_us, f.time_us);
  EXPECT_EQ(g.seq_tail, f.seq_tail);
}

TEST(FpgaFrame, RoundTripAndLayout) {
  const rins::FpgaFrame f = sample_frame();
  std::uint8_t b[rins::kFrameBytes];
  rins::encode_frame(f, b);
  EXPECT_EQ(b[0], 0x5A);  // sync 0xA55A little-endian
  EXPECT_EQ(b[1], 0xA5);
  EXPECT_EQ(b[2], 0xFE);  // seq low byte
  EXPECT_EQ(b[4], 0x00);  // INT32_MIN = 0x80000000
  EXPECT_EQ(b[7], 0x80);
  rins::FpgaFrame g{};
  ASSERT_EQ(rins::decode_frame(b, &g), rins::FrameDecode::kOk);
  expect_same_fields(g, f);
}

// The check word (PCLMULQDQ on x86-64 hosts) is crc32() of bytes 0..59, the reserved bytes are zero,
// whatever was in the buffer before.
TEST(FpgaFrame, CheckWordIsCrc32OfTheFirst60BytesOnRandomFrames) {
  std::mt19937_64 r(17);
  for (int n = 0; n < 20000; ++n) {
    rins::FpgaFrame f{};
    f.seq = static_cast<std::uint16_t>(r());
    for (int i = 0; i < 3; ++i) {
      f.fog_counts[i] = static_cast<std::int32_t>(static_cast<std::uint32_t>(r()));
      f.fog_status[i] = static_cast<std::uint16_t>(r());
      f.piga_count[i] = static_cast<std::uint32_t>(r());
    }
    f.flags = static_cast<std::uint16_t>(r());
    f.enc_outer = static_cast<std::uint32_t>(r());
    f.enc_inner = static_cast<std::uint32_t>(r());
    f.enc_outer_age_us = static_cast<std::uint16_t>(r());
    f.enc_inner_age_us = static_cast<std::uint16_t>(r());
    f.time_us = static_cast<std::uint32_t>(r());
    f.seq_tail = (n % 2) ? f.seq : static_cast<std::uint16_t>(r());
    std::uint8_t b[rins::kFrameBytes];
    for (auto& x : b) x = static_cast<std::uint8_t>(r());
    rins::encode_frame(f, b);
    const std::uint32_t check = b[60] | (b[61] << 8) | (b[62] << 16) | (static_cast<std::uint32_t>(b[63]) << 24);
    ASSERT_EQ(check, rins::crc32(b, rins::kFrameCheckedBytes)) << "frame " << n;
    for (int i : {52, 53, 54, 55, 58, 59}) ASSERT_EQ(b[i], 0) << "byte " << i;
    rins::FpgaFrame g{};
    ASSERT_EQ(rins::decode_frame(b, &g), f.seq == f.seq_tail ? rins::FrameDecode::kOk : rins::FrameDecode::kTorn);
    expect_same_fields(g, f);
  }
}

TEST(FpgaFrame, EverySingleBitFlipIsDetected) {
  std::uint8_t b[rins::kFrameBytes];
  rins::encode_frame(sample_frame(), b);
  for (std::size_t bit = 0; bit < 8 * rins::kFrameBytes; ++bit) {
    std::uint8_t c[rins::kFrameBytes];
    for (std::size_t i = 0; i < rins::kFrameBytes; ++i) c[i] = b[i];
    c[bit / 8] = static_cast<std::uint8_t>(c[bit / 8] ^ (1u << (bit % 8)));
    rins::FpgaFrame g{};
    EXPECT_NE(rins::decode_frame(c, &g), rins::FrameDecode::kOk) << "bit " << bit;
  }
}

TEST(FpgaFrame, TornReadIsReportedAsTorn) {
  rins::FpgaFrame older = sample_frame();
  rins::FpgaFrame newer = older;
  newer.seq = static_cast<std::uint16_t>(older.seq + 1);
  newer.seq_tail = newer.seq;
  std::uint8_t a[rins::kFrameBytes], n[rins::kFrameBytes], mixed[rins::kFrameBytes];
  rins::encode_frame(older, a);
  rins::encode_frame(newer, n);
  // The DSP read the first half after the FPGA had already written the new sample.
  for (std::size_t i = 0; i < rins::kFrameBytes; ++i) mixed[i] = i < 32 ? n[i] : a[i];
  rins::FpgaFrame g{};
  EXPECT_EQ(rins::decode_frame(mixed, &g), rins::FrameDecode::kTorn);
  mixed[0] = 0;
  EXPECT_EQ(rins::decode_frame(mixed, &g), rins::FrameDecode::kBadSync);
}

// decode_frame_words on the window's words == decode_frame on the bytes: result and every field.
void expect_word_decode_as_bytes(const std::uint8_t b[rins::kFrameBytes]) {
  std::uint16_t w[rins::kFrameWords];
  for (std::size_t i = 0; i < rins::kFrameWords; ++i) w[i] = static_cast<std::uint16_t>(b[2 * i] | (b[2 * i + 1] << 8));
  rins::FpgaFrame g{}, h{};
  ASSERT_EQ(rins::decode_frame_words(w, &h), rins::decode_frame(b, &g));
  expect_same_fields(h, g);
}

TEST(FpgaFrame, WordDecodeMatchesByteDecodeOnIntactAndDamagedFrames) {
  std::uint8_t b[rins::kFrameBytes];
  rins::encode_frame(sample_frame(), b);
  expect_word_decode_as_bytes(b);
  for (std::size_t bit = 0; bit < 8 * rins::kFrameBytes; ++bit) {  // bad sync, torn, bad check
    std::uint8_t c[rins::kFrameBytes];
    for (std::size_t i = 0; i < rins::kFrameBytes; ++i) c[i] = b[i];
    c[bit / 8] = static_cast<std::uint8_t>(c[bit / 8] ^ (1u << (bit % 8)));
    expect_word_decode_as_bytes(c);
  }
}

// check_frame_words on random windows (sync and seq_tail intact): kOk exactly when the check word is
// crc32() of the 60 bytes the words hold, kBadCheck otherwise (half the windows get a check word
// with one random bit flipped).
TEST(FpgaFrame, WordCheckIsCrc32OfTheWindowOnRandomWords) {
  std::mt19937_64 r(29);
  for (int n = 0; n < 20000; ++n) {
    std::uint16_t w[rins::kFrameWords];
    for (auto& x : w) x = static_cast<std::uint16_t>(r());
    w[0] = rins::kFrameSync;
    w[28] = w[1];
    std::uint8_t b[rins::kFrameCheckedBytes];
    for (std::size_t i = 0; i < rins::kFrameCheckedBytes / 2; ++i) {
      b[2 * i] = static_cast<std::uint8_t>(w[i] & 0xFFu);
      b[2 * i + 1] = static_cast<std::uint8_t>(w[i] >> 8);
    }
    std::uint32_t c = rins::crc32(b, rins::kFrameCheckedBytes);
    const bool flip = (n % 2) != 0;
    if (flip) c ^= 1u << (r() % 32);
    w[30] = static_cast<std::uint16_t>(c & 0xFFFFu);
    w[31] = static_cast<std::uint16_t>(c >> 16);
    ASSERT_EQ(rins::check_frame_words(w), flip ? rins::FrameDecode::kBadCheck : rins::FrameDecode::kOk) << "window " << n;
  }
}

}  // namespace
