#include "common/crc32.h"

#include <cstring>

namespace rins {
namespace {

// Slicing-by-8 tables (8 KiB in ROM): T[0] is the classic byte table, T[k][i] advances T[k-1][i] by
// one more zero byte. Same results as the byte-at-a-time loop, ~4x faster (the emulator computes a
// check word per 4 kHz frame and a CRC per recording block).
struct Crc32Tables {
  std::uint32_t t[8][256];
  constexpr Crc32Tables() : t() {
    for (std::uint32_t i = 0; i < 256u; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (0xEDB88320u ^ (c >> 1)) : (c >> 1);
      t[0][i] = c;
    }
    for (int k = 1; k < 8; ++k)
      for (std::uint32_t i = 0; i < 256u; ++i) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  }
};
constexpr Crc32Tables kTables{};

inline std::uint32_t load32le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

// One slicing-by-8 step: c over the 8 bytes of lo (little-endian) and hi.
inline std::uint32_t step8(const std::uint32_t (&T)[8][256], std::uint32_t c, std::uint32_t lo, std::uint32_t hi) {
  lo ^= c;
  return T[7][lo & 0xFFu] ^ T[6][(lo >> 8) & 0xFFu] ^ T[5][(lo >> 16) & 0xFFu] ^ T[4][lo >> 24] ^
         T[3][hi & 0xFFu] ^ T[2][(hi >> 8) & 0xFFu] ^ T[1][(hi >> 16) & 0xFFu] ^ T[0][hi >> 24];
}

// w[0] | w[1] << 16: one (unaligned) load where the byte order allows it.
inline std::uint32_t pair_le(const std::uint16_t* w) {
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  std::uint32_t v;
  std::memcpy(&v, w, sizeof v);
  return v;
#else
  return w[0] | (static_cast<std::uint32_t>(w[1]) << 16);
#endif
}

// One slicing-by-4 step over the 4 bytes of c (the state xor the data).
inline std::uint32_t step4(const std::uint32_t* t0, const std::uint32_t* t1, const std::uint32_t* t2,
                           const std::uint32_t* t3, std::uint32_t c) {
  return t3[c & 0xFFu] ^ t2[(c >> 8) & 0xFFu] ^ t1[(c >> 16) & 0xFFu] ^ t0[c >> 24];
}

// The odd last word (i == n - 1), byte by byte.
inline std::uint32_t tail_word(const std::uint32_t* t0, std::uint32_t c, const std::uint16_t* w, std::size_t i,
                               std::size_t n) {
  if (i >= n) return c;
  c = t0[(c ^ w[i]) & 0xFFu] ^ (c >> 8);
  return t0[(c ^ (w[i] >> 8)) & 0xFFu] ^ (c >> 8);
}

}  // namespace

std::uint32_t crc32_words16_slice4(const std::uint16_t* w, std::size_t n) {
  const std::uint32_t* t0 = kTables.t[0];
  const std::uint32_t* t1 = kTables.t[1];
  const std::uint32_t* t2 = kTables.t[2];
  const std::uint32_t* t3 = kTables.t[3];
  std::uint32_t c = 0xFFFFFFFFu;
  std::size_t i = 0;
  for (; i + 2u <= n; i += 2u) c = step4(t0, t1, t2, t3, c ^ pair_le(w + i));
  return tail_word(t0, c, w, i, n) ^ 0xFFFFFFFFu;
}

template <std::size_t N>
std::uint32_t crc32_words16_update(std::uint32_t crc, const std::uint16_t* w) {
  const std::uint32_t* t0 = kTables.t[0];
  const std::uint32_t* t1 = kTables.t[1];
  const std::uint32_t* t2 = kTables.t[2];
  const std::uint32_t* t3 = kTables.t[3];
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
#pragma GCC unroll 32
  for (std::size_t i = 0; i + 2u <= N; i += 2u) c = step4(t0, t1, t2, t3, c ^ pair_le(w + i));
  return tail_word(t0, c, w, N & ~static_cast<std::size_t>(1), N) ^ 0xFFFFFFFFu;
}
template std::uint32_t crc32_words16_update<29>(std::uint32_t crc, const std::uint16_t* words);

std::uint32_t crc32_words16_slice8(const std::uint16_t* w, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  std::size_t i = 0;
  for (; i + 4u <= n; i += 4u) c = step8(kTables.t, c, pair_le(w + i), pair_le(w + i + 2));
  if (i + 2u <= n) {  // the last pair
    const std::uint32_t(&T)[8][256] = kTables.t;
    c = step4(T[0], T[1], T[2], T[3], c ^ pair_le(w + i));
    i += 2u;
  }
  return tail_word(kTables.t[0], c, w, i, n) ^ 0xFFFFFFFFu;
}

std::uint32_t crc32_update(std::uint32_t crc, const void* data, std::size_t len) {
  const unsigned char* p = static_cast<const unsigned char*>(data);
  const std::uint32_t(&T)[8][256] = kTables.t;
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  while (len >= 8u) {
    c = step8(T, c, load32le(p), load32le(p + 4));
    p += 8;
    len -= 8u;
  }
  for (std::size_t i = 0; i < len; ++i) c = T[0][(c ^ p[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

}  // namespace rins
