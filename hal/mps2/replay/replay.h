// Target replay core: the firmware's per-sample and per-cycle processing driven from a recording:
// either a "rins-target-recording/1" (replay_format.h: known initial attitude, written by
// tests/target/scenario_gen.cpp) or a rins-emu recording (common/recording.h, read with its
// heap-free BlockReader: coarse alignment over the first kEmuCoarseCycles cycles, then navigation
// and the filter). Platform-neutral firmware code (C++14, no heap, bounded loops): the Cortex-M7
// image (hal/mps2/apps/replay_main.cpp) runs it with semihosting I/O and the SysTick time stamp;
// the host reference (tests/target/replay_host.cpp) runs the same source with stdio.
//
// Per 200 Hz cycle (20 frames):
//   ingest  - decode and CRC-check each latch frame (common/fpga_frame), sequence check; a bad frame
//             is counted and its sample bridged by repeating the previous good sample's increments
//   pulse   - PIGA counter snapshots -> signed pulse differences (io::PulseCounter), FOG counts and
//             PIGA pulses -> increments (rad, m/s)
//   delay   - PIGA increments delayed by fog_delay_samples so that every channel of an aligned
//             sample covers the same interval (docs/conventions.md "FOG output delay")
//   mech    - nav::Strapdown::update over the cycle's 20 aligned samples
//   filter  - calibration filter slice (not linked yet: measured as 0)
// Every stage is bracketed by time stamps; the summary has worst and total per stage.
#pragma once

#include <cstddef>
#include <cstdint>

#include "replay/replay_format.h"

namespace rins {
namespace replay {

struct Io {
  // Reads up to len bytes of the recording at byte offset off; returns the count (short at the end).
  std::size_t (*read_at)(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len);
  // Appends len bytes to the result file; returns false on error.
  bool (*write)(void* ctx, const void* buf, std::size_t len);
  // Free-running time stamp (counts up, wraps at 2^24), or null (all timings 0).
  std::uint32_t (*stamp)();
  void* ctx;
};

enum class RunStatus : std::uint8_t {
  kOk = 0,
  kBadHeader = 1,   // magic/version/scale factors invalid
  kReadError = 2,   // recording shorter than the header says
  kWriteError = 3,
  kAlignmentFailed = 4,  // rins-emu recording: coarse alignment refused the data (base not static)
};

constexpr int kEmuCoarseCycles = 12000;  // 60 s of coarse alignment for rins-emu recordings
constexpr std::uint32_t kMaxCycles = 2000000u;  // loop bound: 10,000 s of recording

// Runs the whole recording; fills *summary (also written as the last record).
RunStatus run(const Io& io, SummaryRecord* summary);

}  // namespace replay
}  // namespace rins
