// The IMU front end: the 20 slots of a cycle (from EmifLatchReader) -> 20 aligned samples of integer
// FOG counts, PIGA pulses and encoder angles, every channel referring to the same 250 us interval
// (docs/firmware.md "Front end").
//
// FOG delay compensation: the FOG increments arrive kFogDelaySamples (16 = 4 ms) late, so the PIGA
// pulses, encoder angles and their flags go through a bounded delay line of that many samples and are
// paired with the FOG increment that arrives 16 samples later. The aligned sample's time stamp is the
// end of the PIGA interval. The residual lag (a fraction of a sample) is the filter's
// timing.accel_lag state.
//
// Recovery rule (documented, tested):
//  - A missing slot is bridged: its FOG increment holds the last good one, its PIGA pulses are first
//    the last measured rate (pulses per sample of the last >= 20 samples of present frames, for at
//    most max_hold_samples missing samples in a row, 0 beyond). When the next frame arrives and its
//    sequence gap covers the missing samples (frames lost), the counter difference across the gap
//    (which carries all pulses) minus what the missing samples already handed out is spread evenly
//    over the missing samples still in the delay line and that frame, remainder on the frame: no pulse
//    is lost. When the gap is shorter than the run of missing samples (the stream stalled: a
//    duplicated or swapped recording block, a resync behind the clock), no counter covers that time:
//    the held rates stay (extrapolated, counted in piga_extrapolated) and the difference goes on the
//    frame. A gap longer than the run (a forward jump: the stream ran ahead of the cycle clock, e.g. a
//    swapped block) keeps the share of the samples it ran ahead by as credit (at most
//    max_hold_samples), which replaces the held rates of the stall that follows (the late block).
//    Invariant: output pulses + pulses in the line + credit == counter total + extrapolated pulses.
//  - A FOG sample whose status word is not valid is bridged the same way (hold last good), and so is
//    an implausible one: a count above max_fog_counts_per_sample (the FOG's rate range), or a channel
//    stuck on one raw value for fog_stuck_samples samples in a row (longer than its noise allows).
//  - An encoder angle that moved more than max_encoder_step per sample since the last plausible
//    reading (samples counted from that reading) is implausible: the sample is flagged encoder-stale
//    and keeps the last plausible angle; a real move is accepted once the gimbal could have made it.
//  - A cycle with more than max_bridged_per_cycle bridged samples, a resync, an ambiguous counter
//    difference or a priming delay line is INVALID (navigation still propagates it with the bridged
//    data; the calibration filter must not use it). A cycle with 1..max bridged samples is valid and
//    flagged kCycleBridged.
#pragma once

#include <cstdint>

#include "common/types.h"
#include "io/emif_latch_reader.h"
#include "io/pulse_counter.h"

