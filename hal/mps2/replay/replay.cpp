#include "replay/replay.h"

#include <cstring>

#include "calib/compensation.h"
#include "calib/filter.h"
#include "common/fpga_frame.h"
#include "common/imu_params.h"
#include "common/types.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "nav/attitude.h"
#include "nav/strapdown.h"
#include "replay/ram_fifo_emif.h"

namespace rins {
namespace replay {
namespace {

constexpr int kCycleFrames = io::kSamplesPerCycle;  // 20
static_assert(kNumImuParams == 34, "CalibRecord holds 34 parameters");

// The firmware's working set: static, no heap (the image's RAM figure includes it).
struct State {
  std::uint8_t frames_in[kCycleFrames][kFrameBytes];  // next 20 frames of the recording
  RamFifoEmif emif;
  io::Slot slots[kCycleFrames];
  io::AlignedCycle aligned;
  io::FrontEnd front;
  Vec3 dtheta_raw_rad[kCycleFrames];
  Vec3 dv_raw_mps[kCycleFrames];
  Vec3 dtheta_rad[kCycleFrames];
  Vec3 dv_mps[kCycleFrames];
  calib::SensorCompensation comp;
  calib::CalibrationFilter filter;  // ~50 kB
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
  if (h.fog_delay_samples > static_cast<std::uint32_t>(io::kMaxFogDelay)) return false;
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

  RecordingHeader h;
  if (!io.read(io.ctx, &h, sizeof h) || !header_ok(h)) {
    *summary = sum;
    return RunStatus::kBadHeader;
  }

  // Firmware modules, configured from the recording header.
  io::FrontEndConfig fe;
  fe.piga_counter_bits = static_cast<int>(h.piga_counter_bits);
  fe.fog_lsb_rad = h.fog_lsb_rad;
  for (int i = 0; i < 3; ++i) fe.piga_lsb_mps[i] = h.piga_lsb_mps;
  fe.fog_delay_samples = static_cast<int>(h.fog_delay_samples);
  if (!s.front.configure(fe)) {
    *summary = sum;
    return RunStatus::kBadHeader;
  }
  io::EmifLatchReader reader(s.emif);
  if (!reader.probe()) {
    *summary = sum;
    return RunStatus::kBadHeader;
  }
  reader.reset_fifo();

  const ImuParams prior;  // no a-priori compensation: the filter estimates everything
  s.comp.set_params(prior);
  calib::BaseSite site;
  site.lat_rad = h.lat0_rad;
  site.lon_rad = h.lon0_rad;
  site.h_m = h.h0_m;
  // Paper-grade noise: ARW 1e-4 deg/sqrt(h), VRW 2 ug/sqrt(Hz), no bias instability.
  const calib::CalibConfig ccfg = calib::default_calib_config(2.908882086657216e-8, 1.96133e-5, 0.0, 0.0);
  s.filter.init(ccfg, prior, site);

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
  s.n_out = 0;

