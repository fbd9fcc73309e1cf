#include "common/fpga_frame.h"

#include "common/crc32.h"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#endif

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

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define RINS_FRAME_CLMUL 1
// encode_frame with the frame built in four SSE registers and its check word, and the check of a
// frame read (check_frame_words), by carry-less multiplication (Intel, "Fast CRC Computation for
// Generic Polynomials Using PCLMULQDQ", the bit-reflected constants of 0xEDB88320). The registers hold 4 zero bytes and bytes 0..59: the zero
// bytes leave a zero CRC register zero, the initial 0xFFFFFFFF is XORed into bytes 0..3 instead.
// The blocks are folded onto the last one each by its own distance (independent multiplications),
// then the 128 bits are reduced to 64 and by Barrett reduction to 32. x86-64 is little-endian: a
// 32-bit lane holds its bytes in frame order.
#define RINS_CLMUL_TARGET __attribute__((target("pclmul,sse4.1")))
RINS_CLMUL_TARGET inline __m128i fold(__m128i x, __m128i k) {
  return _mm_xor_si128(_mm_clmulepi64_si128(x, k, 0x00), _mm_clmulepi64_si128(x, k, 0x11));
}
// Bytes 4..15 of a and 0..3 of b.
RINS_CLMUL_TARGET inline __m128i join(__m128i a, __m128i b) {
  return _mm_or_si128(_mm_srli_si128(a, 4), _mm_slli_si128(b, 12));
}
// The CRC register after bytes 0..59 held as 4 zero bytes + the 60 bytes in x1..x4 (the initial
// 0xFFFFFFFF already XORed into bytes 0..3), complemented: crc32() of the 60 bytes.
RINS_CLMUL_TARGET inline std::uint32_t crc60_folded(__m128i x1, __m128i x2, __m128i x3, __m128i x4) {
  // x^(D+32), x^(D-32) mod P (reflected, shifted) for the fold distances D = 384, 256, 128 bits.
  const __m128i k384 = _mm_set_epi64x(0x174359406, 0x3db1ecdc);
  const __m128i k256 = _mm_set_epi64x(0x15a546366, 0xf1da05aa);
  const __m128i k128 = _mm_set_epi64x(0x0ccaa009e, 0x1751997d0);
  const __m128i k5k0 = _mm_set_epi64x(0, 0x0163cd6124);
  const __m128i poly = _mm_set_epi64x(0x01f7011641, 0x01db710641);
  const __m128i lo32 = _mm_setr_epi32(~0, 0, ~0, 0);
  __m128i c = _mm_xor_si128(_mm_xor_si128(fold(x1, k384), fold(x2, k256)), _mm_xor_si128(fold(x3, k128), x4));
  __m128i t = _mm_clmulepi64_si128(c, k128, 0x10);
  c = _mm_xor_si128(_mm_srli_si128(c, 8), t);
  t = _mm_srli_si128(c, 4);
  c = _mm_xor_si128(_mm_clmulepi64_si128(_mm_and_si128(c, lo32), k5k0, 0x00), t);
  t = _mm_and_si128(_mm_clmulepi64_si128(_mm_and_si128(c, lo32), poly, 0x10), lo32);
  c = _mm_xor_si128(c, _mm_clmulepi64_si128(t, poly, 0x00));
  return static_cast<std::uint32_t>(~_mm_extract_epi32(c, 1));
}
RINS_CLMUL_TARGET void encode_frame_clmul(const FpgaFrame& f, std::uint8_t out[kFrameBytes]) {
  const auto lane = [](std::uint16_t lo, std::uint16_t hi) {
    return static_cast<int>(lo | (static_cast<std::uint32_t>(hi) << 16));
  };
  const auto i32 = [](std::uint32_t v) { return static_cast<int>(v); };
  const __m128i x1 = _mm_setr_epi32(0, lane(kFrameSync, f.seq) ^ ~0, f.fog_counts[0], f.fog_counts[1]);
  const __m128i x2 = _mm_setr_epi32(f.fog_counts[2], lane(f.fog_status[0], f.fog_status[1]),
                                    lane(f.fog_status[2], f.flags), i32(f.piga_count[0]));
  const __m128i x3 = _mm_setr_epi32(i32(f.piga_count[1]), i32(f.piga_count[2]), i32(f.enc_outer), i32(f.enc_inner));
  const __m128i x4 = _mm_setr_epi32(lane(f.enc_outer_age_us, f.enc_inner_age_us), i32(f.time_us), 0, f.seq_tail);
  const int check = static_cast<int>(crc60_folded(x1, x2, x3, x4));
  // The bytes: each 16 of the output from two neighbouring registers, 4 bytes apart (x1 without the
  // XORed initial value).
  const __m128i y1 = _mm_xor_si128(x1, _mm_setr_epi32(0, ~0, 0, 0));
  __m128i* o = reinterpret_cast<__m128i*>(out);
  _mm_storeu_si128(o + 0, join(y1, x2));
  _mm_storeu_si128(o + 1, join(x2, x3));
  _mm_storeu_si128(o + 2, join(x3, x4));
  _mm_storeu_si128(o + 3, _mm_insert_epi32(_mm_srli_si128(x4, 4), check, 3));
}
// crc32() of a frame's checked bytes 0..59 (words 0..29 in memory: x86-64 is little-endian), from
// the four 16-byte blocks at offsets 0, 16, 32, 48 (loads the window copy's stores forward to),
// shifted into the fold's layout (4 zero bytes + bytes 0..59).
RINS_CLMUL_TARGET std::uint32_t frame_crc_clmul(const std::uint16_t w[kFrameWords]) {
  const __m128i* p = reinterpret_cast<const __m128i*>(w);
  const __m128i l0 = _mm_loadu_si128(p), l1 = _mm_loadu_si128(p + 1), l2 = _mm_loadu_si128(p + 2),
                l3 = _mm_loadu_si128(p + 3);
  const __m128i x1 = _mm_xor_si128(_mm_slli_si128(l0, 4), _mm_setr_epi32(0, ~0, 0, 0));
  return crc60_folded(x1, _mm_alignr_epi8(l1, l0, 12), _mm_alignr_epi8(l2, l1, 12), _mm_alignr_epi8(l3, l2, 12));
}
const bool kHaveClmul = [] {
  __builtin_cpu_init();
  return __builtin_cpu_supports("pclmul") && __builtin_cpu_supports("sse4.1");
}();
#endif

}  // namespace

void encode_frame(const FpgaFrame& f, std::uint8_t out[kFrameBytes]) {
#if defined(RINS_FRAME_CLMUL)
  if (kHaveClmul) return encode_frame_clmul(f, out);
#endif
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
  put32(out + 52, 0u);
  put16(out + 56, f.seq_tail);
  put16(out + 58, 0u);
  // The check word over the 30 words the EMIF window gives: crc32_words16 equals crc32() of these
  // bytes (slicing-by-8 on the host; only the emulator and the emulated FPGA encode).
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
#if defined(RINS_FRAME_CLMUL)
  if (kHaveClmul) return w32(w + 30) != frame_crc_clmul(w) ? FrameDecode::kBadCheck : FrameDecode::kOk;
#endif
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
