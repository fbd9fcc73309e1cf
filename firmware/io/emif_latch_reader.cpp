#include "io/emif_latch_reader.h"

namespace rins {
namespace io {

namespace fpga = hal::fpga;

const char* reader_fault_name(int kind) {
  switch (kind) {
    case kFaultBadFrame: return "bad_frame";
    case kFaultDuplicate: return "duplicate";
    case kFaultLate: return "late";
    case kFaultForwardJump: return "forward_jump";
    case kFaultLag: return "lag";
    case kFaultBackwardJump: return "backward_jump";
    case kFaultStray: return "stray";
    case kFaultOverflow: return "overflow";
    default: return "unknown";
  }
}

bool EmifLatchReader::probe() {
  const bool ok = emif_.read16(fpga::kRegId) == fpga::kFpgaId;
  if (!ok) ++c_.bad_fpga_id;
  return ok;
}

void EmifLatchReader::reset_fifo() {
  emif_.write16(fpga::kRegCtrl, fpga::kCtrlFifoReset);
  for (int i = 0; i < kSlotWindow; ++i) win_[i].present = false;
  head_ = 0;
  highest_off_ = -1;
  synced_ = false;
  resync_pending_ = false;
  take_flags_ = 0;
  have_last_ = false;
  for (std::uint32_t& w : seen_) w = 0u;
  cand_n_ = 0;
}

void EmifLatchReader::note(int kind, std::uint32_t n) {
  FaultStat& s = c_.fault[kind];
  if (s.count == 0u) s.first_cycle = c_.cycles_taken;
  s.last_cycle = c_.cycles_taken;
  s.count += n;
}

void EmifLatchReader::mark_seen(std::uint16_t seq) {
  const unsigned b = seq % static_cast<unsigned>(kSeenSpan);
  seen_[b / 32u] |= 1u << (b % 32u);
}

bool EmifLatchReader::seen(std::uint16_t seq) const {
  const unsigned b = seq % static_cast<unsigned>(kSeenSpan);
  return ((seen_[b / 32u] >> (b % 32u)) & 1u) != 0u;
}

EmifLatchReader::ReadResult EmifLatchReader::read_head(std::uint16_t words[kFrameWords]) {
  static_assert(fpga::kWindowWords == kFrameWords, "the window holds one frame");
  emif_.read_words16(fpga::kRegWindow, words, fpga::kWindowWords);
  const FrameDecode first = check_frame_words(words);
  FrameDecode r = first;
  for (int attempt = 1; attempt <= max_rereads_ && r != FrameDecode::kOk; ++attempt) {
    emif_.read_words16(fpga::kRegWindow, words, fpga::kWindowWords);
    r = check_frame_words(words);
  }
  emif_.write16(fpga::kRegCtrl, fpga::kCtrlPop);
  if (r == FrameDecode::kOk) {
    if (first == FrameDecode::kTorn) ++c_.torn_recovered;
    else if (first != FrameDecode::kOk) ++c_.check_recovered;
    return ReadResult::kOk;
  }
  note(kFaultBadFrame);
  if (r == FrameDecode::kTorn) ++c_.torn_lost;
  else if (r == FrameDecode::kBadCheck) ++c_.bad_check;
  else ++c_.bad_sync;
  return ReadResult::kDropped;
}

void EmifLatchReader::sync_to_newest(std::uint16_t newest_seq) {
  // Cycle phase: the newest frame is the last sample of the next cycle.
  const std::uint16_t base = static_cast<std::uint16_t>(newest_seq - (kSamplesPerCycle - 1));
  // Keep frames already in the window that fall in the new cycle (at most one per offset, so at most
  // kSamplesPerCycle), drop the rest. (FpgaFrame has no initialisers: no clearing of the buffer.)
  FpgaFrame keep[kSamplesPerCycle];
  int keep_off[kSamplesPerCycle];
  int n_keep = 0;
  for (int i = 0; i < kSlotWindow; ++i) {
    Slot& s = win_[i];
    if (!s.present) continue;
    const std::uint16_t off = static_cast<std::uint16_t>(s.seq - base);
    if (off < kSamplesPerCycle && n_keep < kSamplesPerCycle) {
      keep[n_keep] = s.frame;
      keep_off[n_keep++] = off;
    } else {
      ++c_.skipped_at_sync;
    }
    s.present = false;
  }
  head_ = 0;
  next_seq_ = base;
  highest_off_ = -1;
  for (int i = 0; i < n_keep; ++i) {
    const int off = keep_off[i];
    Slot& d = win_[off];
    d.present = true;
    d.seq = static_cast<std::uint16_t>(base + off);
    d.frame = keep[i];
    if (off > highest_off_) highest_off_ = off;
  }
}

Slot* EmifLatchReader::accept(std::uint16_t seq, int off) {
  Slot& s = win_[static_cast<unsigned>(head_ + off) & (kSlotWindow - 1u)];
  if (s.present) {  // the seq memory says new, the slot says otherwise: keep the first copy
    ++c_.repeats;
    note(kFaultDuplicate);
    return nullptr;
  }
  s.present = true;
  s.seq = seq;
  ++c_.frames_accepted;
  if (off < highest_off_) ++c_.reordered;
  else highest_off_ = off;
  if (have_last_ && static_cast<std::uint16_t>(seq - last_seq_) < 0x8000u) {
    // Newer than the last accepted seq: forget what the seq memory held for the seqs in between.
    const std::uint16_t d = static_cast<std::uint16_t>(seq - last_seq_);
    if (d == 1u) {
      // The next seq (the usual frame): its bit is cleared and set again below.
    } else if (d >= kSeenSpan) {
      for (std::uint32_t& w : seen_) w = 0u;
    } else {
      for (std::uint16_t k = 1; k <= d; ++k) {  // at most kSeenSpan - 1 seqs
        const unsigned bit = static_cast<std::uint16_t>(last_seq_ + k) % static_cast<unsigned>(kSeenSpan);
        seen_[bit / 32u] &= ~(1u << (bit % 32u));
      }
    }
    last_seq_ = seq;
  } else if (!have_last_) {
    for (std::uint32_t& w : seen_) w = 0u;
    last_seq_ = seq;
    have_last_ = true;
  }
  mark_seen(seq);
  return &s;
}

void EmifLatchReader::put(const FpgaFrame& f, int off) {
  Slot* s = accept(f.seq, off);
  if (s != nullptr) s->frame = f;
}

void EmifLatchReader::drop_candidates() {
  if (cand_n_ == 0) return;
  const std::uint32_t n = static_cast<std::uint32_t>(cand_n_);
  if (cand_kind_ == kFaultLag) {  // newer than the last accepted frame, but its cycle was taken: late
    c_.late += n;
    note(kFaultLate, n);
  } else {
    c_.stray += n;
    note(kFaultStray, n);
  }
  cand_n_ = 0;
}

void EmifLatchReader::candidate(const FpgaFrame& f, int kind) {
  if (cand_n_ > 0 && f.seq == static_cast<std::uint16_t>(cand_[cand_n_ - 1].seq + 1u)) {
    cand_[cand_n_++] = f;
  } else {
    drop_candidates();
    cand_[0] = f;
    cand_n_ = 1;
    cand_kind_ = kind;
  }
  if (cand_n_ < kResyncRun) return;
  // kResyncRun consecutive frames: the stream is here now. Resynchronise on them.
  ++c_.resyncs;
  note(cand_kind_);
  resync_pending_ = true;
  for (int i = 0; i < kSlotWindow; ++i) win_[i].present = false;
  head_ = 0;
  highest_off_ = -1;
  next_seq_ = cand_[0].seq;
  have_last_ = false;  // the run starts a new seq reference
  for (int i = 0; i < cand_n_; ++i) put(cand_[i], i);
  cand_n_ = 0;
}

void EmifLatchReader::place_words(const std::uint16_t w[kFrameWords]) {
  const std::uint16_t seq = w[1];
  if ((w[11] & kFlagFifoOverflow) != 0u) take_flags_ |= kTakeOverflow;  // the frame's flags word
  // Accepted: decoded straight into its slot (no intermediate frame, no copy).
  const auto put_words = [this, w, seq](int off) {
    Slot* s = accept(seq, off);
    if (s != nullptr) parse_frame_words(w, &s->frame);
  };
  const auto to_candidate = [this, w](int kind) {
    FpgaFrame f;
    parse_frame_words(w, &f);
    candidate(f, kind);
  };
  if (!have_last_) {  // first frame after boot/reset
    next_seq_ = seq;
    head_ = 0;
    highest_off_ = -1;
    put_words(0);
    return;
  }
  const std::uint16_t ahead = static_cast<std::uint16_t>(seq - last_seq_);
  const std::uint16_t off = static_cast<std::uint16_t>(seq - next_seq_);
  if (ahead == 0u || ahead >= 0x8000u) {  // at or behind the last accepted frame
    const std::uint16_t back = static_cast<std::uint16_t>(last_seq_ - seq);
    if (back < kSeenSpan) {
      if (seen(seq)) {
        ++c_.repeats;
        note(kFaultDuplicate);
      } else if (off < kSlotWindow) {
        put_words(off);  // reordered, in time
      } else {
        ++c_.late;
        note(kFaultLate);
      }
      return;
    }
    to_candidate(kFaultBackwardJump);
    return;
  }
  if (off < kSlotWindow) {
    drop_candidates();
    put_words(off);
    return;
  }
  to_candidate(off < 0x8000u ? kFaultForwardJump : kFaultLag);
}

int EmifLatchReader::poll() {
  ++c_.polls;
  const std::uint16_t status = emif_.read16(fpga::kRegStatus);  // clear-on-read
  if ((status & fpga::kStatusOverflow) != 0u) {
    ++c_.overflow_events;
    note(kFaultOverflow);
    take_flags_ |= kTakeOverflow;
    c_.fpga_dropped += emif_.read16(fpga::kRegDropCount);  // clear-on-read
  }
  std::uint16_t level = emif_.read16(fpga::kRegFifoLevel);
  if (level > c_.fifo_level_max) c_.fifo_level_max = level;
  if (level > kMaxFramesPerPoll) level = kMaxFramesPerPoll;
  int accepted = 0;
  for (int i = 0; i < level; ++i) {
    alignas(4) std::uint16_t words[kFrameWords];
    if (read_head(words) != ReadResult::kOk) continue;
    ++accepted;
    place_words(words);
  }
  if (have_last_ && (!synced_ || resync_pending_)) {
    sync_to_newest(last_seq_);
    synced_ = true;
    if (resync_pending_) take_flags_ |= kTakeResync;
    resync_pending_ = false;
  }
  return accepted;
}

std::uint16_t EmifLatchReader::take_cycle(Slot out[kSamplesPerCycle]) {
  for (int i = 0; i < kSamplesPerCycle; ++i) {
    Slot& s = win_[static_cast<unsigned>(head_ + i) & (kSlotWindow - 1u)];
    out[i] = s;
    out[i].seq = static_cast<std::uint16_t>(next_seq_ + i);
    if (!s.present) ++c_.missing;
    s.present = false;
  }
  if (!synced_) c_.missing -= kSamplesPerCycle;  // nothing expected before the first frame
  head_ = (head_ + kSamplesPerCycle) % kSlotWindow;
  next_seq_ = static_cast<std::uint16_t>(next_seq_ + kSamplesPerCycle);
  highest_off_ = highest_off_ >= kSamplesPerCycle ? highest_off_ - kSamplesPerCycle : -1;
  ++c_.cycles_taken;
  const std::uint16_t flags = take_flags_;
  take_flags_ = 0;
  return flags;
}

}  // namespace io
}  // namespace rins