namespace rins {
namespace io {

constexpr int kFogDelaySamples = 16;  // 4 ms at 4 kHz, docs/conventions.md
constexpr int kMaxFogDelay = 32;
constexpr double kSamplePeriod_s = 250e-6;
constexpr int kMaxHoldSamples = 4096;  // 1 s; keeps the hold's pulse products inside int64

enum SampleFlag : std::uint16_t {
  kSampleFogBridged = 1u << 0,     // FOG increment held (missing frame or FOG status invalid)
  kSamplePigaBridged = 1u << 1,    // PIGA pulses/encoders of a missing frame, filled from the next one
  kSampleFogInvalid = 1u << 2,     // FOG status word not valid
  kSampleEncoderStale = 1u << 3,   // encoder age above the limit or FPGA stale flag
  kSamplePigaOverrange = 1u << 4,  // FPGA overrange flag, or pulses above the plausible maximum
  kSamplePulseAmbiguous = 1u << 5, // counter difference could have wrapped (span too long)
  kSamplePriming = 1u << 6,        // delay line not yet full: no data
  kSampleSerialError = 1u << 7,    // FPGA encoder-link error flag
  kSampleFifoOverflow = 1u << 8,   // frame carried the FPGA overflow flag
  kSampleImplausible = 1u << 9,    // a FOG count or encoder step out of range, or a stuck FOG channel
};

enum CycleFlag : std::uint16_t {
  kCycleInvalid = 1u << 0,
  kCycleBridged = 1u << 1,
  kCyclePriming = 1u << 2,
  kCycleResync = 1u << 3,
  kCycleOverflow = 1u << 4,
  kCycleFogInvalid = 1u << 5,
  kCycleEncoderStale = 1u << 6,
  kCyclePigaOverrange = 1u << 7,
  kCyclePulseAmbiguous = 1u << 8,
  kCycleSerialError = 1u << 9,
  kCycleImplausible = 1u << 10,    // a sample with kSampleImplausible
};

struct FrontEndConfig {
  int piga_counter_bits = 32;           // 8..32
  double fog_lsb_rad = 1e-9;            // FOG angle per count
  double piga_lsb_mps[3] = {1e-6, 1e-6, 1e-6};  // velocity increment per pulse, per axis
  int fog_delay_samples = kFogDelaySamples;     // 0..kMaxFogDelay
  int max_bridged_per_cycle = 4;
  std::uint16_t encoder_max_age_us = 1000;
  std::int32_t max_pulses_per_sample = 1 << 20;  // plausibility bound, also for the wrap check
  // Plausibility (docs/firmware.md "Front end"): FOG counts per sample (the rate range x Ts / lsb),
  // encoder step per sample (LSB 2^-32 rev; the gimbal's rate range), samples of one unchanged raw
  // FOG count that flag the channel stuck (0: no stuck detection).
  std::int32_t max_fog_counts_per_sample = 0x7FFFFFFF;
  std::uint32_t max_encoder_step = 0xFFFFFFFFu;
  std::int32_t fog_stuck_samples = 0;
  // Missing samples in a row that hold the last PIGA rate (512 = 128 ms: a duplicated or swapped
  // 256-frame recording block); 0..kMaxHoldSamples. Beyond it they carry no pulses.
  std::int32_t max_hold_samples = 512;
};

struct AlignedSample {
  std::int32_t fog_counts[3];
  std::int32_t piga_pulses[3];
  std::uint32_t enc_outer;  // LSB 2^-32 rev
  std::uint32_t enc_inner;
  std::uint32_t time_us;    // FPGA time at the end of the (PIGA) interval
  std::uint16_t seq;        // sequence number of the PIGA/encoder frame
  std::uint16_t flags;      // SampleFlag
};

struct AlignedCycle {
  AlignedSample s[kSamplesPerCycle];
  std::uint16_t flags = 0;   // CycleFlag
  std::uint8_t n_bridged = 0;
  bool valid() const { return (flags & kCycleInvalid) == 0u; }
};

struct FrontEndCounters {
  std::uint32_t cycles = 0;
  std::uint32_t invalid_cycles = 0;
  std::uint32_t bridged_cycles = 0;
  std::uint32_t bridged_samples = 0;
  std::uint32_t fog_invalid_samples = 0;
  std::uint32_t encoder_stale_samples = 0;
  std::uint32_t piga_overrange_samples = 0;
  std::uint32_t pulse_ambiguous = 0;
  std::uint32_t counter_upper_bits = 0;
  std::uint32_t fog_implausible_samples = 0;      // FOG count above the rate range (per sample, any axis)
  std::uint32_t fog_stuck_samples = 0;            // FOG channel stuck (per sample, any axis)
  std::uint32_t encoder_implausible_samples = 0;  // encoder step above the gimbal's rate range
  std::uint32_t held_samples = 0;                 // missing samples given the last PIGA rate
  std::uint32_t extrapolated_samples = 0;         // of those, not covered by a counter difference (stall)
  std::uint32_t hold_exceeded_samples = 0;        // missing beyond max_hold_samples in a row (no pulses)
};

class FrontEnd {
 public:
  // Returns false (and keeps defaults) if the configuration is out of range: counter width, delay,
  // or a max_pulses_per_sample that does not fit half the counter range.
  bool configure(const FrontEndConfig& cfg);
  void reset();
  // Processes one cycle of slots (in sequence order) into *out.
  void process(const Slot in[kSamplesPerCycle], std::uint16_t take_flags, AlignedCycle* out);
  // Exact totals: FOG counts and PIGA pulses handed out, and PIGA pulses still in the delay line.
  std::int64_t fog_total(int axis) const { return fog_total_[axis]; }
  std::int64_t piga_total_out(int axis) const { return piga_out_[axis]; }
  std::int64_t piga_in_line(int axis) const;
  std::int64_t piga_counted(int axis) const { return counter_[axis].total(); }
  // Pulses handed to missing samples that no counter difference covered (stalls).
  // (pending: those of the current run, until the next frame shows whether frames were lost).
  std::int64_t piga_extrapolated(int axis) const { return piga_extra_[axis] + run_held_[axis]; }
  // Counted pulses not yet handed out: a forward jump's share for the samples it ran ahead by.
  std::int64_t piga_credit(int axis) const { return credit_pulses_[axis]; }
  const FrontEndConfig& config() const { return cfg_; }
  const FrontEndCounters& counters() const { return c_; }

