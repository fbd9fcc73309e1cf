#include "replay/replay.h"

#include <cstring>

#include "app/self_calibration.h"
#include "calib/compensation.h"
#include "calib/filter.h"
#include "common/fpga_frame.h"
#include "common/imu_params.h"
#include "common/recording.h"
#include "common/types.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "nav/alignment.h"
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
  app::SelfCalibration selfcal;  // the firmware's self-calibration (the 43-state filter, ~60 kB)
  nav::Strapdown nav;
  ResultRecord out[kCycleFrames];  // results buffered, written every 20 cycles
  int n_out;
  nav::CoarseAlignment coarse;
};
State g_state;
// Work memory of the rins-emu recording reader (common/recording.h): one block + scan chunk.
std::uint8_t g_rec_work[rec::kReaderWorkBytes];

// The frame source: the 20 frames the FPGA latches in one 200 Hz period, by frame index, from either
// recording format. Frames lost in a damaged rins-emu recording are simply absent (the latch reader
// sees the sequence gap, as it would see FPGA drops).
class FrameSource {
 public:
  FrameSource(const Io& io, rec::BlockReader* br, std::uint64_t first_frame_offset,
              std::uint32_t n_frames)
      : io_(io), br_(br), pos_(first_frame_offset), raw_left_(n_frames) {}

  // Pushes the frames with index < end_index into the FIFO; returns how many.
  int pump(std::uint64_t end_index, RamFifoEmif* emif, std::uint32_t* damage_events) {
    int n = 0;
    for (int guard = 0; guard < 4 * kCycleFrames + 8; ++guard) {
      if (!have_pending_ && !fetch(damage_events)) break;
      if (pending_index_ >= end_index) break;
      emif->push(pending_);
      have_pending_ = false;
      ++n;
    }
    return n;
  }
  bool ended() const { return ended_; }

 private:
  bool fetch(std::uint32_t* damage_events) {
    if (br_ == nullptr) {  // rins-target-recording: contiguous frames
      if (raw_left_ == 0u || io_.read_at(io_.ctx, pos_, pending_, kFrameBytes) != kFrameBytes) {
        ended_ = true;
        return false;
      }
      pos_ += kFrameBytes;
      --raw_left_;
      pending_index_ = raw_index_++;
    } else {
      for (int guard = 0; blk_i_ >= blk_n_ && guard < 64; ++guard) {
        const rec::BlockReader::Next nx = br_->next();
        if (nx == rec::BlockReader::Next::kEnd) {
          ended_ = true;
          return false;
        }
        if (nx == rec::BlockReader::Next::kDamage) {
          ++*damage_events;
          continue;
        }
        blk_i_ = 0;
        blk_n_ = br_->frame_count();
      }
      if (blk_i_ >= blk_n_) {
        ended_ = true;
        return false;
      }
      std::memcpy(pending_, br_->frames() + static_cast<std::size_t>(blk_i_) * kFrameBytes,
                  kFrameBytes);
      pending_index_ = br_->first_frame_index() + blk_i_;
      ++blk_i_;
    }
    have_pending_ = true;
    return true;
  }

  const Io& io_;
  rec::BlockReader* br_;
  std::uint64_t pos_;
  std::uint32_t raw_left_;
  std::uint64_t raw_index_ = 0;
  std::uint16_t blk_i_ = 0, blk_n_ = 0;
  std::uint8_t pending_[kFrameBytes] = {};
  bool have_pending_ = false;
  std::uint64_t pending_index_ = 0;
  bool ended_ = false;
};

