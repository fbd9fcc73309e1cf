#include "common/crc32.h"

#include <gtest/gtest.h>

#include <cstring>

namespace {

// Bit-by-bit reference CRC-32 (no table), to check the table-driven implementation.
std::uint32_t crc32_bitwise(const unsigned char* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

TEST(Crc32, CheckValueOfTheStandard) {
  // The published check value of CRC-32/ISO-HDLC for the ASCII string "123456789".
  const char* s = "123456789";
  EXPECT_EQ(rins::crc32(s, std::strlen(s)), 0xCBF43926u);
  EXPECT_EQ(rins::crc32(s, 0), 0u);
}

TEST(Crc32, MatchesBitwiseReferenceAndChains) {
  unsigned char buf[1000];
  std::uint32_t x = 12345u;
  for (auto& b : buf) {
    x = x * 1103515245u + 12345u;
    b = static_cast<unsigned char>(x >> 16);
  }
  for (std::size_t n : {1u, 7u, 64u, 999u, 1000u}) {
    EXPECT_EQ(rins::crc32(buf, n), crc32_bitwise(buf, n)) << n;
  }
  const std::uint32_t whole = rins::crc32(buf, 1000);
  EXPECT_EQ(rins::crc32_update(rins::crc32(buf, 333), buf + 333, 667), whole);
}

TEST(Crc32, WordsAreTheirLittleEndianBytes) {
  std::uint16_t w[500];
  unsigned char b[1000];
  std::uint32_t x = 777u;
  for (int i = 0; i < 500; ++i) {
    x = x * 1103515245u + 12345u;
    w[i] = static_cast<std::uint16_t>(x >> 12);
    b[2 * i] = static_cast<unsigned char>(w[i] & 0xFFu);
    b[2 * i + 1] = static_cast<unsigned char>(w[i] >> 8);
  }
  for (std::size_t n : {0u, 1u, 2u, 3u, 4u, 5u, 6u, 7u, 30u, 31u, 500u}) {
    EXPECT_EQ(rins::crc32_words16_slice4(w, n), rins::crc32(b, 2 * n)) << n;
    EXPECT_EQ(rins::crc32_words16_slice8(w, n), rins::crc32(b, 2 * n)) << n;
  }
}

}  // namespace
