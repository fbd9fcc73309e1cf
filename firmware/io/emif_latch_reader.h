// EMIF latch reader: drains the FPGA latch FIFO, validates every frame and puts it into its slot by
// sequence number (docs/firmware.md "Latch reader"). The 200 Hz ISR then takes the cycle's 20 slots
// in sequence order with take_cycle().
//
// Rules (every anomaly has a counter; docs/firmware.md "Latch reader"):
//  - A frame that decodes torn, with a bad check word or bad sync is read again (the FPGA keeps the
//    head frame until POP) up to max_rereads times; recovered -> *_recovered, still bad -> dropped
//    and counted (torn_lost, bad_check, bad_sync). Its slot stays empty (a missing sample).
//  - The last accepted frame (the newest seq taken in) is the stream's reference. A frame at or up to
//    kSeenSpan behind it that was accepted before is a duplicate (dropped); one that was not accepted
//    and whose slot is still in the window is reordered (kept); one whose cycle was taken already is
//    late (dropped: its slot was bridged).
//  - Any other frame (ahead of the window, behind the reader's cycle clock although newer than the
//    last accepted one, or more than kSeenSpan behind it) is a resync candidate. kResyncRun candidates
//    in a row with consecutive seq resynchronise the reader on them (none of them is lost): a forward
//    jump (ahead of the window), a lag (the stream fell behind the reader's clock, e.g. after a
//    duplicated or swapped block) or a backward jump (the counter restarted). Candidates that do not
//    complete a run are stray (dropped). The frames in between are bridged by the front end.
//  - STATUS.OVERFLOW (clear-on-read) and DROP_COUNT (clear-on-read) are read on every poll.
//  - After a (re)sync the cycle phase is set so that the newest frame ends a cycle (the FIFO holds
//    exactly the cycle's samples at the 200 Hz edge); older frames are skipped (counted).
// Every fault kind also records the reader cycle (cycles taken since reset, 5 ms each) of its first
// and last occurrence. Worst case per frame: O(1) plus, on a resync, O(kSlotWindow + kSeenWords).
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
constexpr int kResyncRun = 8;          // consecutive candidate frames that resynchronise the reader
constexpr int kSeenSpan = 1024;        // accepted-frame memory behind the last accepted seq, frames
constexpr int kSeenWords = kSeenSpan / 32;

// Occurrences of one fault kind, with the reader cycle (cycles taken since reset) of the first and
// the last one.
struct FaultStat {
  std::uint32_t count = 0;
  std::uint32_t first_cycle = 0;
  std::uint32_t last_cycle = 0;
};

enum ReaderFault : int {
  kFaultBadFrame = 0,    // frames dropped: torn, bad check word or bad sync on every read
  kFaultDuplicate,       // frames dropped: accepted before
  kFaultLate,            // frames dropped: their cycle had been taken
  kFaultForwardJump,     // resyncs on frames ahead of the window
  kFaultLag,             // resyncs on frames behind the reader's clock (stream fell behind)
  kFaultBackwardJump,    // resyncs on frames more than kSeenSpan behind the last accepted one
  kFaultStray,           // candidate frames dropped without completing a resync run
  kFaultOverflow,        // polls that saw STATUS.OVERFLOW
  kReaderFaultKinds
};
const char* reader_fault_name(int kind);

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
  std::uint32_t stray = 0;            // dropped: resync candidates that did not complete a run
  std::uint32_t cycles_taken = 0;     // take_cycle calls since reset (the fault time base, 5 ms)
  FaultStat fault[kReaderFaultKinds];
  // Frames lost or flagged by any fault kind (0 for a clean stream).
  std::uint32_t fault_total() const {
    std::uint32_t n = 0;
    for (int k = 0; k < kReaderFaultKinds; ++k) n += fault[k].count;
    return n;
  }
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
  // Reads the head frame into words[] (re-reads included) and validates it (check_frame_words).
  ReadResult read_head(std::uint16_t words[kFrameWords]);
  // Places a validated frame by its seq; an accepted frame is decoded straight into its slot.
  void place_words(const std::uint16_t w[kFrameWords]);
  // The bookkeeping of a frame accepted at window offset off (< kSlotWindow): its slot, or nullptr
  // when the slot holds a copy already (counted a duplicate).
  Slot* accept(std::uint16_t seq, int off);
  void put(const FpgaFrame& f, int off);  // into window offset off (< kSlotWindow), accepted
  void candidate(const FpgaFrame& f, int kind);
  void drop_candidates();
  void note(int kind, std::uint32_t n = 1u);
  void mark_seen(std::uint16_t seq);
  bool seen(std::uint16_t seq) const;
  void sync_to_newest(std::uint16_t newest_seq);

  hal::FpgaEmif& emif_;
  int max_rereads_ = 2;
  static_assert((kSlotWindow & (kSlotWindow - 1)) == 0, "ring index by mask");
  Slot win_[kSlotWindow];
  int head_ = 0;              // ring index of slot 0 (next_seq_)
  std::uint16_t next_seq_ = 0;
  int highest_off_ = -1;      // highest filled offset in the window, -1 when empty
  bool synced_ = false;
  bool resync_pending_ = false;
  bool have_last_ = false;
  std::uint16_t last_seq_ = 0;  // newest accepted seq
  std::uint32_t seen_[kSeenWords] = {};  // bit (seq mod kSeenSpan): accepted, for seqs <= last_seq_
  FpgaFrame cand_[kResyncRun];
  int cand_n_ = 0;
  int cand_kind_ = kFaultForwardJump;
  std::uint16_t take_flags_ = 0;
  ReaderCounters c_;
};

}  // namespace io
}  // namespace rins