  const double dt = h.sample_dt_s;
  const std::uint32_t n_cycles = h.n_frames / static_cast<std::uint32_t>(kCycleFrames);
  RunStatus status = RunStatus::kOk;
  for (std::uint32_t c = 0; c < n_cycles; ++c) {
    // The FPGA latches the cycle's 20 samples (not timed: hardware work on the board).
    if (!io.read(io.ctx, s.frames_in, sizeof s.frames_in)) {
      status = RunStatus::kReadError;
      break;
    }
    for (int k = 0; k < kCycleFrames; ++k) s.emif.push(s.frames_in[k]);

    // ---- the 200 Hz cycle ----
    clk_cycle.start();

    // EMIF latch reader: drain the FIFO (bus reads, CRC, sequence), take the cycle's 20 slots.
    clk.start();
    reader.poll();
    const std::uint16_t take = reader.take_cycle(s.slots);
    account(&sum.stage[kStageIngest], clk.stop(), c);

    // Front end: pulse counting, FOG delay line, bridging; counts -> increments.
    clk.start();
    s.front.process(s.slots, take, &s.aligned);
    for (int k = 0; k < kCycleFrames; ++k) {
      const io::AlignedSample& a = s.aligned.s[k];
      for (int i = 0; i < 3; ++i) {
        s.dtheta_raw_rad[k][i] = static_cast<double>(a.fog_counts[i]) * h.fog_lsb_rad;
        s.dv_raw_mps[k][i] = static_cast<double>(a.piga_pulses[i]) * fe.piga_lsb_mps[i];
      }
    }
    account(&sum.stage[kStageFrontEnd], clk.stop(), c);

    const bool priming = (s.aligned.flags & io::kCyclePriming) != 0u;
    nav::UpdateStatus st = nav::UpdateStatus::kOk;
    calib::CycleSums sums;
    // Sensor compensation with the current estimates.
    clk.start();
    if (!priming) {
      s.comp.compensate_cycle(s.dtheta_raw_rad, s.dv_raw_mps, kCycleFrames, dt, s.dtheta_rad,
                              s.dv_mps, &sums);
    }
    account(&sum.stage[kStageComp], clk.stop(), c);

    // Mechanization (the priming cycle only fills the delay line and the pulse counters).
    clk.start();
    if (!priming) st = s.nav.update(s.dtheta_rad, s.dv_mps, kCycleFrames, dt);
    account(&sum.stage[kStageMech], clk.stop(), c);

    // Calibration filter, ISR part: F integration, epoch latch, closed-loop feedback.
    clk.start();
    if (!priming && st == nav::UpdateStatus::kOk) {
      const nav::CycleData& cd = s.nav.last_cycle();
      const nav::NavState& ns = s.nav.state();
      const double T = sums.T_s;
      const Vec3 w = sums.dtheta_rad / T;
      const int n1 = (kCycleFrames + 1) / 2, n2 = kCycleFrames - n1;
      const Vec3 wdot = (sums.dtheta_second_half_rad / (n2 * dt) -
                         sums.dtheta_first_half_rad / (n1 * dt)) / (0.5 * kCycleFrames * dt);
      calib::ErrorModelPoint pt;
      pt.C_b_n = cd.C_b_n_mid;
      pt.v_n_mps = ns.v_n_mps;
      pt.lat_rad = ns.lat_rad;
      pt.h_m = ns.h_m;
      pt.w_ib_b_radps = w;
      pt.wdot_ib_b_radps2 = wdot;
      pt.f1_b_mps2 = sums.dv_point_mps / T;
      pt.f_b_mps2 = sums.dv_mps / T;
      calib::MeasurementPoint mp;
      mp.C_b_n = nav::dcm_from_quat(ns.q_b_n);
      mp.v_n_mps = ns.v_n_mps;
      mp.lat_rad = ns.lat_rad;
      mp.lon_rad = ns.lon_rad;
      mp.h_m = ns.h_m;
      mp.w_ib_b_radps = w + 0.5 * T * wdot;
      if (s.filter.on_cycle_isr(pt, mp, T)) {
        const calib::NavFeedback& fb = s.filter.feedback();
        s.nav.correct(fb.phi_rad, fb.dv_mps, fb.dlat_rad, fb.dlon_rad, fb.dh_m);
        if (fb.params_changed) s.comp.set_params(s.filter.estimate());
      }
    }
    account(&sum.stage[kStageFilterIsr], clk.stop(), c);

    // Calibration filter, background: one bounded slice per cycle.
    clk.start();
    if (!priming) s.filter.background_slice();
    account(&sum.stage[kStageFilterSlice], clk.stop(), c);

#ifdef RINS_TIMING_SLOWDOWN
    slowdown();
#endif
    account(&sum.stage[kStageCycle], clk_cycle.stop(), c);
    if (priming) continue;

    if (st != nav::UpdateStatus::kOk) ++sum.rejected_cycles;
    ResultRecord& r = s.out[s.n_out++];
    std::memset(&r, 0, sizeof r);
    r.cycle = c;
    r.status = static_cast<std::uint32_t>(st);
    r.missing_samples = s.aligned.n_bridged;
    r.cycle_flags = s.aligned.flags;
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
  if (status == RunStatus::kOk) {
    CalibRecord cr;
    std::memset(&cr, 0, sizeof cr);
    std::memcpy(cr.magic, "RINSCAL1", 8);
    const calib::CalibDiagnostics& d = s.filter.diagnostics();
    cr.epochs = d.epochs;
    cr.updates = d.updates;
    cr.gated = d.gated;
    cr.recoveries = d.recoveries;
    for (int i = 0; i < kNumImuParams; ++i) {
      cr.value_si[i] = imu_param_si(s.filter.estimate(), i);
      cr.sigma_si[i] = s.filter.param_sigma(i);
    }
    if (!io.write(io.ctx, &cr, sizeof cr)) status = RunStatus::kWriteError;
  }
  const io::ReaderCounters& rc = reader.counters();
  sum.frames = rc.frames_accepted;
  sum.bad_frames = rc.bad_check + rc.bad_sync + rc.torn_lost;
  // Per-frame ingest: the cycle's reader work / 20.
  sum.stage[kStageFrame].worst_ticks = sum.stage[kStageIngest].worst_ticks / kCycleFrames;
  sum.stage[kStageFrame].worst_cycle = sum.stage[kStageIngest].worst_cycle;
  sum.stage[kStageFrame].total_ticks = sum.stage[kStageIngest].total_ticks;
  *summary = sum;
  return status;
}

}  // namespace replay
}  // namespace rins
