#include "replay/replay.h"

#include <cstring>

#include "common/fpga_frame.h"
#include "common/types.h"
#include "io/pulse_counter.h"
#include "nav/strapdown.h"

namespace rins {
namespace replay {
namespace {

constexpr int kCycleFrames = 20;
constexpr int kMaxDelay = 32;  // delay line length (samples); the recording asks for <= this

// The firmware's working set: static, no heap (the image's RAM figure includes it).
struct State {
  std::uint8_t window[kCycleFrames][kFrameBytes];  // the cycle's latch frames ("EMIF window")
  FpgaFrame frames[kCycleFrames];
  bool good[kCycleFrames];
  Vec3 dtheta_rad[kCycleFrames];
  Vec3 dv_mps[kCycleFrames];
  Vec3 dv_delay_mps[kMaxDelay];  // ring: PIGA increments waiting for the late FOG samples
  int delay_head;
  io::PulseCounter piga[3];
  std::int32_t last_fog[3];
  bool have_seq;
  std::uint16_t next_seq;
  nav::Strapdown nav;
  ResultRecord out[kCycleFrames];  // results buffered, written every 20 cycles
  int n_out;
};
State g_state;

std::uint32_t stamp_or_zero(const Io& io) { return io.stamp != nullptr ? io.stamp() : 0u; }

class StageClock {
 public:
  StageClock(const Io& io, std::uint32_t overhead) : io_(io), overhead_(overhead) {}
  void start() { t0_ = stamp_or_zero(io_); }
  std::uint32_t stop() const {
    const std::uint32_t t1 = stamp_or_zero(io_);
    const std::uint32_t d = (t1 - t0_) & 0x00FFFFFFu;
    return d > overhead_ ? d - overhead_ : 0u;
  }

