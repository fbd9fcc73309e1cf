// SHA-256 (FIPS 180-4) and HMAC-SHA256 (RFC 2104), heap-free, for the firmware side of the link:
// authenticated commands (keyed MAC) and the firmware-image digest. Tested against libsodium's
// crypto_hash_sha256 / crypto_auth_hmacsha256 (tests/link/sha256_test.cpp).
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace link {

constexpr std::size_t kSha256DigestBytes = 32;
constexpr std::size_t kSha256BlockBytes = 64;

class Sha256 {
 public:
  Sha256() { reset(); }
  void reset();
  void update(const void* data, std::size_t len);
  // Writes the 32-byte digest; the object must be reset() before reuse.
  void finish(std::uint8_t out[kSha256DigestBytes]);

  static void hash(const void* data, std::size_t len, std::uint8_t out[kSha256DigestBytes]);

 private:
  void compress(const std::uint8_t block[kSha256BlockBytes]);
  std::uint32_t h_[8];
  std::uint8_t buf_[kSha256BlockBytes];
  std::uint64_t total_bytes_;
  std::size_t buf_len_;
};

// HMAC-SHA256 with a key of any length (keys longer than a block are hashed first).
class HmacSha256 {
 public:
  HmacSha256(const std::uint8_t* key, std::size_t key_len);
  void update(const void* data, std::size_t len) { inner_.update(data, len); }
  void finish(std::uint8_t out[kSha256DigestBytes]);

  static void mac(const std::uint8_t* key, std::size_t key_len, const void* data, std::size_t len,
                  std::uint8_t out[kSha256DigestBytes]);

 private:
  Sha256 inner_;
  std::uint8_t opad_key_[kSha256BlockBytes];
};

// Constant-time comparison (no early exit), for MAC tags.
bool equal_ct(const std::uint8_t* a, const std::uint8_t* b, std::size_t len);

}  // namespace link
}  // namespace rins
