// The firmware's SHA-256 / HMAC-SHA256 against FIPS 180-4 vectors, RFC 4231 vectors and libsodium.
#include <gtest/gtest.h>
#include <sodium.h>

#include <random>
#include <string>
#include <vector>

#include "link/sha256.h"

using namespace rins::link;

namespace {
std::string hex(const std::uint8_t* p, std::size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    s += d[p[i] >> 4];
    s += d[p[i] & 15];
  }
  return s;
}
std::string sha_hex(const std::string& m) {
  std::uint8_t out[32];
  Sha256::hash(m.data(), m.size(), out);
  return hex(out, 32);
}
}  // namespace

TEST(Sha256, Fips180Vectors) {
  EXPECT_EQ(sha_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  // one million 'a', fed in odd-sized pieces to exercise the block buffer
  Sha256 s;
  std::string chunk(997, 'a');
  std::size_t left = 1000000;
  while (left > 0) {
    const std::size_t n = left < chunk.size() ? left : chunk.size();
    s.update(chunk.data(), n);
    left -= n;
  }
  std::uint8_t out[32];
  s.finish(out);
  EXPECT_EQ(hex(out, 32), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, MatchesLibsodiumForAllLengths) {
  ASSERT_GE(sodium_init(), 0);
  std::mt19937 rng(42);
  std::vector<std::uint8_t> msg(300);
  for (auto& b : msg) b = static_cast<std::uint8_t>(rng());
  for (std::size_t n = 0; n <= msg.size(); ++n) {  // every padding case around 55/56/64 bytes
    std::uint8_t a[32], b[32];
    Sha256::hash(msg.data(), n, a);
    crypto_hash_sha256(b, msg.data(), n);
    ASSERT_EQ(hex(a, 32), hex(b, 32)) << "length " << n;
  }
}

TEST(HmacSha256, Rfc4231Case2) {
  const std::string key = "Jefe", data = "what do ya want for nothing?";
  std::uint8_t out[32];
  HmacSha256::mac(reinterpret_cast<const std::uint8_t*>(key.data()), key.size(), data.data(), data.size(), out);
  EXPECT_EQ(hex(out, 32), "5bdcc146bf60754e6a042426089575c75a003f089d2739839dec58b964ec3843");
}

TEST(HmacSha256, MatchesLibsodiumForKeyAndMessageLengths) {
  ASSERT_GE(sodium_init(), 0);
  std::mt19937 rng(7);
  for (std::size_t klen : {0u, 1u, 16u, 32u, 63u, 64u, 65u, 131u}) {
    for (std::size_t mlen : {0u, 1u, 55u, 56u, 64u, 200u, 1100u}) {
      std::vector<std::uint8_t> key(klen + 1), msg(mlen + 1);  // +1: never a null data() for libsodium
      for (auto& b : key) b = static_cast<std::uint8_t>(rng());
      for (auto& b : msg) b = static_cast<std::uint8_t>(rng());
      std::uint8_t a[32], b[32];
      HmacSha256::mac(key.data(), klen, msg.data(), mlen, a);
      crypto_auth_hmacsha256_state st;
      crypto_auth_hmacsha256_init(&st, key.data(), klen);
      crypto_auth_hmacsha256_update(&st, msg.data(), mlen);
      crypto_auth_hmacsha256_final(&st, b);
      ASSERT_EQ(hex(a, 32), hex(b, 32)) << "key " << klen << " msg " << mlen;
      if (klen == crypto_auth_hmacsha256_KEYBYTES) {  // the one-shot API with a 32-byte key
        std::uint8_t c[32];
        crypto_auth_hmacsha256(c, msg.data(), mlen, key.data());
        ASSERT_EQ(hex(a, 32), hex(c, 32));
      }
    }
  }
}

TEST(HmacSha256, ConstantTimeCompare) {
  std::uint8_t a[32] = {}, b[32] = {};
  EXPECT_TRUE(equal_ct(a, b, 32));
  b[31] = 1;
  EXPECT_FALSE(equal_ct(a, b, 32));
  b[31] = 0;
  b[0] = 0x80;
  EXPECT_FALSE(equal_ct(a, b, 32));
}
