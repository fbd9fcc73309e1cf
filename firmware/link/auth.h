// Authenticated commands (docs/protocol.md section 4): the payload of a command that changes the
// board's state is   body || counter (u64 LE) || tag (32 bytes)   with
//   tag = HMAC-SHA256(key, "RINS-AUTH-1" || msg_id || payload_ver || board_id (u32 LE) ||
//                          body_len (u16 LE) || body || counter)
// The board accepts a command only when its tag verifies and its counter is greater than the last
// accepted one by 1 .. kMaxCounterStep: a replayed, reordered or tampered command, or one for another
// board, is refused, and no single command can push the counter so far that later ones are locked out
// (2^64 / kMaxCounterStep commands would be needed). The tag is compared in constant time.
// Firmware images carry a MAC of their own (ImageMac): HMAC-SHA256 under the same key over
// "RINS-IMAGE-1" || image file header (64 bytes) || body.
#pragma once

#include <cstddef>
#include <cstdint>

#include "link/messages.h"
#include "link/sha256.h"

namespace rins {
namespace link {

constexpr std::size_t kAuthTagBytes = 32;
constexpr std::size_t kAuthTrailerBytes = 8 + kAuthTagBytes;
constexpr std::size_t kMaxAuthKeyBytes = 64;

// A counter more than this far ahead of the last accepted one is refused (kCounterAhead).
constexpr std::uint64_t kMaxCounterStep = 65536;
// The board persists a high-water mark = accepted counter + kCounterReserve and writes flash again
// only when a counter passes the mark; after a boot it accepts only counters above the mark.
constexpr std::uint64_t kCounterReserve = 1024;

enum class AuthResult : std::uint8_t { kOk = 0, kMissing, kBadTag, kReplay, kTooFarAhead };

// Computes the tag over the fields above.
void auth_tag(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id, std::uint8_t payload_ver,
              std::uint32_t board_id, const std::uint8_t* body, std::size_t body_len,
              std::uint64_t counter, std::uint8_t tag[kAuthTagBytes]);

// Writes body || counter || tag into out; returns the payload length, 0 if cap is too small.
std::size_t auth_wrap(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id,
                      std::uint8_t payload_ver, std::uint32_t board_id, std::uint64_t counter,
                      const std::uint8_t* body, std::size_t body_len, std::uint8_t* out, std::size_t cap);

// Verifies an authenticated payload of n bytes. On kOk, *body_len and *counter are set (the body is the
// first *body_len bytes of payload). last_counter is the last accepted counter.
AuthResult auth_verify(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id,
                       std::uint8_t payload_ver, std::uint32_t board_id, const std::uint8_t* payload,
                       std::size_t n, std::uint64_t last_counter, std::size_t* body_len,
                       std::uint64_t* counter);

// KEY_SET (docs/protocol.md section 4a): the new key, zero-padded to kKeyWrapBytes, travels
// encrypted under the current key: out = in XOR (HMAC-SHA256(key, "RINS-KEYWRAP-1" || board_id (u32) ||
// counter (u64) || block (u8)) for blocks 0, 1). The counter is never used twice under one key, so the
// keystream is never reused; the same call unwraps.
void key_wrap(const std::uint8_t* key, std::size_t key_len, std::uint32_t board_id, std::uint64_t counter,
              const std::uint8_t in[kKeyWrapBytes], std::uint8_t out[kKeyWrapBytes]);
// Key check value: the first 4 bytes (LE) of HMAC-SHA256(key, "RINS-KEYCHECK-1"); the board acks a
// KEY_SET with it, so the host knows the board holds exactly the key it sent.
std::uint32_t key_check(const std::uint8_t* key, std::size_t key_len);

// Streaming image MAC (docs/protocol.md section 5): begin with the image's header, feed the body.
class ImageMac {
 public:
  ImageMac(const std::uint8_t* key, std::size_t key_len, const ImageHeader& h);
  void update(const std::uint8_t* data, std::size_t n) { mac_.update(data, n); }
  void finish(std::uint8_t tag[kImageTagBytes]) { mac_.finish(tag); }

 private:
  HmacSha256 mac_;
};

}  // namespace link
}  // namespace rins
