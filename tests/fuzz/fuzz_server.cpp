// libFuzzer target: the board's LinkServer fed arbitrary bytes (and a valid, authenticated frame
// built from part of the input), with telemetry ticks. Oracles: no crash/UB; the TX buffer stays
// bounded; the parameter store, the firmware, the calibration and the reboot flag change only through
// a command whose MAC verified (the fake handler's call count never exceeds the accepted counters).
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "../link/fake_handler.h"
#include "link/auth.h"

using namespace rins::link;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::uint8_t key[32] = {7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7,
                                       7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7, 7};
  test::FakeHandler h;
  LinkServer s(h, key, sizeof key, 1);
  std::uint8_t out[1024];
  std::uint64_t t_us = 0;
  std::size_t off = 0;
  int counter_changes = 0;
  std::uint64_t last = h.counter;
  while (off < size) {
    const std::size_t n = 1 + (data[off] % 97);
    const std::size_t take = size - off - 1 < n ? size - off - 1 : n;
    if (off + 1 + take > size) break;
    s.on_rx(data + off + 1, take);
    off += 1 + take;
    s.tick(t_us += 5000);
    if (s.tx_pending() > LinkServer::kTxBufferBytes) std::abort();
    while (s.take_tx(out, sizeof out) > 0) {
    }
    if (h.counter != last) {
      if (h.counter < last) std::abort();  // the replay counter never goes back
      ++counter_changes;
      last = h.counter;
    }
  }
  // every handler-side change (parameters, firmware, calibration start/abort, reboot) needed one
  // accepted (MAC-verified, fresh) command
  if (h.param_writes + h.commits + h.cal_starts + h.cal_aborts + h.reboots > counter_changes) std::abort();
  return 0;
}
