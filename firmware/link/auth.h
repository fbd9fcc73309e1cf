// Authenticated commands (docs/protocol.md section 4): the payload of a command that changes parameters
// or firmware is   body || counter (u64 LE) || tag (32 bytes)   with
//   tag = HMAC-SHA256(key, "RINS-AUTH-1" || msg_id || payload_ver || board_id (u32 LE) ||
//                          body_len (u16 LE) || body || counter)
// The board keeps the last accepted counter (persistently, via the handler) and accepts a command only
// when its tag verifies and its counter is strictly greater: a replayed, reordered or tampered command,
// or one for another board, is refused. The tag is compared in constant time.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace link {

constexpr std::size_t kAuthTagBytes = 32;
constexpr std::size_t kAuthTrailerBytes = 8 + kAuthTagBytes;
constexpr std::size_t kMaxAuthKeyBytes = 64;

enum class AuthResult : std::uint8_t { kOk = 0, kMissing, kBadTag, kReplay };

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

}  // namespace link
}  // namespace rins
