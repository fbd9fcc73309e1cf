// libFuzzer target: every payload decoder of firmware/link/messages.h and the image-file header.
// Input byte 0 picks the message type (each at the payload version the board sends). Oracle: a payload that decodes re-encodes to exactly the same
// bytes (the layouts are fixed and bijective), and decoders never read past the input (ASan).
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "link/frame.h"
#include "link/messages.h"

using namespace rins::link;

namespace {
template <class T>
void roundtrip(const std::uint8_t* p, std::size_t n, std::uint8_t ver = 1) {
  std::vector<std::uint8_t> in(p, p + n);  // exact-size copy so ASan sees any over-read
  T m;
  if (!decode(in.data(), in.size(), ver, &m)) return;
  std::uint8_t out[kMaxPayload + 64];
  const std::size_t k = encode(m, out, sizeof out);
  if (k != n || std::memcmp(out, in.data(), n) != 0) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t sel = data[0];
  const std::uint8_t* p = data + 1;
  const std::size_t n = size - 1;
  switch (sel % 11) {
    case 0: roundtrip<StatusInfo>(p, n); break;
    case 1: roundtrip<Telemetry>(p, n); break;
    case 2: roundtrip<Results>(p, n, kResultsVersion); break;  // the version the board sends
    case 3: roundtrip<ParamValues>(p, n); break;
    case 4: roundtrip<ParamWrite>(p, n); break;
    case 5: roundtrip<AuthInfo>(p, n); break;
    case 6: roundtrip<TelemetryRate>(p, n); break;
    case 7: roundtrip<ImageHeader>(p, n); break;
    case 8: roundtrip<FwChunk>(p, n); break;
    case 9: roundtrip<Ack>(p, n); break;
    case 10: {
      std::vector<std::uint8_t> in(p, p + n);
      ImageHeader h;
      if (decode_image_file_header(in.data(), in.size(), &h)) {
        std::uint8_t out[kImageFileHeaderBytes];
        encode_image_file_header(h, out);
        if (std::memcmp(out, in.data(), kImageFileHeaderBytes) != 0) std::abort();
      }
      break;
    }
  }
  return 0;
}
