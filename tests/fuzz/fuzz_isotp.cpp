// libFuzzer target: the ISO-TP endpoint (firmware/link/isotp.h) fed arbitrary CAN frames (10 bytes of
// input each: 1 id selector, 1 dlc, 8 data) with time steps, sending a message meanwhile. Oracles:
// no crash/UB; a completed message never exceeds 4095 bytes.
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "link/isotp.h"

using namespace rins::link;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static IsoTp* tp = nullptr;
  static std::uint8_t msg[IsoTp::kMaxMessage];
  static std::uint8_t big[300];
  if (!tp) tp = new IsoTp(0x7E8, 0x7E0, 2, 1);
  *tp = IsoTp(0x7E8, 0x7E0, 2, 1);
  std::memset(big, 0x5A, sizeof big);
  std::uint64_t t = 0;
  tp->send(big, sizeof big, t);
  for (std::size_t off = 0; off + 10 <= size; off += 10) {
    CanFrame f;
    f.id = (data[off] & 1) ? 0x7E0 : 0x123;
    f.dlc = data[off + 1] % 9;
    std::memcpy(f.data, data + off + 2, 8);
    t += (data[off] >> 1) * 1000u;
    tp->on_frame(f, t);
    CanFrame o;
    for (int i = 0; i < 64 && tp->poll_tx(&o, t); ++i) {
      if (o.dlc != 8) std::abort();
    }
    std::size_t n = 0;
    if (tp->take_rx(msg, sizeof msg, &n) && n > IsoTp::kMaxMessage) std::abort();
  }
  return 0;
}
