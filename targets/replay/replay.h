// Target replay application: app::Firmware (mode machine, coarse and fine alignment, the rotation path
// with the self-calibration plug-in, navigation, parameter store) on the replay board
// (hal/replay: recorded frames through a RAM FIFO, data-paced 200 Hz interrupt, motion responder,
// RAM flash), configured from the recording's ReplayConfig like emulator/harness configures it from a
// scenario. Input: a "rins-target-recording/2" (replay_format.h, tests/target/scenario_gen.cpp) or a
// rins-emu recording (common/recording.h, read with its heap-free BlockReader) plus a ReplayConfig
// file. Every cycle is timed per stage (board ISR entry/exit, the cycle processor's StageProbe, the
// background pass) and per mode; one ResultRecord per cycle, the self-calibration result and the
// summary are written out.
// Platform-neutral firmware code (C++14, no heap, bounded loops): the Cortex-M7 image
// (targets/m7/replay_main.cpp) runs it with semihosting I/O and the SysTick time stamp, the host
// reference (tests/target/replay_host.cpp) with stdio.
#pragma once

#include <cstddef>
#include <cstdint>

#include "replay_format.h"

namespace rins {
namespace replay {

struct Io {
  // Reads up to len bytes of the recording at byte offset off; returns the count (short at the end).
  std::size_t (*read_at)(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len);
  // Reads up to len bytes of the configuration file (rins-emu recordings), or null: none.
  std::size_t (*read_config)(void* ctx, std::uint8_t* buf, std::size_t len);
  // Appends len bytes to the result file; returns false on error.
  bool (*write)(void* ctx, const void* buf, std::size_t len);
  // Free-running time stamp (counts up, wraps at 2^24), or null (all timings 0).
  std::uint32_t (*stamp)();
  void* ctx;
  // The board's cycle counter: cycles_per_second, and cycles per stamp tick (num / den).
  std::uint32_t cycles_per_second;
  std::uint32_t cycles_per_stamp_num, cycles_per_stamp_den;
};

enum class RunStatus : std::uint8_t {
  kOk = 0,
  kBadHeader = 1,   // magic/version/scale factors/configuration invalid
  kReadError = 2,   // recording shorter than the header says
  kWriteError = 3,
  kBootFailed = 4,  // app::Firmware::boot() refused (front-end configuration, FPGA probe)
};

// Runs the whole recording; fills *summary (the caller writes it as the last record).
RunStatus run(const Io& io, SummaryRecord* summary);

}  // namespace replay
}  // namespace rins
