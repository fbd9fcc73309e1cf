#include "common/crc32.h"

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

}  // namespace

std::uint32_t crc32_words16(const std::uint16_t* w, std::size_t n) {
  const std::uint32_t(&T)[8][256] = kTables.t;
  std::uint32_t c = 0xFFFFFFFFu;
  std::size_t i = 0;
  for (; i + 4u <= n; i += 4u)
    c = step8(T, c, w[i] | (static_cast<std::uint32_t>(w[i + 1]) << 16),
              w[i + 2] | (static_cast<std::uint32_t>(w[i + 3]) << 16));
  if (i + 2u <= n) {  // slicing-by-4 over one word pair
    c ^= w[i] | (static_cast<std::uint32_t>(w[i + 1]) << 16);
    c = T[3][c & 0xFFu] ^ T[2][(c >> 8) & 0xFFu] ^ T[1][(c >> 16) & 0xFFu] ^ T[0][c >> 24];
    i += 2u;
  }
  if (i < n) {
    c = T[0][(c ^ w[i]) & 0xFFu] ^ (c >> 8);
    c = T[0][(c ^ (w[i] >> 8)) & 0xFFu] ^ (c >> 8);
  }
  return c ^ 0xFFFFFFFFu;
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