std::size_t read_source(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  const Io* io = static_cast<const Io*>(ctx);
  return io->read_at(io->ctx, off, buf, len);
}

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

  // ---- recording header: rins-target-recording/1 or a rins-emu recording ----
  struct Setup {
    double fog_lsb_rad, piga_lsb_mps, dt_s, lat_rad, lon_rad, h_m, t0_s, first_frame_time_s;
    int piga_bits, delay_samples;
    bool known_attitude;
    Quat q0;
    std::uint32_t n_frames;  // raw format only
  } su;
  std::uint8_t magic[8] = {};
  const bool emu = io.read_at(io.ctx, 0u, magic, 8u) == 8u &&
                   std::memcmp(magic, rec::kMagic, sizeof magic) == 0;
  const rec::ByteSource bsrc = {const_cast<Io*>(&io), &read_source};
  rec::BlockReader br(bsrc, g_rec_work, sizeof g_rec_work);
  if (emu) {
    rec::FileHeader fh;
    if (br.open(&fh) != rec::HeaderStatus::kOk || fh.frame_rate_hz != 4000u ||
        fh.nav_rate_hz != 200u || !(fh.fog_lsb_rad > 0.0) || !(fh.piga_lsb_mps > 0.0)) {
      *summary = sum;
      return RunStatus::kBadHeader;
    }
    su.fog_lsb_rad = fh.fog_lsb_rad;
    su.piga_lsb_mps = fh.piga_lsb_mps;
    su.dt_s = 1.0 / static_cast<double>(fh.frame_rate_hz);
    su.piga_bits = fh.piga_counter_bits;
    const double d = fh.fog_delay_s / su.dt_s + 0.5;
    su.delay_samples = d > 0.0 && d < 64.0 ? static_cast<int>(d) : -1;
    su.lat_rad = fh.latitude_rad;
    su.lon_rad = fh.longitude_rad;
    su.h_m = fh.height_m;
    su.first_frame_time_s = fh.first_frame_time_s;
    su.known_attitude = false;
    su.q0 = Quat::Identity();
    su.n_frames = 0;
  } else {
    RecordingHeader h;
    if (io.read_at(io.ctx, 0u, reinterpret_cast<std::uint8_t*>(&h), sizeof h) != sizeof h ||
        !header_ok(h)) {
      *summary = sum;
      return RunStatus::kBadHeader;
    }
    su.fog_lsb_rad = h.fog_lsb_rad;
    su.piga_lsb_mps = h.piga_lsb_mps;
    su.dt_s = h.sample_dt_s;
    su.piga_bits = static_cast<int>(h.piga_counter_bits);
    su.delay_samples = static_cast<int>(h.fog_delay_samples);
    su.lat_rad = h.lat0_rad;
    su.lon_rad = h.lon0_rad;
    su.h_m = h.h0_m;
    su.first_frame_time_s = h.sample_dt_s;  // frame i ends at (i + 1) dt
    su.known_attitude = true;
    su.q0 = Quat(h.q0_b_n[0], h.q0_b_n[1], h.q0_b_n[2], h.q0_b_n[3]);
    su.t0_s = h.t0_s;
    su.n_frames = h.n_frames;
  }
  FrameSource src(io, emu ? &br : nullptr, sizeof(RecordingHeader), su.n_frames);

  // Firmware modules, configured from the recording header.
  io::FrontEndConfig fe;
  fe.piga_counter_bits = su.piga_bits;
  fe.fog_lsb_rad = su.fog_lsb_rad;
  for (int i = 0; i < 3; ++i) fe.piga_lsb_mps[i] = su.piga_lsb_mps;
  fe.fog_delay_samples = su.delay_samples;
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
  // The firmware's self-calibration (app::SelfCalibration, as app::Firmware runs it: gimbal
  // kinematics from the encoders). Paper-grade noise: ARW 1e-4 deg/sqrt(h), VRW 2 ug/sqrt(Hz), no
  // bias instability. The heavier configuration of every option, so the timing budget covers them:
  // the velocity rows (six scalar updates per epoch), the midpoint Jacobians and the reference
  // attitude from the start (which app::Firmware uses when it starts from a stored set).
  app::SelfCalConfig scfg;
  scfg.filter = calib::default_calib_config(2.908882086657216e-8, 1.96133e-5, 0.0, 0.0);
  scfg.filter.use_velocity_measurement = true;
  scfg.filter.midpoint_linearisation = true;
  scfg.force_reference_attitude = true;
  scfg.lat_rad = su.lat_rad;
  scfg.lon_rad = su.lon_rad;
  scfg.h_m = su.h_m;
  s.selfcal.configure(scfg);

  nav::StrapdownConfig cfg;
  cfg.height_mode = nav::HeightMode::kHeldHeight;
  cfg.h_ref_m = su.h_m;
  s.nav.set_config(cfg);
  nav::NavState init;
  init.q_b_n = su.q0;
  init.lat_rad = su.lat_rad;
  init.lon_rad = su.lon_rad;
  init.h_m = su.h_m;
  bool navigating = false;
  if (su.known_attitude) {
    s.nav.init(init, su.t0_s);
    s.selfcal.begin(init, su.t0_s, prior);
    navigating = true;
  }
  s.coarse.reset();
  int coarse_cycles = 0;
  s.n_out = 0;

  std::uint32_t damage_events = 0;
  const double dt = su.dt_s;
  const std::uint32_t n_cycles =
      su.known_attitude ? su.n_frames / static_cast<std::uint32_t>(kCycleFrames) : kMaxCycles;
  RunStatus status = RunStatus::kOk;
  for (std::uint32_t c = 0; c < n_cycles; ++c) {
    // The FPGA latches the cycle's 20 samples (not timed: hardware work on the board).
    const int pushed = src.pump(static_cast<std::uint64_t>(c + 1u) * kCycleFrames, &s.emif,
                                &damage_events);
    if (src.ended() && pushed < kCycleFrames) {
      if (su.known_attitude && c + 1u < n_cycles) status = RunStatus::kReadError;
      break;
    }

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
        s.dtheta_raw_rad[k][i] = static_cast<double>(a.fog_counts[i]) * su.fog_lsb_rad;
        s.dv_raw_mps[k][i] = static_cast<double>(a.piga_pulses[i]) * fe.piga_lsb_mps[i];
      }
    }
    account(&sum.stage[kStageFrontEnd], clk.stop(), c);

    const bool priming = (s.aligned.flags & io::kCyclePriming) != 0u;
    const bool run_nav = !priming && navigating;
    nav::UpdateStatus st = nav::UpdateStatus::kOk;
    calib::CycleSums sums;
    // Sensor compensation with the current estimates.
    clk.start();
    if (!priming) {
      s.comp.compensate_cycle(s.dtheta_raw_rad, s.dv_raw_mps, kCycleFrames, dt, s.dtheta_rad,
                              s.dv_mps, &sums);
    }
    account(&sum.stage[kStageComp], clk.stop(), c);

    // rins-emu recordings: coarse alignment (static base) before navigation starts.
    if (!priming && !navigating) {
      s.coarse.add_cycle(sums.dtheta_rad, sums.dv_mps, sums.T_s);
      if (++coarse_cycles == kEmuCoarseCycles) {
        if (s.coarse.solve(su.lat_rad, su.h_m, &init.q_b_n) != nav::CoarseStatus::kOk) {
          status = RunStatus::kAlignmentFailed;
          break;
        }
        // Time of the last aligned sample of this cycle (the PIGA interval end, delay-aligned).
        const double t = su.first_frame_time_s +
                         static_cast<double>(kCycleFrames * c + kCycleFrames - 1 - su.delay_samples) * dt;
        s.nav.init(init, t);
        s.selfcal.begin(init, t, prior);
        navigating = true;
      }
    }

    // Mechanization (the priming cycle only fills the delay line and the pulse counters).
    clk.start();
    if (run_nav) st = s.nav.update(s.dtheta_rad, s.dv_mps, kCycleFrames, dt);
    account(&sum.stage[kStageMech], clk.stop(), c);

    // Self-calibration, ISR part: gimbal kinematics, F integration, epoch latch, closed-loop feedback.
    clk.start();
    if (run_nav && st == nav::UpdateStatus::kOk) {
      const io::AlignedSample& last = s.aligned.s[kCycleFrames - 1];
      app::CalCycle cc;
      cc.t_s = s.nav.time_s();
      cc.T_s = sums.T_s;
      cc.valid = s.aligned.valid();
      cc.flags = s.aligned.flags;
      cc.n_samples = kCycleFrames;
      cc.dtheta_rad = s.dtheta_rad;
      cc.dv_mps = s.dv_mps;
      cc.nav = &s.nav.last_cycle();
      cc.state = &s.nav.state();
      cc.enc_outer_rad = io::encoder_to_rad(last.enc_outer);
      cc.enc_inner_rad = io::encoder_to_rad(last.enc_inner);
      s.selfcal.on_cycle(cc);
      app::NavCorrection corr;
      if (s.selfcal.take_nav_correction(&corr))
        s.nav.correct(corr.phi_n_rad, corr.dv_n_mps, corr.dlat_rad, corr.dlon_rad, corr.dh_m);
      ImuParams p;
      if (s.selfcal.take_params(&p)) s.comp.set_params(p);
    }
    account(&sum.stage[kStageFilterIsr], clk.stop(), c);

    // Self-calibration, background: one bounded slice per cycle.
    clk.start();
    if (run_nav) s.selfcal.background_slice(0);
    account(&sum.stage[kStageFilterSlice], clk.stop(), c);

