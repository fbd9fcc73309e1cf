// Emulated FPGA: a 4 kHz latch that pulls encoded frames from a FrameSource (the emulator's
// FrameGenerator in-process, or a RecordingReader) into a bounded latch FIFO, behind the register
// map of hal/fpga_regs.h (clear-on-read STATUS.OVERFLOW and DROP_COUNT, POP, FIFO reset), plus
// fault injection on the frame stream and on EMIF reads.
#pragma once

#include <cstdint>
#include <set>
#include <vector>

#include "common/fpga_frame.h"
#include "hal/fpga_regs.h"
#include "hal/hal.h"

namespace rins::hal_emu {

// Where frames come from. Adapters for emu::FrameGenerator / emu::RecordingReader (same next()).
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual bool next(std::uint8_t out[kFrameBytes]) = 0;
  // Every frame it gives is intact (valid sync, seq and check word): the emulator's generator. The
  // FPGA model then skips re-checking the frames no fault touches.
  virtual bool intact() const { return false; }
};
template <class T>
class FrameSourceRef final : public FrameSource {
 public:
  explicit FrameSourceRef(T& src, bool intact = false) : src_(src), intact_(intact) {}
  bool next(std::uint8_t out[kFrameBytes]) override { return src_.next(out); }
  bool intact() const override { return intact_; }

 private:
  T& src_;
  bool intact_;
};

// Faults keyed by the source frame index n (0 = first frame pulled from the source).
struct FrameFaults {
  std::set<std::uint64_t> drop;            // frame never enters the FIFO (sequence gap)
  std::set<std::uint64_t> repeat;          // frame enters the FIFO twice
  std::set<std::uint64_t> swap_with_next;  // frame n enters after frame n+1 (out of order)
  std::set<std::uint64_t> corrupt_check;   // a payload bit flipped after the check word (stays bad)
  std::set<std::uint64_t> corrupt_read_once;  // first EMIF read pass of it returns a flipped bit
  std::set<std::uint64_t> torn_once;       // first read pass torn (second half from another sample)
  std::set<std::uint64_t> torn_always;     // every read pass torn
  std::set<std::uint64_t> fog_invalid;     // FOG status valid bit cleared on x
  std::uint64_t stale_encoder_from = UINT64_MAX;  // encoders frozen, ages grow, stale flag set
  std::uint64_t stale_encoder_to = 0;             // [from, to)
  std::uint16_t stale_age_flag_us = 1000;         // FPGA sets kFlagEncoderStale above this age
  std::uint64_t seq_jump_at = UINT64_MAX;         // from this frame on, seq (and seq_tail) += seq_jump
  std::uint16_t seq_jump = 0;
};

struct FpgaCounters {
  std::uint64_t latched = 0;         // frames pulled from the source
  std::uint64_t pushed = 0;          // frames that entered the FIFO
  std::uint64_t overflow_drops = 0;  // frames dropped because the FIFO was full
  std::uint64_t popped = 0;
  std::uint64_t word_reads = 0;
  std::uint64_t faults_applied = 0;
};

class FpgaModel final : public hal::FpgaEmif {
 public:
  explicit FpgaModel(int fifo_depth = 64) : depth_(fifo_depth < 1 ? 1 : fifo_depth), fifo_(depth_) {}
  // Words [first_w, first_w + n) of the read window as n read16 calls in a row would return them
  // (no time passes between them: the caller has checked that no event falls inside).
  void read_window(int first_w, std::uint16_t* out, int n);
  void set_source(FrameSource* src) {
    src_ = src;
    src_intact_ = src != nullptr && src->intact();
  }
  FrameFaults& faults() { return faults_; }
  // One latch tick: pulls the next frame from the source into the FIFO (applying faults).
  // Returns false once the source is exhausted (the latch stops: STATUS.RUNNING cleared).
  bool latch();
  bool running() const { return running_; }
  std::size_t level() const { return fifo_.size(); }
  const FpgaCounters& counters() const { return c_; }
  // Latest frame that entered the FIFO (what the motion controller's encoders look like).
  const FpgaFrame& last_frame() const {
    if (last_pending_) {
      parse_frame(last_bytes_, &last_);
      last_pending_ = false;
    }
    return last_;
  }
  bool have_last_frame() const { return have_last_; }

  std::uint16_t read16(std::uint16_t addr) override;
  void write16(std::uint16_t addr, std::uint16_t value) override;

 private:
  struct Entry {
    std::uint8_t bytes[kFrameBytes];
    std::uint64_t index;
  };
  // The latch FIFO: a ring of depth entries (a std::deque allocated and freed a block every few
  // frames). push_back only below the depth (push() checks).
  class Ring {
   public:
    explicit Ring(int depth) : e_(static_cast<std::size_t>(depth)) {}
    std::size_t size() const { return n_; }
    bool empty() const { return n_ == 0; }
    Entry& operator[](std::size_t i) {
      const std::size_t k = h_ + i;
      return e_[k < e_.size() ? k : k - e_.size()];
    }
    Entry& front() { return e_[h_]; }
    Entry& back() { return (*this)[n_ - 1]; }
    void push_back(const Entry& x) {
      ++n_;
      back() = x;
    }
    void pop_front() {
      if (++h_ == e_.size()) h_ = 0;
      --n_;
    }
    void clear() { h_ = n_ = 0; }

   private:
    std::vector<Entry> e_;
    std::size_t h_ = 0, n_ = 0;
  };
  void push(const Entry& e);
  std::uint16_t window_word(int w);  // word w of the head frame (FIFO not empty), read faults applied
  // Applies the faults keyed to frame n; false when none touched it (bytes unchanged, not checked).
  bool modify(std::uint64_t n, std::uint8_t bytes[kFrameBytes]);

  int depth_;
  FrameSource* src_ = nullptr;
  bool src_intact_ = false;
  FrameFaults faults_;
  Ring fifo_;
  bool running_ = true;
  bool overflow_ = false;
  bool flag_next_overflow_ = false;
  std::uint16_t drop_count_ = 0;
  std::uint64_t n_ = 0;
  bool have_held_ = false;
  Entry held_{};  // swap_with_next
  int head_pass_ = 0;  // read passes of the head frame
  // The head frame's read faults, looked up once per read pass (index, pass) instead of per word.
  std::uint64_t fault_cache_index_ = UINT64_MAX;
  int fault_cache_pass_ = -1;
  bool fault_torn_ = false, fault_flip_ = false;
  bool have_frozen_enc_ = false;
  std::uint32_t frozen_outer_ = 0, frozen_inner_ = 0, frozen_time_us_ = 0;
  mutable FpgaFrame last_{};
  mutable bool last_pending_ = false;  // last_bytes_ (an intact frame) not parsed into last_ yet
  std::uint8_t last_bytes_[kFrameBytes] = {};
  bool have_last_ = false;
  FpgaCounters c_;
};

}  // namespace rins::hal_emu
