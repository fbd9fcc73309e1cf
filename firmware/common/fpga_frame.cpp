#include "common/fpga_frame.h"

#include "common/crc32.h"

namespace rins {
namespace {

void put16(std::uint8_t* p, std::uint16_t v) {
  p[0] = static_cast<std::uint8_t>(v & 0xFFu);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
void put32(std::uint8_t* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFu);
}
std::uint16_t get16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>(p[0] | (static_cast<unsigned>(p[1]) << 8));
}
std::uint32_t get32(const std::uint8_t* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
// Two's complement reinterpretation without implementation-defined conversion.
std::int32_t to_i32(std::uint32_t v) {
  return (v & 0x80000000u) ? -static_cast<std::int32_t>(~v) - 1 : static_cast<std::int32_t>(v);
}
std::uint32_t from_i32(std::int32_t v) { return static_cast<std::uint32_t>(v); }

std::uint32_t w32(const std::uint16_t* w) { return w[0] | (static_cast<std::uint32_t>(w[1]) << 16); }

}  // namespace

void encode_frame(const FpgaFrame& f, std::uint8_t out[kFrameBytes]) {
  for (std::size_t i = 0; i < kFrameBytes; ++i) out[i] = 0;
  put16(out + 0, kFrameSync);
  put16(out + 2, f.seq);
  for (int i = 0; i < 3; ++i) put32(out + 4 + 4 * i, from_i32(f.fog_counts[i]));
  for (int i = 0; i < 3; ++i) put16(out + 16 + 2 * i, f.fog_status[i]);
  put16(out + 22, f.flags);
  for (int i = 0; i < 3; ++i) put32(out + 24 + 4 * i, f.piga_count[i]);
  put32(out + 36, f.enc_outer);
  put32(out + 40, f.enc_inner);
  put16(out + 44, f.enc_outer_age_us);
  put16(out + 46, f.enc_inner_age_us);
  put32(out + 48, f.time_us);
  put16(out + 56, f.seq_tail);
  // The check word over the 30 words the EMIF window gives: crc32_words16 equals crc32() of these
  // bytes (slicing-by-8 on the host: about the byte loop's instruction count, but a shorter
  // dependency chain, ~40 % less time per frame; only the emulator and the emulated FPGA encode).
  std::uint16_t w[kFrameCheckedBytes / 2];
  for (std::size_t i = 0; i < kFrameCheckedBytes / 2; ++i) w[i] = get16(out + 2 * i);
  put32(out + 60, crc32_words16(w, kFrameCheckedBytes / 2));
}

void parse_frame(const std::uint8_t in[kFrameBytes], FpgaFrame* f) {
  f->seq = get16(in + 2);
  for (int i = 0; i < 3; ++i) f->fog_counts[i] = to_i32(get32(in + 4 + 4 * i));
  for (int i = 0; i < 3; ++i) f->fog_status[i] = get16(in + 16 + 2 * i);
  f->flags = get16(in + 22);
  for (int i = 0; i < 3; ++i) f->piga_count[i] = get32(in + 24 + 4 * i);
  f->enc_outer = get32(in + 36);
  f->enc_inner = get32(in + 40);
  f->enc_outer_age_us = get16(in + 44);
  f->enc_inner_age_us = get16(in + 46);
  f->time_us = get32(in + 48);
  f->seq_tail = get16(in + 56);
}

FrameDecode decode_frame(const std::uint8_t in[kFrameBytes], FpgaFrame* f) {
  parse_frame(in, f);
  if (get16(in + 0) != kFrameSync) return FrameDecode::kBadSync;
  // A read that straddles an FPGA update mixes two samples: head and tail sequence differ (and the
  // check word fails too). Report it as torn so the reader can re-read instead of dropping it.
  if (f->seq != f->seq_tail) return FrameDecode::kTorn;
  if (get32(in + 60) != crc32(in, kFrameCheckedBytes)) return FrameDecode::kBadCheck;
  return FrameDecode::kOk;
}

namespace {
// CRC-32 of the sync word's two bytes (0x5A, 0xA5), bit by bit at compile time: the check word's
// CRC continues from it once the sync word has been compared.
constexpr std::uint32_t crc_of_sync() {
  std::uint32_t c = 0xFFFFFFFFu;
  const std::uint8_t b[2] = {static_cast<std::uint8_t>(kFrameSync & 0xFFu), static_cast<std::uint8_t>(kFrameSync >> 8)};
  for (int i = 0; i < 2; ++i) {
    c ^= b[i];
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
  }
  return c ^ 0xFFFFFFFFu;
}
constexpr std::uint32_t kCrcOfSync = crc_of_sync();
constexpr std::size_t kCheckedWords = kFrameCheckedBytes / 2;
static_assert(kCheckedWords == 30, "crc32_words16_update<29> covers words 1..29");
}  // namespace

FrameDecode check_frame_words(const std::uint16_t w[kFrameWords]) {
  if (w[0] != kFrameSync) return FrameDecode::kBadSync;
  if (w[1] != w[28]) return FrameDecode::kTorn;  // seq != seq_tail
  if (w32(w + 30) != crc32_words16_update<kCheckedWords - 1>(kCrcOfSync, w + 1)) return FrameDecode::kBadCheck;
  return FrameDecode::kOk;
}

void parse_frame_words(const std::uint16_t w[kFrameWords], FpgaFrame* f) {
  f->seq = w[1];
  for (int i = 0; i < 3; ++i) f->fog_counts[i] = to_i32(w32(w + 2 + 2 * i));
  for (int i = 0; i < 3; ++i) f->fog_status[i] = w[8 + i];
  f->flags = w[11];
  for (int i = 0; i < 3; ++i) f->piga_count[i] = w32(w + 12 + 2 * i);
  f->enc_outer = w32(w + 18);
  f->enc_inner = w32(w + 20);
  f->enc_outer_age_us = w[22];
  f->enc_inner_age_us = w[23];
  f->time_us = w32(w + 24);
  f->seq_tail = w[28];
}

FrameDecode decode_frame_words(const std::uint16_t w[kFrameWords], FpgaFrame* f) {
  parse_frame_words(w, f);
  return check_frame_words(w);
}

}  // namespace rins