 private:
  struct LineEntry {
    std::int32_t pulses[3];
    std::uint32_t enc_outer, enc_inner, time_us;
    std::uint16_t seq, flags;
  };
  void push_slot(const Slot& s, AlignedSample* out);
  bool push_next(const Slot& s, AlignedSample* out);  // push_slot's usual case, or false
  // e (the line's tail entry, filled) joins the line; the entry fog_delay_samples older leaves it
  // into *out with the FOG increment fog (priming: nothing leaves).
  void push_and_pop(const LineEntry& e, const std::int32_t fog[3], std::uint16_t fog_flags, AlignedSample* out);
  void note_rate(const std::int64_t d[3], int span);
  std::int32_t held_pulses(int axis) const;

  FrontEndConfig cfg_;
  PulseCounter counter_[3];
  LineEntry line_[kMaxFogDelay + 1];
  int line_len_ = 0;   // entries in the line
  int line_head_ = 0;  // index of the oldest entry
  int missing_run_ = 0;
  bool have_last_ = false;
  std::uint16_t last_seq_ = 0;
  std::uint32_t last_time_us_ = 0;
  std::int32_t last_fog_[3] = {0, 0, 0};
  std::uint32_t last_enc_outer_ = 0, last_enc_inner_ = 0;
  static constexpr std::uint32_t kMaxEncHeldSamples = 1u << 20;  // saturation of the count below
  std::uint32_t enc_held_samples_ = 0;  // samples since the last plausible encoder reading, before this one
  std::int32_t last_raw_fog_[3] = {0, 0, 0};  // stuck detection: last raw count and its run length
  std::int32_t raw_fog_run_[3] = {0, 0, 0};
  std::int64_t fog_total_[3] = {0, 0, 0};
  std::int64_t piga_out_[3] = {0, 0, 0};
  std::int64_t piga_extra_[3] = {0, 0, 0};
  // Last PIGA rate: pulses over samples of >= kSamplesPerCycle samples of present frames.
  std::int64_t rate_acc_[3] = {0, 0, 0}, rate_pulses_[3] = {0, 0, 0};
  std::int32_t rate_acc_samples_ = 0, rate_samples_ = 0;
  std::int64_t run_held_[3] = {0, 0, 0};  // pulses held by the current run of missing samples
  std::int64_t credit_pulses_[3] = {0, 0, 0};  // counted pulses of samples the stream ran ahead by
  std::int32_t credit_samples_ = 0;
  FrontEndCounters c_;
};

// Integer sample -> SI increments (no compensation): FOG counts * lsb, pulses * lsb.
inline void to_increments(const AlignedSample& s, const FrontEndConfig& cfg, Vec3* dtheta_rad, Vec3* dv_mps) {
  for (int i = 0; i < 3; ++i) {
    (*dtheta_rad)[i] = static_cast<double>(s.fog_counts[i]) * cfg.fog_lsb_rad;
    (*dv_mps)[i] = static_cast<double>(s.piga_pulses[i]) * cfg.piga_lsb_mps[i];
  }
}

// Encoder word (2^-32 rev) -> angle in (-pi, pi] rad.
inline double encoder_to_rad(std::uint32_t enc) {
  const std::int64_t s = enc >= 0x80000000u ? static_cast<std::int64_t>(enc) - 4294967296LL
                                            : static_cast<std::int64_t>(enc);
  return static_cast<double>(s) * (6.283185307179586476925 / 4294967296.0);
}

}  // namespace io
}  // namespace rins
