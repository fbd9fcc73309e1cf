#include "hal_emu/fpga_model.h"

#include <cstring>

namespace rins::hal_emu {

namespace fpga = hal::fpga;

bool FpgaModel::modify(std::uint64_t n, std::uint8_t bytes[kFrameBytes]) {
  // No fault touches frame n: the bytes pass unchanged (and unchecked).
  if (!flag_next_overflow_ && n < faults_.seq_jump_at && !have_frozen_enc_ &&
      !(n >= faults_.stale_encoder_from && n < faults_.stale_encoder_to) &&
      (faults_.fog_invalid.empty() || faults_.fog_invalid.count(n) == 0) &&
      (faults_.corrupt_check.empty() || faults_.corrupt_check.count(n) == 0))
    return false;
  FpgaFrame f;
  const bool ok = decode_frame(bytes, &f) == FrameDecode::kOk;
  if (!ok) return true;  // source frame already damaged: pass through as is
  bool changed = false;
  if (flag_next_overflow_) {
    f.flags |= kFlagFifoOverflow;
    flag_next_overflow_ = false;
    changed = true;
  }
  if (n >= faults_.seq_jump_at) {
    f.seq = static_cast<std::uint16_t>(f.seq + faults_.seq_jump);
    f.seq_tail = static_cast<std::uint16_t>(f.seq_tail + faults_.seq_jump);
    changed = true;
  }
  if (faults_.fog_invalid.count(n)) {
    f.fog_status[0] = static_cast<std::uint16_t>(f.fog_status[0] & ~1u);
    changed = true;
  }
  if (n >= faults_.stale_encoder_from && n < faults_.stale_encoder_to) {
    if (!have_frozen_enc_) {
      have_frozen_enc_ = true;
      frozen_outer_ = f.enc_outer;
      frozen_inner_ = f.enc_inner;
      frozen_time_us_ = f.time_us - f.enc_outer_age_us;
    }
    f.enc_outer = frozen_outer_;
    f.enc_inner = frozen_inner_;
    const std::uint32_t age = f.time_us - frozen_time_us_;
    f.enc_outer_age_us = f.enc_inner_age_us = static_cast<std::uint16_t>(age > 0xFFFFu ? 0xFFFFu : age);
    if (age > faults_.stale_age_flag_us) f.flags |= kFlagEncoderStale;
    changed = true;
  } else {
    have_frozen_enc_ = false;
  }
  if (changed) {
    encode_frame(f, bytes);
    ++c_.faults_applied;
  }
  if (faults_.corrupt_check.count(n)) {
    bytes[5] ^= 0x10u;  // one bit of fog_counts[0]; the check word no longer matches
    ++c_.faults_applied;
  }
  return true;
}

void FpgaModel::push(const Entry& e) {
  if (static_cast<int>(fifo_.size()) >= depth_) {
    overflow_ = true;
    if (drop_count_ < 0xFFFFu) ++drop_count_;
    flag_next_overflow_ = true;
    ++c_.overflow_drops;
    return;
  }
  fifo_.push_back(e);  // the faults of frame e.index applied in place
  Entry& x = fifo_.back();
  const bool touched = modify(x.index, x.bytes);
  ++c_.pushed;
  if (src_intact_ && !touched) {  // an intact source frame, unchanged: parsed when asked for
    std::memcpy(last_bytes_, x.bytes, kFrameBytes);
    last_pending_ = true;
    have_last_ = true;
    return;
  }
  FpgaFrame f;
  if (decode_frame(x.bytes, &f) == FrameDecode::kOk) {
    last_ = f;
    last_pending_ = false;
    have_last_ = true;
  }
}

bool FpgaModel::latch() {
  if (!running_ || src_ == nullptr) return false;
  Entry e;
  if (!src_->next(e.bytes)) {
    running_ = false;
    if (have_held_) {
      push(held_);
      have_held_ = false;
    }
    return false;
  }
  e.index = n_++;
  ++c_.latched;
  if (faults_.drop.empty() && faults_.swap_with_next.empty() && faults_.repeat.empty() && !have_held_) {
    push(e);  // no stream fault injected (the usual case): the branches below reduce to this
    return true;
  }
  if (faults_.drop.count(e.index)) {
    ++c_.faults_applied;
  } else if (faults_.swap_with_next.count(e.index) && !have_held_) {
    held_ = e;
    have_held_ = true;
    ++c_.faults_applied;
  } else {
    push(e);
    if (faults_.repeat.count(e.index)) {
      push(e);
      ++c_.faults_applied;
    }
    if (have_held_) {
      push(held_);
      have_held_ = false;
    }
  }
  return true;
}

std::uint16_t FpgaModel::read16(std::uint16_t addr) {
  if (addr >= fpga::kRegWindow && addr < fpga::kRegWindow + fpga::kWindowWords) {
    ++c_.word_reads;
    if (fifo_.empty()) return 0;
    return window_word(addr - fpga::kRegWindow);
  }
  switch (addr) {
    case fpga::kRegId:
      return fpga::kFpgaId;
    case fpga::kRegStatus: {
      std::uint16_t s = 0;
      if (overflow_) s |= fpga::kStatusOverflow;
      if (running_) s |= fpga::kStatusRunning;
      if (!fifo_.empty()) s |= fpga::kStatusNotEmpty;
      overflow_ = false;  // clear on read
      return s;
    }
    case fpga::kRegFifoLevel:
      return static_cast<std::uint16_t>(fifo_.size());
    case fpga::kRegDropCount: {
      const std::uint16_t d = drop_count_;
      drop_count_ = 0;  // clear on read
      return d;
    }
    case fpga::kRegFifoDepth:
      return static_cast<std::uint16_t>(depth_);
    default:
      break;
  }
  return 0;  // unmapped: reads 0
}

std::uint16_t FpgaModel::window_word(int w) {
  if (w == 0) ++head_pass_;
  const Entry& h = fifo_.front();
  const std::uint8_t* b = h.bytes;
  std::uint8_t tmp[kFrameBytes];
  if (fault_cache_index_ != h.index || fault_cache_pass_ != head_pass_) {  // once per read pass
    fault_cache_index_ = h.index;
    fault_cache_pass_ = head_pass_;
    const bool any = !faults_.torn_always.empty() || !faults_.torn_once.empty() || !faults_.corrupt_read_once.empty();
    fault_torn_ = any && ((faults_.torn_always.count(h.index) != 0) ||
                          (faults_.torn_once.count(h.index) != 0 && head_pass_ <= 1));
    fault_flip_ = any && faults_.corrupt_read_once.count(h.index) != 0 && head_pass_ <= 1;
  }
  if (fault_torn_ && w >= 16) {
    // The second half of the window was updated by the next sample before it was read: take that
    // half from the next frame in the FIFO, or from this frame with seq_tail advanced.
    if (fifo_.size() > 1) {
      b = fifo_[1].bytes;
    } else {
      std::memcpy(tmp, h.bytes, kFrameBytes);
      tmp[56] = static_cast<std::uint8_t>(tmp[56] + 1u);
      b = tmp;
    }
  }
  std::uint16_t v = static_cast<std::uint16_t>(b[2 * w] | (b[2 * w + 1] << 8));
  if (w == 3 && fault_flip_) v ^= 0x0100u;
  return v;
}

void FpgaModel::read_window(int first_w, std::uint16_t* out, int n) {
  c_.word_reads += static_cast<std::uint64_t>(n);
  if (fifo_.empty()) {
    for (int i = 0; i < n; ++i) out[i] = 0;
    return;
  }
  if (n <= 0) return;
  const std::uint16_t w0 = window_word(first_w);  // the read pass and the head frame's faults
  if (fault_torn_ || fault_flip_) {
    out[0] = w0;
    for (int i = 1; i < n; ++i) out[i] = window_word(first_w + i);
    return;
  }
  const std::uint8_t* b = fifo_.front().bytes;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  // The frame's bytes are its little-endian words: one copy of the whole window, w0 included (it is
  // the frame's word when no fault is set), so that wide loads of it are forwarded from the copy's
  // stores (a load spanning a 2-byte store and a wider one waits for both to retire).
  std::memcpy(out, b + 2 * first_w, 2 * static_cast<std::size_t>(n));
#else
  out[0] = w0;
  for (int i = 1; i < n; ++i) {
    const int w = first_w + i;
    out[i] = static_cast<std::uint16_t>(b[2 * w] | (b[2 * w + 1] << 8));
  }
#endif
}

void FpgaModel::write16(std::uint16_t addr, std::uint16_t value) {
  if (addr != fpga::kRegCtrl) return;
  if ((value & fpga::kCtrlFifoReset) != 0u) {
    fifo_.clear();
    overflow_ = false;
    drop_count_ = 0;
    head_pass_ = 0;
    return;
  }
  if ((value & fpga::kCtrlPop) != 0u && !fifo_.empty()) {
    fifo_.pop_front();
    head_pass_ = 0;
    ++c_.popped;
  }
}

}  // namespace rins::hal_emu
