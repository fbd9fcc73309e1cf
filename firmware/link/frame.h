// Link framing (docs/protocol.md section 2): every message is one frame
//
//   off size field
//   0   2    sync            0xA5 0x5A
//   2   1    protocol        kProtocolVersion (frames of another version are counted and dropped)
//   3   1    msg_id          MsgId (messages.h)
//   4   1    payload_ver     version of this message's payload layout
//   5   1    flags           bit0 = response, other bits 0
//   6   2    seq             sequence number (LE); a response echoes the request's seq
//   8   2    len             payload length N (LE), N <= kMaxPayload
//   10  N    payload
//   10+N 4   crc             CRC-32 (firmware/common/crc32.h) over bytes 2 .. 10+N-1, LE
//
// FrameDecoder is a streaming, heap-free decoder: feed it any byte chunks; it returns whole frames and
// resynchronises after garbage, truncated frames or bad CRCs by rescanning the bytes it already holds
// (so a frame that follows garbage is never lost). A header is not covered by a CRC of its own, so a
// false start (stray sync bytes, a truncated frame) claims a length that the bytes after it do not
// fill: while such a candidate waits for more bytes, a complete good frame that starts inside it
// (at most kMaxLookahead CRCs per search) ends the wait at once. Every discarded byte and error is
// counted.
#pragma once

#include <cstddef>
#include <cstdint>

namespace rins {
namespace link {

constexpr std::uint8_t kSync0 = 0xA5;
constexpr std::uint8_t kSync1 = 0x5A;
constexpr std::uint8_t kProtocolVersion = 1;
constexpr std::size_t kHeaderBytes = 10;
constexpr std::size_t kCrcBytes = 4;
constexpr std::size_t kMaxPayload = 1024;
constexpr std::size_t kMaxFrame = kHeaderBytes + kMaxPayload + kCrcBytes;
constexpr std::uint8_t kFlagResponse = 0x01;

struct FrameHeader {
  std::uint8_t protocol = kProtocolVersion;
  std::uint8_t msg_id = 0;
  std::uint8_t payload_ver = 1;
  std::uint8_t flags = 0;
  std::uint16_t seq = 0;
  std::uint16_t len = 0;
};

// A decoded frame; `payload` points into the decoder's buffer and is valid until the next feed().
struct Frame {
  FrameHeader hdr;
  const std::uint8_t* payload = nullptr;
};

// Encodes one frame into out (capacity cap). Returns the frame size, or 0 when the payload is too long
// or out is too small.
std::size_t encode_frame(const FrameHeader& hdr, const std::uint8_t* payload, std::size_t len,
                         std::uint8_t* out, std::size_t cap);

struct DecoderStats {
  std::uint32_t frames = 0;           // good frames delivered
  std::uint32_t crc_errors = 0;       // complete frames whose CRC did not match
  std::uint32_t length_errors = 0;    // headers with len > kMaxPayload
  std::uint32_t version_errors = 0;   // good-CRC frames of another protocol version (dropped)
  std::uint32_t discarded_bytes = 0;  // bytes skipped while hunting for sync
  std::uint32_t false_starts = 0;     // unfinished candidates dropped for a good frame inside them
};

class FrameDecoder {
 public:
  // Complete candidates inside an unfinished one whose CRC one search checks at most.
  static constexpr int kMaxLookahead = 4;
  // Consumes up to n bytes from data and stops after the first complete good frame. Returns the
  // number of bytes consumed; when *got is true, *frame holds the frame. Call again with the rest.
  std::size_t feed(const std::uint8_t* data, std::size_t n, Frame* frame, bool* got);
  void reset() { len_ = 0; }
  const DecoderStats& stats() const { return stats_; }
  // Bytes currently buffered (a partial frame).
  std::size_t buffered() const { return len_; }

 private:
  // Tries to parse a frame at buf_[0]; returns 1 = frame, 0 = need more, -1 = bad (drop 1 byte).
  int try_parse(Frame* frame);
  // Offset > 0 of the first complete good frame inside the buffered bytes, 0 when none.
  std::size_t find_complete_frame() const;
  void drop(std::size_t n);
  bool pending_release_ = false;
  std::size_t release_len_ = 0;
  std::uint8_t buf_[kMaxFrame];
  std::size_t len_ = 0;
  DecoderStats stats_;
};

}  // namespace link
}  // namespace rins
