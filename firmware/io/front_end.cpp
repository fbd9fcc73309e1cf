#include "io/front_end.h"

namespace rins {
namespace io {

bool FrontEnd::configure(const FrontEndConfig& cfg) {
  if (cfg.piga_counter_bits < 8 || cfg.piga_counter_bits > 32) return false;
  if (cfg.fog_delay_samples < 0 || cfg.fog_delay_samples > kMaxFogDelay) return false;
  if (cfg.max_bridged_per_cycle < 0 || cfg.max_bridged_per_cycle > kSamplesPerCycle) return false;
  PulseCounter probe;
  probe.configure(cfg.piga_counter_bits);
  if (cfg.max_pulses_per_sample <= 0 || cfg.max_pulses_per_sample > probe.max_unambiguous()) return false;
  if (!(cfg.fog_lsb_rad > 0.0)) return false;
  if (cfg.max_fog_counts_per_sample <= 0 || cfg.max_encoder_step == 0u || cfg.fog_stuck_samples < 0) return false;
  if (cfg.max_hold_samples < 0 || cfg.max_hold_samples > kMaxHoldSamples) return false;
  for (int i = 0; i < 3; ++i)
    if (!(cfg.piga_lsb_mps[i] > 0.0)) return false;
  cfg_ = cfg;
  for (int i = 0; i < 3; ++i) counter_[i].configure(cfg.piga_counter_bits);
  reset();
  return true;
}

void FrontEnd::reset() {
  for (int i = 0; i < 3; ++i) {
    counter_[i].reset();
    last_fog_[i] = 0;
    fog_total_[i] = 0;
    piga_out_[i] = 0;
    piga_extra_[i] = rate_acc_[i] = rate_pulses_[i] = run_held_[i] = credit_pulses_[i] = 0;
  }
  rate_acc_samples_ = rate_samples_ = credit_samples_ = 0;
  line_len_ = 0;
  line_head_ = 0;
  missing_run_ = 0;
  have_last_ = false;
  last_seq_ = 0;
  last_time_us_ = 0;
  last_enc_outer_ = last_enc_inner_ = 0;
  enc_held_samples_ = 0;
  for (int i = 0; i < 3; ++i) last_raw_fog_[i] = raw_fog_run_[i] = 0;
  c_ = FrontEndCounters();
}

std::int64_t FrontEnd::piga_in_line(int axis) const {
  std::int64_t s = 0;
  for (int k = 0; k < line_len_; ++k) s += line_[(line_head_ + k) % (kMaxFogDelay + 1)].pulses[axis];
  return s;
}

namespace {
std::int64_t floor_div(std::int64_t a, std::int64_t b) {  // b > 0
  const std::int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}
}  // namespace

void FrontEnd::note_rate(const std::int64_t d[3], int span) {
  if (span < 1 || span > kSamplesPerCycle) return;  // keeps |pulses| x samples far inside int64
  for (int i = 0; i < 3; ++i) rate_acc_[i] += d[i];
  rate_acc_samples_ += span;
  if (rate_acc_samples_ < kSamplesPerCycle) return;
  for (int i = 0; i < 3; ++i) {
    rate_pulses_[i] = rate_acc_[i];
    rate_acc_[i] = 0;
  }
  rate_samples_ = rate_acc_samples_;
  rate_acc_samples_ = 0;
}

std::int32_t FrontEnd::held_pulses(int axis) const {
  // Sample k of the run gets floor((k+1) P / N) - floor(k P / N): the rate P / N, quantisation kept.
  const std::int64_t k = missing_run_;
  if (rate_samples_ == 0 || k >= cfg_.max_hold_samples) return 0;
  const std::int64_t p = rate_pulses_[axis];
  return static_cast<std::int32_t>(floor_div((k + 1) * p, rate_samples_) - floor_div(k * p, rate_samples_));
}

bool FrontEnd::push_next(const Slot& slot, AlignedSample* out) {
  const FpgaFrame& f = slot.frame;
  // The steady state (the usual sample): the next frame after a present one, none missing, no FPGA
  // flag, all three FOG status words valid, no encoder hold (the delay line full or priming). push_slot's path
  // for it, with its 64-bit span products and the flag tests of the other cases left out; anything
  // else is left to push_slot (nothing has been changed yet when this returns false).
  if (!have_last_ || missing_run_ != 0 || enc_held_samples_ != 0u || f.flags != 0u ||
      static_cast<std::uint16_t>(f.seq - last_seq_) != 1u ||
      (f.fog_status[0] & f.fog_status[1] & f.fog_status[2] & 1u) == 0u)
    return false;
  constexpr int kRing = kMaxFogDelay + 1;
  const int tail = line_head_ + line_len_;
  LineEntry& e = line_[tail < kRing ? tail : tail - kRing];
  const std::int32_t bound = cfg_.max_pulses_per_sample;  // span 1: unambiguous (configure())
  bool overrange = false;
  std::int64_t d[3];
  for (int i = 0; i < 3; ++i) {
    bool upper = false;
    const std::int32_t di = counter_[i].update32_next(f.piga_count[i], &upper);  // (have_last_: a reference)
    if (upper) ++c_.counter_upper_bits;
    if (di > bound || di < -bound) overrange = true;
    d[i] = di;
    e.pulses[i] = di;
  }
  std::uint16_t ef = 0;
  if (overrange) ef |= kSamplePigaOverrange;
  else note_rate(d, 1);
  const auto step = [](std::uint32_t a, std::uint32_t b) {
    const std::uint32_t diff = a - b;
    return diff < 0x80000000u ? diff : 0u - diff;
  };
  const bool stale = f.enc_outer_age_us > cfg_.encoder_max_age_us || f.enc_inner_age_us > cfg_.encoder_max_age_us;
  if (step(f.enc_outer, last_enc_outer_) > cfg_.max_encoder_step ||
      step(f.enc_inner, last_enc_inner_) > cfg_.max_encoder_step) {
    e.enc_outer = last_enc_outer_;  // (and last_enc_* stay)
    e.enc_inner = last_enc_inner_;
    ef |= kSampleEncoderStale | kSampleImplausible;
    ++c_.encoder_implausible_samples;
    enc_held_samples_ = 1u;
  } else {
    e.enc_outer = last_enc_outer_ = f.enc_outer;
    e.enc_inner = last_enc_inner_ = f.enc_inner;
    enc_held_samples_ = stale ? 1u : 0u;
  }
  if (stale) ef |= kSampleEncoderStale;
  e.time_us = last_time_us_ = f.time_us;
  e.seq = slot.seq;  // (== f.seq: a frame is placed by its seq)
  last_seq_ = f.seq;
  e.flags = ef;
  bool implausible = false, stuck = false;
  const std::int32_t max_fog = cfg_.max_fog_counts_per_sample, stuck_n = cfg_.fog_stuck_samples;
  for (int i = 0; i < 3; ++i) {
    const std::int32_t c = f.fog_counts[i];
    if (c > max_fog || c < -max_fog) implausible = true;
    if (c == last_raw_fog_[i]) {
      if (raw_fog_run_[i] < 0x7FFFFFFF) ++raw_fog_run_[i];
    } else {
      raw_fog_run_[i] = 1;
      last_raw_fog_[i] = c;
    }
    if (stuck_n > 0 && raw_fog_run_[i] >= stuck_n) stuck = true;
  }
  std::uint16_t fog_flags = 0;
  if (implausible || stuck) {
    if (implausible) ++c_.fog_implausible_samples;
    if (stuck) ++c_.fog_stuck_samples;
    fog_flags = kSampleImplausible | kSampleFogBridged;
  } else {
    for (int i = 0; i < 3; ++i) last_fog_[i] = f.fog_counts[i];
  }
  push_and_pop(e, last_fog_, fog_flags, out);
  return true;
}

void FrontEnd::push_and_pop(const LineEntry& e, const std::int32_t fog[3], std::uint16_t fog_flags,
                            AlignedSample* out) {
  constexpr int kRing = kMaxFogDelay + 1;
  ++line_len_;
  if (line_len_ > cfg_.fog_delay_samples) {
    const LineEntry& o = line_[line_head_];
    for (int i = 0; i < 3; ++i) {
      out->fog_counts[i] = fog[i];
      out->piga_pulses[i] = o.pulses[i];
    }
    out->enc_outer = o.enc_outer;
    out->enc_inner = o.enc_inner;
    out->time_us = o.time_us;
    out->seq = o.seq;
    out->flags = static_cast<std::uint16_t>(o.flags | fog_flags);
    line_head_ = line_head_ + 1 < kRing ? line_head_ + 1 : 0;
    --line_len_;
  } else {  // priming: nothing leaves the line yet
    for (int i = 0; i < 3; ++i) {
      out->piga_pulses[i] = 0;
      out->fog_counts[i] = 0;
    }
    out->enc_outer = e.enc_outer;
    out->enc_inner = e.enc_inner;
    out->time_us = e.time_us;
    out->seq = e.seq;
    out->flags = kSamplePriming;
  }
}

void FrontEnd::push_slot(const Slot& slot, AlignedSample* out) {
  if (slot.present && push_next(slot, out)) return;
  constexpr int kRing = kMaxFogDelay + 1;
  // The new entry is built in place at the line's tail (a free entry: line_len_ <= fog_delay_samples
  // < kRing before the push; the back-fill below touches only the entries before it).
  const int tail = line_head_ + line_len_;  // < 2 kRing: a compare instead of a division
  LineEntry& e = line_[tail < kRing ? tail : tail - kRing];
  std::uint16_t fog_flags = 0;
  std::int32_t fog[3] = {last_fog_[0], last_fog_[1], last_fog_[2]};
  e.seq = slot.seq;
  if (slot.present) {
    const FpgaFrame& f = slot.frame;
    const std::uint16_t ff = f.flags;
    // Span of this counter difference in samples (gap + 1), from the sequence numbers.
    const int span = have_last_ ? static_cast<int>(static_cast<std::uint16_t>(f.seq - last_seq_)) : 1;
    std::int64_t d[3];
    bool ambiguous = false, overrange = (ff & kFlagPigaOverrange) != 0u;
    const int gap = span - 1;  // frames lost since the last present one
    if (span == 1 && missing_run_ == 0) {
      // The next frame, none missing (the usual case; also the first frame): the general path below
      // reduces to this. The bound is max_pulses_per_sample, which configure() keeps unambiguous;
      // nothing in the line to fill, no credit, run_held_ is 0 while missing_run_ is.
      const std::int32_t bound = cfg_.max_pulses_per_sample;
      for (int i = 0; i < 3; ++i) {
        bool upper = false;
        const std::int32_t di = counter_[i].update32(f.piga_count[i], &upper);
        if (upper) ++c_.counter_upper_bits;
        if (di > bound || di < -bound) overrange = true;
        d[i] = di;
        e.pulses[i] = di;
      }
    } else {
      const std::int64_t bound = static_cast<std::int64_t>(cfg_.max_pulses_per_sample) * (span < 1 ? 1 : span);
      ambiguous = bound > counter_[0].max_unambiguous();  // the three counters have one width
      for (int i = 0; i < 3; ++i) {
        bool upper = false;
        d[i] = counter_[i].update(f.piga_count[i], &upper);
        if (upper) ++c_.counter_upper_bits;
        if (d[i] > bound || d[i] < -bound) overrange = true;
      }
    }
    if (gap == 0 && missing_run_ == 0) {
      // done above
    } else if (have_last_ && missing_run_ > gap) {
      // The stream stalled: no counter covers the missing time. Samples the stream ran ahead before
      // (credit) cover the first ones: their pulses replace the held ones (the difference on this
      // sample); the held rates of the rest stay (extrapolated).
      const std::int64_t stalled = missing_run_ - gap;
      const std::int64_t covered = credit_samples_ < stalled ? credit_samples_ : stalled;
      for (int i = 0; i < 3; ++i) {
        const std::int64_t paid = credit_samples_ > 0 ? credit_pulses_[i] * covered / credit_samples_ : 0;
        const std::int64_t held = run_held_[i] * covered / missing_run_;
        credit_pulses_[i] -= paid;
        piga_extra_[i] += run_held_[i] - held;
        e.pulses[i] = static_cast<std::int32_t>(d[i] + paid - held);
      }
      credit_samples_ -= static_cast<std::int32_t>(covered);
      c_.extrapolated_samples += static_cast<std::uint32_t>(stalled - covered);
    } else {
      // Frames lost: d carries their pulses. What the missing samples still in the line (the newest
      // missing_run_ ones) held is replaced, what those that left it handed out is deducted, and the
      // rest is spread evenly over them and this one.
      // A gap longer than the missing run (a forward jump: the stream runs ahead of the cycle clock)
      // covers samples still to come: their share of d is kept as credit for the stall that follows.
      const int fill = missing_run_ < line_len_ ? missing_run_ : line_len_;
      const int parts = fill + 1;
      const std::int64_t ahead = gap - missing_run_;
      const bool credit = ahead > 0 && credit_samples_ + ahead <= cfg_.max_hold_samples;
      if (credit) credit_samples_ += static_cast<std::int32_t>(ahead);
      for (int i = 0; i < 3; ++i) {
        std::int64_t in_line = 0;
        for (int k = 0; k < fill; ++k) in_line += line_[(line_head_ + line_len_ - 1 - k) % kRing].pulses[i];
        const std::int64_t later = credit ? d[i] * ahead / (gap + 1) : 0;
        credit_pulses_[i] += later;
        const std::int64_t rest = d[i] - later - (run_held_[i] - in_line);
        if (fill == 0) {  // no missing entry in the line (the usual case): no 64-bit division
          e.pulses[i] = static_cast<std::int32_t>(rest);
          continue;
        }
        const std::int64_t share = rest / parts;  // truncation toward zero; remainder on this sample
        for (int k = 0; k < fill; ++k) line_[(line_head_ + line_len_ - 1 - k) % kRing].pulses[i] = static_cast<std::int32_t>(share);
        e.pulses[i] = static_cast<std::int32_t>(rest - share * fill);
      }
    }
    if (missing_run_ != 0)
      for (int i = 0; i < 3; ++i) run_held_[i] = 0;  // (always 0 while missing_run_ is)
    if (!overrange && !ambiguous) note_rate(d, span);
    e.time_us = f.time_us;
    std::uint16_t ef = 0;
    // Encoder step since the last plausible reading, at most max_encoder_step per sample since it (so a
    // real move during a stale or implausible stretch is accepted once the gimbal could have made it).
    const std::uint64_t enc_span = static_cast<std::uint64_t>(span < 1 ? 1 : span) + enc_held_samples_;
    const auto step = [](std::uint32_t a, std::uint32_t b) {
      const std::uint32_t diff = a - b;
      return diff < 0x80000000u ? diff : 0u - diff;
    };
    bool enc_jump = false;
    if (have_last_) {
      const std::uint32_t so = step(f.enc_outer, last_enc_outer_), si = step(f.enc_inner, last_enc_inner_);
      if (enc_span == 1u) {  // the usual case: the bound in 32 bits
        enc_jump = so > cfg_.max_encoder_step || si > cfg_.max_encoder_step;
      } else {
        const std::uint64_t step_bound = static_cast<std::uint64_t>(cfg_.max_encoder_step) * enc_span;
        enc_jump = so > step_bound || si > step_bound;
      }
    }
    if (enc_jump) {
      e.enc_outer = last_enc_outer_;
      e.enc_inner = last_enc_inner_;
      ef |= kSampleEncoderStale | kSampleImplausible;
      ++c_.encoder_implausible_samples;
      enc_held_samples_ = enc_span < kMaxEncHeldSamples ? static_cast<std::uint32_t>(enc_span) : kMaxEncHeldSamples;
    } else {
      e.enc_outer = f.enc_outer;
      e.enc_inner = f.enc_inner;
    }
    // A reading the FPGA flags stale (or too old) is not fresh: the hold keeps counting through it.
    const bool stale = (ff & kFlagEncoderStale) != 0u || f.enc_outer_age_us > cfg_.encoder_max_age_us ||
                       f.enc_inner_age_us > cfg_.encoder_max_age_us;
    if (!enc_jump)
      enc_held_samples_ = !stale ? 0u : (enc_span < kMaxEncHeldSamples ? static_cast<std::uint32_t>(enc_span) : kMaxEncHeldSamples);
    if (overrange) ef |= kSamplePigaOverrange;
    if (ambiguous && missing_run_ > 0) ef |= kSamplePulseAmbiguous;
    if (stale) ef |= kSampleEncoderStale;
    if ((ff & kFlagSerialError) != 0u) ef |= kSampleSerialError;
    if ((ff & kFlagFifoOverflow) != 0u) ef |= kSampleFifoOverflow;
    e.flags = ef;
    // FOG: valid status (bit0) on all three and no FPGA FOG-invalid flag, else hold the last good.
    const bool fog_ok0 = (ff & kFlagFogInvalid) == 0u &&
                         (f.fog_status[0] & f.fog_status[1] & f.fog_status[2] & 1u) != 0u;
    bool fog_ok = fog_ok0;
    bool implausible = false, stuck = false;
    for (int i = 0; i < 3; ++i) {
      const std::int32_t c = f.fog_counts[i];
      if (c > cfg_.max_fog_counts_per_sample || c < -cfg_.max_fog_counts_per_sample) implausible = true;
      if (have_last_ && c == last_raw_fog_[i]) {
        if (raw_fog_run_[i] < 0x7FFFFFFF) ++raw_fog_run_[i];
      } else {
        raw_fog_run_[i] = 1;
      }
      last_raw_fog_[i] = c;
      if (cfg_.fog_stuck_samples > 0 && raw_fog_run_[i] >= cfg_.fog_stuck_samples) stuck = true;
    }
    if (implausible) ++c_.fog_implausible_samples;
    if (stuck) ++c_.fog_stuck_samples;
    if (fog_ok && (implausible || stuck)) {
      fog_ok = false;
      fog_flags |= kSampleImplausible | kSampleFogBridged;
    } else if (!fog_ok) {
      fog_flags |= kSampleFogInvalid | kSampleFogBridged;
    }
    if (fog_ok) {
      for (int i = 0; i < 3; ++i) fog[i] = last_fog_[i] = f.fog_counts[i];
    }
    have_last_ = true;
    last_seq_ = f.seq;
    last_time_us_ = f.time_us;
    last_enc_outer_ = e.enc_outer;
    last_enc_inner_ = e.enc_inner;
    missing_run_ = 0;
  } else {
    // The last rate until the next frame tells whether frames were lost (then it is replaced).
    for (int i = 0; i < 3; ++i) {
      e.pulses[i] = held_pulses(i);
      run_held_[i] += e.pulses[i];
    }
    if (rate_samples_ > 0) {  // no rate yet before the first frames: nothing to hold
      if (missing_run_ < cfg_.max_hold_samples) ++c_.held_samples;
      else ++c_.hold_exceeded_samples;
    }
    e.enc_outer = last_enc_outer_;
    e.enc_inner = last_enc_inner_;
    last_time_us_ += 250u;  // nominal sample period, us
    e.time_us = last_time_us_;
    e.flags = kSamplePigaBridged;
    fog_flags |= kSampleFogBridged;
    if (missing_run_ < (1 << 30)) ++missing_run_;  // saturates after ~3 days without a frame
  }
  push_and_pop(e, fog, fog_flags, out);  // e is in the delay line
}

void FrontEnd::process(const Slot in[kSamplesPerCycle], std::uint16_t take_flags, AlignedCycle* out) {
  std::uint16_t cf = 0;
  int bridged = 0;
  if ((take_flags & kTakeResync) != 0u) cf |= kCycleResync;
  if ((take_flags & kTakeOverflow) != 0u) cf |= kCycleOverflow;
  for (int k = 0; k < kSamplesPerCycle; ++k) push_slot(in[k], &out->s[k]);
  // Flags are final only now: a later frame of the cycle can back-fill earlier missing PIGA entries,
  // but those entries are still in the delay line (they leave it 16 samples later), so what left the
  // line in this cycle is final.
  // Totals of what left the line, per axis over the cycle (two 64-bit sums kept in registers).
  for (int i = 0; i < 3; ++i) {
    std::int64_t fog = 0, piga = 0;
    for (int k = 0; k < kSamplesPerCycle; ++k) {
      fog += out->s[k].fog_counts[i];
      piga += out->s[k].piga_pulses[i];
    }
    fog_total_[i] += fog;
    piga_out_[i] += piga;
  }
  for (int k = 0; k < kSamplesPerCycle; ++k) {
    const std::uint16_t f = out->s[k].flags;
    if (f == 0u) continue;  // the usual sample
    if ((f & kSamplePriming) != 0u) cf |= kCyclePriming;
    if ((f & (kSampleFogBridged | kSamplePigaBridged)) != 0u) ++bridged;
    if ((f & kSampleFogInvalid) != 0u) {
      cf |= kCycleFogInvalid;
      ++c_.fog_invalid_samples;
    }
    if ((f & kSampleEncoderStale) != 0u) {
      cf |= kCycleEncoderStale;
      ++c_.encoder_stale_samples;
    }
    if ((f & kSamplePigaOverrange) != 0u) {
      cf |= kCyclePigaOverrange;
      ++c_.piga_overrange_samples;
    }
    if ((f & kSamplePulseAmbiguous) != 0u) {
      cf |= kCyclePulseAmbiguous;
      ++c_.pulse_ambiguous;
    }
    if ((f & kSampleSerialError) != 0u) cf |= kCycleSerialError;
    if ((f & kSampleImplausible) != 0u) cf |= kCycleImplausible;
    if ((f & kSampleFifoOverflow) != 0u) cf |= kCycleOverflow;
  }
  if (bridged > 0) cf |= kCycleBridged;
  if (bridged > cfg_.max_bridged_per_cycle || (cf & (kCyclePriming | kCycleResync | kCyclePulseAmbiguous)) != 0u)
    cf |= kCycleInvalid;
  out->flags = cf;
  out->n_bridged = static_cast<std::uint8_t>(bridged);
  ++c_.cycles;
  if ((cf & kCycleInvalid) != 0u) ++c_.invalid_cycles;
  if (bridged > 0) ++c_.bridged_cycles;
  c_.bridged_samples += static_cast<std::uint32_t>(bridged);
}

}  // namespace io
}  // namespace rins
