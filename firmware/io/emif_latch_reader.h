// EMIF latch reader: drains the FPGA latch FIFO, validates every frame and puts it into its slot by
// sequence number (docs/firmware.md "Latch reader"). The 200 Hz ISR then takes the cycle's 20 slots
// in sequence order with take_cycle().
//
// Rules (every anomaly has a counter):
//  - A frame that decodes torn, with a bad check word or bad sync is read again (the FPGA keeps the
//    head frame until POP) up to max_rereads times; recovered -> *_recovered, still bad -> dropped
//    and counted (torn_lost, bad_check, bad_sync). Its slot stays empty (a missing sample).
//  - Sequence: a frame lands in slot (seq - next_seq) of a 64-slot window. A slot already holding that
//    seq -> repeat (dropped). A frame that arrives after a higher seq but before its cycle was taken
//    is reordered (kept, counted). A frame for a cycle already taken is late (dropped: its slot was
//    bridged). A frame 64 or more ahead forces a resync (window dropped, cycle flagged).
//  - STATUS.OVERFLOW (clear-on-read) and DROP_COUNT (clear-on-read) are read on every poll.
//  - After a (re)sync the cycle phase is set so that the newest frame ends a cycle (the FIFO holds
//    exactly the cycle's samples at the 200 Hz edge); older frames are skipped (counted).
#pragma once

#include <cstdint>

#include "common/fpga_frame.h"
#include "hal/fpga_regs.h"
#include "hal/hal.h"

namespace rins {
namespace io {

constexpr int kSamplesPerCycle = 20;   // 4 kHz / 200 Hz
constexpr int kSlotWindow = 64;        // slots the reader can hold (>= FIFO depth + one cycle)
constexpr int kMaxFramesPerPoll = 64;  // bound of one poll

struct ReaderCounters {
  std::uint32_t polls = 0;
  std::uint32_t frames_accepted = 0;
  std::uint32_t torn_recovered = 0;   // torn on first read, fixed by a re-read
  std::uint32_t check_recovered = 0;  // bad check/sync on first read, fixed by a re-read
  std::uint32_t torn_lost = 0;        // dropped: torn on every read
  std::uint32_t bad_check = 0;        // dropped: check word wrong on every read
  std::uint32_t bad_sync = 0;         // dropped: sync word wrong on every read
  std::uint32_t repeats = 0;          // dropped: seq already received
  std::uint32_t reordered = 0;        // kept: arrived after a higher seq, in time
  std::uint32_t late = 0;             // dropped: its cycle had been taken already
  std::uint32_t missing = 0;          // empty slots handed to the ISR
  std::uint32_t overflow_events = 0;  // polls that saw STATUS.OVERFLOW
  std::uint32_t fpga_dropped = 0;     // sum of DROP_COUNT
  std::uint32_t resyncs = 0;
  std::uint32_t skipped_at_sync = 0;  // frames older than the synchronised cycle phase
  std::uint32_t fifo_level_max = 0;
  std::uint32_t bad_fpga_id = 0;
};

struct Slot {
  bool present = false;
  std::uint16_t seq = 0;  // the slot's sequence number (valid even when not present)
  FpgaFrame frame = {};
};

enum CycleTakeFlag : std::uint16_t {
  kTakeResync = 1u << 0,    // the reader (re)synchronised since the previous cycle
  kTakeOverflow = 1u << 1,  // FIFO overflow (STATUS or a frame flag) since the previous cycle
};

class EmifLatchReader {
 public:
  explicit EmifLatchReader(hal::FpgaEmif& emif, int max_rereads = 2) : emif_(emif) {
    max_rereads_ = max_rereads < 0 ? 0 : (max_rereads > 8 ? 8 : max_rereads);
  }
  // Checks the FPGA ID register.
  bool probe();
  // Empties the FPGA FIFO and forgets the sequence state (after boot or a reset of the FPGA).
  void reset_fifo();
  // Drains up to FIFO_LEVEL frames (bounded by kMaxFramesPerPoll) into the window; returns the count.
  int poll();
  // Complete cycles buffered (the slot of the cycle's last sample is filled), 0..kSlotWindow/20.
  int ready_cycles() const { return (highest_off_ + 1) / kSamplesPerCycle; }
  // Moves the next 20 slots to out[] in sequence order; returns CycleTakeFlag bits. Before the first
  // frame ever arrived all slots are empty.
  std::uint16_t take_cycle(Slot out[kSamplesPerCycle]);
  bool synced() const { return synced_; }
  const ReaderCounters& counters() const { return c_; }

 private:
  enum class ReadResult : std::uint8_t { kOk, kDropped };
  ReadResult read_head(FpgaFrame* f);
  void place(const FpgaFrame& f);
  void sync_to_newest(std::uint16_t newest_seq);

  hal::FpgaEmif& emif_;
  int max_rereads_ = 2;
  Slot win_[kSlotWindow];
  int head_ = 0;              // ring index of slot 0 (next_seq_)
  std::uint16_t next_seq_ = 0;
  int highest_off_ = -1;      // highest filled offset in the window, -1 when empty
  std::uint64_t hist_ = 0;    // bit i: seq (next_seq_ - 1 - i) was present when its cycle was taken
  bool synced_ = false;
  bool resync_pending_ = false;
  std::uint16_t take_flags_ = 0;
  ReaderCounters c_;
};

}  // namespace io
}  // namespace rins