 private:
  const Io& io_;
  std::uint32_t overhead_;
  std::uint32_t t0_ = 0;
};

void account(StageTiming* t, std::uint32_t ticks, std::uint32_t index) {
  if (ticks > t->worst_ticks) {
    t->worst_ticks = ticks;
    t->worst_cycle = index;
  }
  t->total_ticks += ticks;
}

bool header_ok(const RecordingHeader& h) {
  if (std::memcmp(h.magic, kRecordingMagic, sizeof h.magic) != 0) return false;
  if (h.version != kRecordingVersion) return false;
  if (!(h.fog_lsb_rad > 0.0 && h.fog_lsb_rad < 1e-2)) return false;
  if (!(h.piga_lsb_mps > 0.0 && h.piga_lsb_mps < 1.0)) return false;
  if (h.piga_counter_bits < 8u || h.piga_counter_bits > 32u) return false;
  if (h.fog_delay_samples >= static_cast<std::uint32_t>(kMaxDelay)) return false;
  if (!(h.sample_dt_s > 0.0 && h.sample_dt_s < 0.1)) return false;
  return true;
}

#ifdef RINS_TIMING_SLOWDOWN
// Deliberately slowed build: RINS_TIMING_SLOWDOWN = iterations of a busy loop added to every cycle
// (~6 instructions each), so the timing-budget test can prove that it fails (tests/timing).
void slowdown() {
  for (volatile std::uint32_t i = 0; i < static_cast<std::uint32_t>(RINS_TIMING_SLOWDOWN); i = i + 1u) {
  }
}
#endif

}  // namespace

RunStatus run(const Io& io, SummaryRecord* summary) {
  State& s = g_state;
  SummaryRecord sum;
  std::memset(&sum, 0, sizeof sum);
  std::memcpy(sum.magic, "RINSSUM1", 8);

  // Cost of an empty stamp pair (subtracted from every measurement).
  {
    const std::uint32_t a = stamp_or_zero(io);
    const std::uint32_t b = stamp_or_zero(io);
    sum.stamp_overhead_ticks = (b - a) & 0x00FFFFFFu;
  }
  StageClock clk(io, sum.stamp_overhead_ticks);
  StageClock clk_cycle(io, sum.stamp_overhead_ticks);
  StageClock clk_frame(io, sum.stamp_overhead_ticks);

  RecordingHeader h;
  if (!io.read(io.ctx, &h, sizeof h) || !header_ok(h)) {
    *summary = sum;
    return RunStatus::kBadHeader;
  }
  const int delay = static_cast<int>(h.fog_delay_samples);
  for (int i = 0; i < 3; ++i) {
    s.piga[i].configure(static_cast<int>(h.piga_counter_bits));
    s.last_fog[i] = 0;
  }
  for (int i = 0; i < kMaxDelay; ++i) s.dv_delay_mps[i].setZero();
  s.delay_head = 0;
  s.have_seq = false;
  s.next_seq = 0;
  s.n_out = 0;

  nav::NavState init;
  init.q_b_n = Quat(h.q0_b_n[0], h.q0_b_n[1], h.q0_b_n[2], h.q0_b_n[3]);
  init.lat_rad = h.lat0_rad;
  init.lon_rad = h.lon0_rad;
  init.h_m = h.h0_m;
  nav::StrapdownConfig cfg;
  cfg.height_mode = nav::HeightMode::kHeldHeight;
  cfg.h_ref_m = h.h0_m;
  s.nav.set_config(cfg);
  s.nav.init(init, h.t0_s);

  const std::uint32_t n_cycles = h.n_frames / static_cast<std::uint32_t>(kCycleFrames);
  RunStatus status = RunStatus::kOk;
  for (std::uint32_t c = 0; c < n_cycles; ++c) {
    // The frame source fills the EMIF window (not timed: on the board the FPGA latches it).
    if (!io.read(io.ctx, s.window, sizeof s.window)) {
      status = RunStatus::kReadError;
      break;
    }
    clk_cycle.start();

    // --- ingest: decode, CRC, sequence.
    clk.start();
    for (int k = 0; k < kCycleFrames; ++k) {
      clk_frame.start();
      const FrameDecode d = decode_frame(s.window[k], &s.frames[k]);
      bool ok = d == FrameDecode::kOk;
      if (ok && s.have_seq && s.frames[k].seq != s.next_seq) ok = false;  // out of sequence
      if (ok) {
        s.next_seq = static_cast<std::uint16_t>(s.frames[k].seq + 1u);
        s.have_seq = true;
      } else {
        s.next_seq = static_cast<std::uint16_t>(s.next_seq + 1u);
        ++sum.bad_frames;
      }
      s.good[k] = ok;
      account(&sum.stage[kStageFrame], clk_frame.stop(), c * kCycleFrames + static_cast<std::uint32_t>(k));
    }
    account(&sum.stage[kStageIngest], clk.stop(), c);

    // --- pulse accounting: FOG counts and PIGA pulse differences -> increments.
    clk.start();
    std::uint32_t missing = 0;
    for (int k = 0; k < kCycleFrames; ++k) {
      const FpgaFrame& f = s.frames[k];
      if (s.good[k]) {
        for (int i = 0; i < 3; ++i) {
          s.last_fog[i] = f.fog_counts[i];
          s.dtheta_rad[k][i] = static_cast<double>(f.fog_counts[i]) * h.fog_lsb_rad;
          const std::int64_t pulses = s.piga[i].update(f.piga_count[i]);
          s.dv_mps[k][i] = static_cast<double>(pulses) * h.piga_lsb_mps;
        }
      } else {
        // Bridged sample: repeat the last good FOG counts; the PIGA pulses of this sample are
        // counted in the next good snapshot's difference (the counters are free-running).
        ++missing;
        for (int i = 0; i < 3; ++i) {
          s.dtheta_rad[k][i] = static_cast<double>(s.last_fog[i]) * h.fog_lsb_rad;
          s.dv_mps[k][i] = 0.0;
        }
      }
    }
    account(&sum.stage[kStagePulse], clk.stop(), c);

    // --- delay compensation: the PIGA channel waits `delay` samples for the late FOG.
    clk.start();
    for (int k = 0; k < kCycleFrames; ++k) {
      const int slot = (s.delay_head + delay) % kMaxDelay;
      s.dv_delay_mps[slot] = s.dv_mps[k];
      s.dv_mps[k] = s.dv_delay_mps[s.delay_head];
      s.delay_head = (s.delay_head + 1) % kMaxDelay;
    }
    account(&sum.stage[kStageDelay], clk.stop(), c);

    // --- mechanization (cycle 0 only primes the delay line and the pulse counters).
    nav::UpdateStatus st = nav::UpdateStatus::kOk;
    clk.start();
    if (c > 0) st = s.nav.update(s.dtheta_rad, s.dv_mps, kCycleFrames, h.sample_dt_s);
    account(&sum.stage[kStageMech], clk.stop(), c);

    // --- calibration filter slice: firmware/calib is not linked into the replay yet.
    clk.start();
    account(&sum.stage[kStageFilter], clk.stop(), c);

#ifdef RINS_TIMING_SLOWDOWN
    slowdown();
#endif
    account(&sum.stage[kStageCycle], clk_cycle.stop(), c);
    if (c == 0) continue;

    if (st != nav::UpdateStatus::kOk) ++sum.rejected_cycles;
    ResultRecord& r = s.out[s.n_out++];
    std::memset(&r, 0, sizeof r);
    r.cycle = c;
    r.status = static_cast<std::uint32_t>(st);
    r.missing_samples = missing;
    const nav::NavState& ns = s.nav.state();
    r.t_s = s.nav.time_s();
    r.q_b_n[0] = ns.q_b_n.w();
    r.q_b_n[1] = ns.q_b_n.x();
    r.q_b_n[2] = ns.q_b_n.y();
    r.q_b_n[3] = ns.q_b_n.z();
    for (int i = 0; i < 3; ++i) {
      r.v_n_mps[i] = ns.v_n_mps[i];
      r.dtheta_sum_rad[i] = s.nav.last_cycle().dtheta_sum_rad[i];
    }
    r.lat_rad = ns.lat_rad;
    r.lon_rad = ns.lon_rad;
    r.h_m = ns.h_m;
    ++sum.cycles;
    if (s.n_out == kCycleFrames) {
      if (!io.write(io.ctx, s.out, sizeof s.out)) {
        status = RunStatus::kWriteError;
        break;
      }
      s.n_out = 0;
    }
  }
  if (status == RunStatus::kOk && s.n_out > 0 &&
      !io.write(io.ctx, s.out, sizeof(ResultRecord) * static_cast<std::size_t>(s.n_out))) {
    status = RunStatus::kWriteError;
  }
  sum.frames = n_cycles * kCycleFrames;
  *summary = sum;
  return status;
}

}  // namespace replay
}  // namespace rins
