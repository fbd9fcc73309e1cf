#include "link/frame.h"

#include <cstring>

#include "common/crc32.h"

namespace rins {
namespace link {

std::size_t encode_frame(const FrameHeader& hdr, const std::uint8_t* payload, std::size_t len,
                         std::uint8_t* out, std::size_t cap) {
  if (len > kMaxPayload || cap < kHeaderBytes + len + kCrcBytes) return 0;
  out[0] = kSync0;
  out[1] = kSync1;
  out[2] = hdr.protocol;
  out[3] = hdr.msg_id;
  out[4] = hdr.payload_ver;
  out[5] = hdr.flags;
  out[6] = static_cast<std::uint8_t>(hdr.seq);
  out[7] = static_cast<std::uint8_t>(hdr.seq >> 8);
  out[8] = static_cast<std::uint8_t>(len);
  out[9] = static_cast<std::uint8_t>(len >> 8);
  if (len > 0) std::memcpy(out + kHeaderBytes, payload, len);
  const std::uint32_t crc = crc32(out + 2, kHeaderBytes - 2 + len);
  std::uint8_t* c = out + kHeaderBytes + len;
  for (int i = 0; i < 4; ++i) c[i] = static_cast<std::uint8_t>(crc >> (8 * i));
  return kHeaderBytes + len + kCrcBytes;
}

namespace {
// The CRC of a whole frame at f with payload length plen matches.
bool crc_good(const std::uint8_t* f, std::size_t plen) {
  const std::uint8_t* c = f + kHeaderBytes + plen;
  const std::uint32_t got = static_cast<std::uint32_t>(c[0]) | (static_cast<std::uint32_t>(c[1]) << 8) |
                            (static_cast<std::uint32_t>(c[2]) << 16) | (static_cast<std::uint32_t>(c[3]) << 24);
  return got == crc32(f + 2, kHeaderBytes - 2 + plen);
}
}  // namespace

void FrameDecoder::drop(std::size_t n) {
  if (n >= len_) {
    len_ = 0;
    return;
  }
  std::memmove(buf_, buf_ + n, len_ - n);
  len_ -= n;
}

std::size_t FrameDecoder::find_complete_frame() const {
  // Bounded: at most len_ header checks and kMaxLookahead CRCs of at most kMaxFrame bytes.
  int checked = 0;
  for (std::size_t k = 1; k + kHeaderBytes + kCrcBytes <= len_ && checked < kMaxLookahead; ++k) {
    if (buf_[k] != kSync0 || buf_[k + 1] != kSync1) continue;
    const std::size_t plen = static_cast<std::size_t>(buf_[k + 8]) | (static_cast<std::size_t>(buf_[k + 9]) << 8);
    if (plen > kMaxPayload || k + kHeaderBytes + plen + kCrcBytes > len_) continue;
    ++checked;
    if (crc_good(buf_ + k, plen)) return k;
  }
  return 0;
}

int FrameDecoder::try_parse(Frame* frame) {
  if (buf_[0] != kSync0) return -1;
  if (len_ < 2) return 0;
  if (buf_[1] != kSync1) return -1;
  if (len_ < kHeaderBytes) return 0;
  const std::size_t plen = static_cast<std::size_t>(buf_[8]) | (static_cast<std::size_t>(buf_[9]) << 8);
  if (plen > kMaxPayload) {
    ++stats_.length_errors;
    return -1;
  }
  const std::size_t total = kHeaderBytes + plen + kCrcBytes;
  if (len_ < total) return 0;
  if (!crc_good(buf_, plen)) {
    ++stats_.crc_errors;
    return -1;
  }
  frame->hdr.protocol = buf_[2];
  frame->hdr.msg_id = buf_[3];
  frame->hdr.payload_ver = buf_[4];
  frame->hdr.flags = buf_[5];
  frame->hdr.seq = static_cast<std::uint16_t>(buf_[6] | (buf_[7] << 8));
  frame->hdr.len = static_cast<std::uint16_t>(plen);
  frame->payload = buf_ + kHeaderBytes;
  if (frame->hdr.protocol != kProtocolVersion) ++stats_.version_errors;
  ++stats_.frames;
  release_len_ = total;
  return 1;
}

std::size_t FrameDecoder::feed(const std::uint8_t* data, std::size_t n, Frame* frame, bool* got) {
  *got = false;
  if (pending_release_) {
    drop(release_len_);
    pending_release_ = false;
  }
  std::size_t consumed = 0;
  // Bounded: every pass either delivers a frame, drops >= 1 buffered byte, or appends >= 1 new byte;
  // the buffered plus unread bytes bound the number of passes.
  for (;;) {
    while (len_ > 0) {
      const int r = try_parse(frame);
      if (r == 1) {
        pending_release_ = true;
        *got = true;
        return consumed;
      }
      if (r == 0) {
        // Unfinished candidate: a complete good frame inside it shows it was a false start.
        const std::size_t k = len_ > kHeaderBytes ? find_complete_frame() : 0;
        if (k == 0) break;
        ++stats_.false_starts;
        stats_.discarded_bytes += static_cast<std::uint32_t>(k);
        drop(k);
        continue;
      }
      // Bad candidate: drop it and everything up to the next possible sync byte.
      std::size_t skip = 1;
      while (skip < len_ && buf_[skip] != kSync0) ++skip;
      stats_.discarded_bytes += static_cast<std::uint32_t>(skip);
      drop(skip);
    }
    if (consumed == n) return consumed;
    if (len_ == 0) {
      // Fast path while hunting for sync: skip non-sync input without copying it.
      while (consumed < n && data[consumed] != kSync0) {
        ++consumed;
        ++stats_.discarded_bytes;
      }
      if (consumed == n) return consumed;
    }
    std::size_t take = n - consumed;
    if (take > kMaxFrame - len_) take = kMaxFrame - len_;
    std::memcpy(buf_ + len_, data + consumed, take);
    len_ += take;
    consumed += take;
  }
}

}  // namespace link
}  // namespace rins
