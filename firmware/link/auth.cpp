#include "link/auth.h"

#include <cstring>

#include "link/sha256.h"
#include "link/wire.h"

namespace rins {
namespace link {

void auth_tag(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id, std::uint8_t payload_ver,
              std::uint32_t board_id, const std::uint8_t* body, std::size_t body_len,
              std::uint64_t counter, std::uint8_t tag[kAuthTagBytes]) {
  static const char kDomain[] = "RINS-AUTH-1";
  std::uint8_t pre[8];
  Writer w(pre, sizeof pre);
  w.u8(msg_id);
  w.u8(payload_ver);
  w.u32(board_id);
  w.u16(static_cast<std::uint16_t>(body_len));
  std::uint8_t ctr[8];
  Writer wc(ctr, sizeof ctr);
  wc.u64(counter);
  HmacSha256 h(key, key_len);
  h.update(kDomain, sizeof kDomain - 1);
  h.update(pre, w.size());
  h.update(body, body_len);
  h.update(ctr, sizeof ctr);
  h.finish(tag);
}

std::size_t auth_wrap(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id,
                      std::uint8_t payload_ver, std::uint32_t board_id, std::uint64_t counter,
                      const std::uint8_t* body, std::size_t body_len, std::uint8_t* out, std::size_t cap) {
  if (body_len > 0xFFFFu || cap < body_len + kAuthTrailerBytes) return 0;
  if (body_len > 0) std::memmove(out, body, body_len);
  Writer w(out + body_len, 8);
  w.u64(counter);
  auth_tag(key, key_len, msg_id, payload_ver, board_id, out, body_len, counter, out + body_len + 8);
  return body_len + kAuthTrailerBytes;
}

AuthResult auth_verify(const std::uint8_t* key, std::size_t key_len, std::uint8_t msg_id,
                       std::uint8_t payload_ver, std::uint32_t board_id, const std::uint8_t* payload,
                       std::size_t n, std::uint64_t last_counter, std::size_t* body_len,
                       std::uint64_t* counter) {
  if (n < kAuthTrailerBytes) return AuthResult::kMissing;
  const std::size_t blen = n - kAuthTrailerBytes;
  Reader r(payload + blen, 8);
  const std::uint64_t ctr = r.u64();
  std::uint8_t expect[kAuthTagBytes];
  auth_tag(key, key_len, msg_id, payload_ver, board_id, payload, blen, ctr, expect);
  if (!equal_ct(expect, payload + blen + 8, kAuthTagBytes)) return AuthResult::kBadTag;
  if (ctr <= last_counter) return AuthResult::kReplay;
  if (ctr - last_counter > kMaxCounterStep) return AuthResult::kTooFarAhead;
  *body_len = blen;
  *counter = ctr;
  return AuthResult::kOk;
}

void key_wrap(const std::uint8_t* key, std::size_t key_len, std::uint32_t board_id, std::uint64_t counter,
              const std::uint8_t in[kKeyWrapBytes], std::uint8_t out[kKeyWrapBytes]) {
  static const char kDomain[] = "RINS-KEYWRAP-1";
  for (std::size_t b = 0; b < kKeyWrapBytes / kSha256DigestBytes; ++b) {
    std::uint8_t pre[13];
    Writer w(pre, sizeof pre);
    w.u32(board_id);
    w.u64(counter);
    w.u8(static_cast<std::uint8_t>(b));
    std::uint8_t ks[kSha256DigestBytes];
    HmacSha256 h(key, key_len);
    h.update(kDomain, sizeof kDomain - 1);
    h.update(pre, w.size());
    h.finish(ks);
    for (std::size_t i = 0; i < kSha256DigestBytes; ++i) {
      const std::size_t k = b * kSha256DigestBytes + i;
      out[k] = static_cast<std::uint8_t>(in[k] ^ ks[i]);
    }
  }
}

std::uint32_t key_check(const std::uint8_t* key, std::size_t key_len) {
  static const char kDomain[] = "RINS-KEYCHECK-1";
  std::uint8_t t[kSha256DigestBytes];
  HmacSha256::mac(key, key_len, kDomain, sizeof kDomain - 1, t);
  Reader r(t, 4);
  return r.u32();
}

ImageMac::ImageMac(const std::uint8_t* key, std::size_t key_len, const ImageHeader& h) : mac_(key, key_len) {
  static const char kDomain[] = "RINS-IMAGE-1";
  std::uint8_t hdr[kImageFileHeaderBytes];
  encode_image_file_header(h, hdr);
  mac_.update(kDomain, sizeof kDomain - 1);
  mac_.update(hdr, sizeof hdr);
}

}  // namespace link
}  // namespace rins