#ifdef RINS_TIMING_SLOWDOWN
    slowdown();
#endif
    account(&sum.stage[kStageCycle], clk_cycle.stop(), c);
    if (!run_nav) continue;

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
    const calib::CalibrationFilter& filter = s.selfcal.filter();
    const calib::CalibDiagnostics& d = filter.diagnostics();
    cr.epochs = d.epochs;
    cr.updates = d.updates;
    cr.gated = d.gated;
    cr.recoveries = d.recoveries;
    for (int i = 0; i < kNumImuParams; ++i) {
      cr.value_si[i] = imu_param_si(filter.estimate_total(), i);
      cr.sigma_si[i] = filter.param_sigma(i);
    }
    if (!io.write(io.ctx, &cr, sizeof cr)) status = RunStatus::kWriteError;
  }
  const io::ReaderCounters& rc = reader.counters();
  sum.frames = rc.frames_accepted;
  sum.bad_frames = rc.bad_check + rc.bad_sync + rc.torn_lost + damage_events;
  // Per-frame ingest: the cycle's reader work / 20.
  sum.stage[kStageFrame].worst_ticks = sum.stage[kStageIngest].worst_ticks / kCycleFrames;
  sum.stage[kStageFrame].worst_cycle = sum.stage[kStageIngest].worst_cycle;
  sum.stage[kStageFrame].total_ticks = sum.stage[kStageIngest].total_ticks;
  *summary = sum;
  return status;
}

}  // namespace replay
}  // namespace rins
