// libFuzzer target: the streaming frame decoder (firmware/link/frame.h). Input byte 0 picks the chunk
// size the rest is fed in. Oracles: every delivered frame re-encodes to bytes that decode to the same
// header and payload; the decoder never holds more than one maximal frame; no crash/UB (ASan/UBSan).
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "link/frame.h"

using namespace rins::link;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::size_t chunk = 1 + data[0] % 64;
  data += 1;
  size -= 1;
  static FrameDecoder d;
  d.reset();
  static std::uint8_t re[kMaxFrame];
  for (std::size_t off = 0; off < size; off += chunk) {
    const std::uint8_t* p = data + off;
    std::size_t n = size - off < chunk ? size - off : chunk;
    for (;;) {
      Frame f;
      bool got = false;
      const std::size_t used = d.feed(p, n, &f, &got);
      if (used > n) std::abort();
      p += used;
      n -= used;
      if (d.buffered() > kMaxFrame) std::abort();
      if (got) {
        if (f.hdr.len > kMaxPayload) std::abort();
        const std::size_t m = encode_frame(f.hdr, f.payload, f.hdr.len, re, sizeof re);
        if (m != kHeaderBytes + f.hdr.len + kCrcBytes) std::abort();
        FrameDecoder d2;
        Frame g;
        bool got2 = false;
        d2.feed(re, m, &g, &got2);
        if (!got2 || g.hdr.msg_id != f.hdr.msg_id || g.hdr.seq != f.hdr.seq || g.hdr.len != f.hdr.len ||
            std::memcmp(g.payload, f.payload, f.hdr.len) != 0)
          std::abort();
      } else if (n == 0) {
        break;
      }
    }
  }
  return 0;
}
