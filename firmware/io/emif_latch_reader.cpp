#include "io/emif_latch_reader.h"

namespace rins {
namespace io {

namespace fpga = hal::fpga;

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
  hist_ = 0;
  synced_ = false;
  resync_pending_ = false;
  take_flags_ = 0;
}

EmifLatchReader::ReadResult EmifLatchReader::read_head(FpgaFrame* f) {
  std::uint8_t bytes[kFrameBytes];
  FrameDecode first = FrameDecode::kOk;
  FrameDecode r = FrameDecode::kOk;
  for (int attempt = 0; attempt <= max_rereads_; ++attempt) {
    std::uint16_t words[fpga::kWindowWords];
    emif_.read_words16(fpga::kRegWindow, words, fpga::kWindowWords);
    for (std::uint16_t w = 0; w < fpga::kWindowWords; ++w) {
      bytes[2 * w] = static_cast<std::uint8_t>(words[w] & 0xFFu);
      bytes[2 * w + 1] = static_cast<std::uint8_t>(words[w] >> 8);
    }
    r = decode_frame(bytes, f);
    if (attempt == 0) first = r;
    if (r == FrameDecode::kOk) break;
  }
  emif_.write16(fpga::kRegCtrl, fpga::kCtrlPop);
  if (r == FrameDecode::kOk) {
    if (first == FrameDecode::kTorn) ++c_.torn_recovered;
    else if (first != FrameDecode::kOk) ++c_.check_recovered;
    return ReadResult::kOk;
  }
  if (r == FrameDecode::kTorn) ++c_.torn_lost;
  else if (r == FrameDecode::kBadCheck) ++c_.bad_check;
  else ++c_.bad_sync;
  return ReadResult::kDropped;
}

void EmifLatchReader::sync_to_newest(std::uint16_t newest_seq) {
  // Cycle phase: the newest frame is the last sample of the next cycle.
  const std::uint16_t base = static_cast<std::uint16_t>(newest_seq - (kSamplesPerCycle - 1));
  // Keep frames already in the window that fall in the new cycle, drop the rest.
  Slot keep[kSlotWindow];
  int n_keep = 0;
  for (int i = 0; i < kSlotWindow; ++i) {
    Slot& s = win_[i];
    if (!s.present) continue;
    const std::uint16_t off = static_cast<std::uint16_t>(s.seq - base);
    if (off < kSamplesPerCycle) keep[n_keep++] = s;
    else ++c_.skipped_at_sync;
    s.present = false;
  }
  head_ = 0;
  next_seq_ = base;
  highest_off_ = -1;
  hist_ = 0;
  for (int i = 0; i < n_keep; ++i) {
    const int off = static_cast<std::uint16_t>(keep[i].seq - base);
    win_[off] = keep[i];
    if (off > highest_off_) highest_off_ = off;
  }
}

void EmifLatchReader::place(const FpgaFrame& f) {
  if ((f.flags & kFlagFifoOverflow) != 0u) take_flags_ |= kTakeOverflow;
  const std::uint16_t off = static_cast<std::uint16_t>(f.seq - next_seq_);
  if (off < kSlotWindow) {
    Slot& s = win_[(head_ + off) % kSlotWindow];
    if (s.present) {
      ++c_.repeats;
      return;
    }
    s.present = true;
    s.seq = f.seq;
    s.frame = f;
    ++c_.frames_accepted;
    if (static_cast<int>(off) < highest_off_) ++c_.reordered;
    else highest_off_ = off;
    return;
  }
  const std::uint16_t behind = static_cast<std::uint16_t>(next_seq_ - f.seq);  // 1.. when behind
  if (behind >= 1u && behind <= 64u) {
    if ((hist_ >> (behind - 1u)) & 1u) ++c_.repeats;
    else ++c_.late;
    return;
  }
  if (off < 0x8000u) {
    // 64 or more samples ahead: the frames in between are gone. Resynchronise on this frame.
    ++c_.resyncs;
    resync_pending_ = true;
    for (int i = 0; i < kSlotWindow; ++i) win_[i].present = false;
    head_ = 0;
    highest_off_ = -1;
    next_seq_ = f.seq;
    win_[0].present = true;
    win_[0].seq = f.seq;
    win_[0].frame = f;
    highest_off_ = 0;
    ++c_.frames_accepted;
    return;
  }
  ++c_.late;  // far behind: a stale frame
}

int EmifLatchReader::poll() {
  ++c_.polls;
  const std::uint16_t status = emif_.read16(fpga::kRegStatus);  // clear-on-read
  if ((status & fpga::kStatusOverflow) != 0u) {
    ++c_.overflow_events;
    take_flags_ |= kTakeOverflow;
    c_.fpga_dropped += emif_.read16(fpga::kRegDropCount);  // clear-on-read
  }
  std::uint16_t level = emif_.read16(fpga::kRegFifoLevel);
  if (level > c_.fifo_level_max) c_.fifo_level_max = level;
  if (level > kMaxFramesPerPoll) level = kMaxFramesPerPoll;
  int accepted = 0;
  bool have_newest = false;
  std::uint16_t newest = 0;
  for (int i = 0; i < level; ++i) {
    FpgaFrame f;
    if (read_head(&f) != ReadResult::kOk) continue;
    ++accepted;
    if (!synced_) {
      // First frames after boot/reset: collect, then choose the cycle phase below.
      if (!have_newest) {
        next_seq_ = f.seq;
        head_ = 0;
      }
      if (!have_newest || static_cast<std::uint16_t>(f.seq - newest) < 0x8000u) newest = f.seq;
      have_newest = true;
    }
    const bool was_resync = resync_pending_;
    place(f);
    if (!was_resync && resync_pending_) {
      newest = f.seq;
      have_newest = true;
    } else if (resync_pending_ && static_cast<std::uint16_t>(f.seq - newest) < 0x8000u) {
      newest = f.seq;
    }
  }
  if (have_newest && (!synced_ || resync_pending_)) {
    sync_to_newest(newest);
    synced_ = true;
    if (resync_pending_) take_flags_ |= kTakeResync;
    resync_pending_ = false;
  }
  return accepted;
}

std::uint16_t EmifLatchReader::take_cycle(Slot out[kSamplesPerCycle]) {
  for (int i = 0; i < kSamplesPerCycle; ++i) {
    Slot& s = win_[(head_ + i) % kSlotWindow];
    out[i] = s;
    out[i].seq = static_cast<std::uint16_t>(next_seq_ + i);
    if (!s.present) ++c_.missing;
    hist_ = (hist_ << 1) | (s.present ? 1u : 0u);
    s.present = false;
  }
  if (!synced_) c_.missing -= kSamplesPerCycle;  // nothing expected before the first frame
  head_ = (head_ + kSamplesPerCycle) % kSlotWindow;
  next_seq_ = static_cast<std::uint16_t>(next_seq_ + kSamplesPerCycle);
  highest_off_ = highest_off_ >= kSamplesPerCycle ? highest_off_ - kSamplesPerCycle : -1;
  const std::uint16_t flags = take_flags_;
  take_flags_ = 0;
  return flags;
}

}  // namespace io
}  // namespace rins
