#include "replay.h"

#include <cmath>
#include <cstring>
#include <new>

#include "app/firmware.h"
#include "app/self_calibration.h"
#include "calib/filter.h"
#include "common/fpga_frame.h"
#include "common/imu_params.h"
#include "common/recording.h"
#include "hal_replay/replay_board.h"

namespace rins {
namespace replay {
namespace {

constexpr int kCycleFrames = hal_replay::kCycleFrames;
constexpr int kOutBuffer = 20;  // result records per write
static_assert(kNumImuParams == 34, "records hold 34 parameters");
static_assert(static_cast<int>(app::Mode::kFault) + 1 == kNumModes, "one timing row per app::Mode");

// The recorded frames, by frame index, from either recording format. Frames lost in a damaged
// rins-emu recording are absent (the latch reader sees the sequence gap, as it would see FPGA drops).
class FrameSource final : public hal_replay::FrameFeed {
 public:
  FrameSource(const Io& io, rec::BlockReader* br, std::uint64_t first_frame_offset, std::uint32_t n_frames)
      : io_(io), br_(br), pos_(first_frame_offset), raw_left_(n_frames) {}

  int pump(std::uint64_t end_index, hal_replay::RamFifoEmif* fifo) override {
    int n = 0;
    for (int guard = 0; guard < 4 * kCycleFrames + 8; ++guard) {
      if (!have_pending_ && !fetch()) break;
      if (pending_index_ >= end_index) break;
      fifo->push(pending_);
      have_pending_ = false;
      ++n;
    }
    return n;
  }
  bool ended() const override { return ended_; }
  bool short_read() const { return short_read_; }
  std::uint32_t damage_events() const { return damage_events_; }

 private:
  bool fetch() {
    if (br_ == nullptr) {  // rins-target-recording: contiguous frames
      if (raw_left_ == 0u) {
        ended_ = true;
        return false;
      }
      if (io_.read_at(io_.ctx, pos_, pending_, kFrameBytes) != kFrameBytes) {
        ended_ = true;
        short_read_ = true;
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
          ++damage_events_;
          continue;
        }
        blk_i_ = 0;
        blk_n_ = br_->frame_count();
      }
      if (blk_i_ >= blk_n_) {
        ended_ = true;
        return false;
      }
      std::memcpy(pending_, br_->frames() + static_cast<std::size_t>(blk_i_) * kFrameBytes, kFrameBytes);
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
  bool ended_ = false, short_read_ = false;
  std::uint32_t damage_events_ = 0;
};

std::uint32_t stamp_or_zero(const Io& io) { return io.stamp != nullptr ? io.stamp() : 0u; }

#ifdef RINS_TIMING_SLOWDOWN
// Deliberately slowed build: RINS_TIMING_SLOWDOWN = iterations of a busy loop added to every ISR
// (~6 instructions each), so the timing-budget test can prove that it fails (tests/timing).
void slowdown() {
  for (volatile std::uint32_t i = 0; i < static_cast<std::uint32_t>(RINS_TIMING_SLOWDOWN); i = i + 1u) {
  }
}
#endif

// Per-cycle timing (board observer + the cycle processor's stage probe) and the per-cycle result
// record, written between cycles (outside the measured ISR and background pass).
class Recorder final : public hal_replay::BoardObserver, public app::StageProbe {
 public:
  Recorder(const Io& io, SummaryRecord* sum) : io_(io), sum_(sum) {}
  void set_firmware(app::Firmware* fw) { fw_ = fw; }

  void isr_begin() override {
    const int m = static_cast<int>(fw_->mode());
    mode_ = m >= 0 && m < kNumModes ? m : 0;
    for (std::uint32_t& a : acc_) a = 0;
    t_isr0_ = t_last_ = stamp_or_zero(io_);
  }
  void mark(app::Stage s) override {
    const std::uint32_t t = stamp_or_zero(io_);
    acc_[stage_of(s)] += ticks(t_last_, t);
    t_last_ = t;
  }
  void isr_end() override {
#ifdef RINS_TIMING_SLOWDOWN
    slowdown();
#endif
    const std::uint32_t t = stamp_or_zero(io_);
    acc_[kStageInput] += ticks(t_last_, t);  // the ISR's tail: loop accounting
    acc_[kStageIsr] = ticks(t_isr0_, t);
    have_cycle_ = true;
    t_bg0_ = stamp_or_zero(io_);
  }
  void idle_begin() override {
    const std::uint32_t t = stamp_or_zero(io_);
    if (!have_cycle_) return;
    have_cycle_ = false;
    acc_[kStageBackground] = ticks(t_bg0_, t);
    acc_[kStageCycle] = acc_[kStageIsr] + acc_[kStageBackground];
    const std::uint32_t index = sum_->cycles;
    ++sum_->cycles;
    ++sum_->mode_cycles[mode_];
    for (int k = 0; k < static_cast<int>(kNumStages); ++k) {
      StageTiming& st = sum_->stage[mode_][k];
      if (acc_[k] > st.worst_ticks) {
        st.worst_ticks = acc_[k];
        st.worst_cycle = index;
      }
      st.total_ticks += acc_[k];
    }
    record();
    app::NavRecord r;
    for (int i = 0; i < app::kOutputRing && fw_->pop_output(&r); ++i) ++sum_->output_records;
  }
  bool flush() {
    if (n_out_ > 0 && !write_failed_ &&
        !io_.write(io_.ctx, out_, sizeof(ResultRecord) * static_cast<std::size_t>(n_out_)))
      write_failed_ = true;
    n_out_ = 0;
    return !write_failed_;
  }

 private:
  std::uint32_t ticks(std::uint32_t a, std::uint32_t b) const {
    const std::uint32_t d = (b - a) & 0x00FFFFFFu;
    return d > sum_->stamp_overhead_ticks ? d - sum_->stamp_overhead_ticks : 0u;
  }
  static int stage_of(app::Stage s) {
    switch (s) {
      case app::Stage::kInput: return kStageInput;
      case app::Stage::kCompensation: return kStageComp;
      case app::Stage::kModeWork: return kStageModeWork;
      case app::Stage::kSelfCal: return kStageSelfCalIsr;
      case app::Stage::kOutput: return kStageOutput;
    }
    return kStageInput;
  }
  // The firmware's state after the cycle: strapdown, else the alignment's attitude.
  void record() {
    ResultRecord& r = out_[n_out_++];
    std::memset(&r, 0, sizeof r);
    const app::CycleProcessor& p = fw_->processor();
    r.cycle = fw_->counters().cycles;
    r.mode = static_cast<std::uint32_t>(fw_->mode());
    r.bridged_samples = fw_->front_end().counters().bridged_samples;
    r.invalid_cycles = p.counters().invalid_cycles;
    r.t_s = p.time_s();
    Quat q = p.aligned_attitude();
    Vec3 v = Vec3::Zero();
    double lat = p.config().lat_rad, lon = p.config().lon_rad, h = p.config().h_m;
    if (p.strapdown().initialised()) {
      const nav::NavState& s = p.strapdown().state();
      q = s.q_b_n;
      v = s.v_n_mps;
      lat = s.lat_rad;
      lon = s.lon_rad;
      h = s.h_m;
      for (int i = 0; i < 3; ++i) r.dtheta_sum_rad[i] = p.strapdown().last_cycle().dtheta_sum_rad[i];
    } else if (fw_->mode() == app::Mode::kFineAlign) {
      q = p.fine_alignment().q_b_n();
      v = p.fine_alignment().v_n_mps();
    }
    r.q_b_n[0] = q.w();
    r.q_b_n[1] = q.x();
    r.q_b_n[2] = q.y();
    r.q_b_n[3] = q.z();
    for (int i = 0; i < 3; ++i) r.v_n_mps[i] = v[i];
    r.lat_rad = lat;
    r.lon_rad = lon;
    r.h_m = h;
    if (n_out_ == kOutBuffer) flush();
  }

  const Io& io_;
  SummaryRecord* sum_;
  app::Firmware* fw_ = nullptr;
  int mode_ = 0;
  std::uint32_t acc_[kNumStages] = {};
  std::uint32_t t_isr0_ = 0, t_last_ = 0, t_bg0_ = 0;
  bool have_cycle_ = false, write_failed_ = false;
  ResultRecord out_[kOutBuffer];
  int n_out_ = 0;
};

std::size_t read_source(void* ctx, std::uint64_t off, std::uint8_t* buf, std::size_t len) {
  const Io* io = static_cast<const Io*>(ctx);
  return io->read_at(io->ctx, off, buf, len);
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

bool config_ok(const ReplayConfig& c) {
  if (std::memcmp(c.magic, kConfigMagic, sizeof c.magic) != 0) return false;
  if (!(std::fabs(c.lat_rad) < 1.6) || !(std::fabs(c.lon_rad) < 7.0) || !(std::fabs(c.h_m) < 1e5)) return false;
  if (!(c.coarse_s > 0.0 && c.coarse_s < 1e5) || !(c.fine_s >= 0.0 && c.fine_s < 1e5)) return false;
  if (c.n_stages > static_cast<std::uint32_t>(kMaxPathStages)) return false;
  if (c.n_stages > 0u && (!(c.path_rate_radps > 0.0) || !(c.path_accel_radps2 > 0.0) || !(c.path_duration_s > 0.0)))
    return false;
  if (c.cycles_per_step < 1 || c.cycles_per_step > 200) return false;
  if (!(c.gyro_arw > 0.0) || !(c.accel_vrw > 0.0)) return false;
  for (double p : c.prior_si)
    if (!std::isfinite(p)) return false;
  return true;
}

struct Setup {
  double fog_lsb_rad, piga_lsb_mps, dt_s;
  int piga_bits, delay_samples;
  std::uint32_t n_frames;  // raw format only
};

// The firmware's configuration for a recording: what emulator/harness's make_firmware_config builds
// from a scenario (front end from the recording, site, timeline, path, prior).
app::FirmwareConfig firmware_config(const Setup& su, const ReplayConfig& c) {
  app::FirmwareConfig f;
  f.front_end.piga_counter_bits = su.piga_bits;
  f.front_end.fog_lsb_rad = su.fog_lsb_rad;
  for (int i = 0; i < 3; ++i) f.front_end.piga_lsb_mps[i] = su.piga_lsb_mps;
  f.front_end.fog_delay_samples = su.delay_samples;
  // Plausibility bound: 30 g per sample, capped to half the counter range.
  const double max_p = 30.0 * 9.80665 * su.dt_s / su.piga_lsb_mps;
  const double half = std::ldexp(1.0, su.piga_bits - 1) - 1.0;
  f.front_end.max_pulses_per_sample = static_cast<std::int32_t>(max_p < half ? max_p : half);
  f.lat_rad = c.lat_rad;
  f.lon_rad = c.lon_rad;
  f.h_m = c.h_m;
  f.strapdown.h_ref_m = c.h_m;
  f.coarse_s = c.coarse_s;
  f.fine_s = c.fine_s;
  for (int i = 0; i < kNumImuParams; ++i) imu_param_si(f.prior, i) = c.prior_si[i];
  f.use_store = true;
  f.path.n_stages = static_cast<int>(c.n_stages);
  for (std::uint32_t i = 0; i < c.n_stages; ++i) {
    f.path.stages[i].axis = c.stages[i].axis == 0u ? hal::motion::AxisId::kOuter : hal::motion::AxisId::kInner;
    f.path.stages[i].angle_rad = c.stages[i].angle_rad;
    f.path.stages[i].t_start_s = c.stages[i].t_start_s;
  }
  f.path.rate_radps = c.path_rate_radps;
  f.path.accel_radps2 = c.path_accel_radps2;
  f.path.duration_s = c.path_duration_s;
  return f;
}

// The self-calibration as the emulator builds it (harness make_selfcal_config).
app::SelfCalConfig selfcal_config(const ReplayConfig& c) {
  app::SelfCalConfig s;
  s.filter = calib::default_calib_config(c.gyro_arw, c.accel_vrw, c.gyro_bias_instability, c.accel_bias_instability);
  s.filter.model = (c.options & kOptTraditional) != 0u ? calib::CalibModel::kTraditional : calib::CalibModel::kPaper;
  s.filter.reference_attitude_tau_s = c.reference_attitude_tau_s;
  s.filter.feedback_sigma_ratio = c.feedback_sigma_ratio;
  s.filter.use_velocity_measurement = (c.options & kOptVelocityRows) != 0u;
  s.filter.vel_meas_sigma_mps = c.vel_meas_sigma_mps;
  s.filter.lever_split_unobservable = (c.options & kOptLeverSplit) != 0u;
  s.filter.midpoint_linearisation = (c.options & kOptMidpoint) != 0u;
  s.filter.cycles_per_step = c.cycles_per_step;
  s.force_reference_attitude = (c.options & kOptForceReference) != 0u;
  s.relinearise_after_s = 1e-3 * static_cast<double>(c.relinearise_after_ms);
  s.lat_rad = c.lat_rad;
  s.lon_rad = c.lon_rad;
  s.h_m = c.h_m;
  return s;
}

// Static storage for the objects built from the recording (no heap): placement new, never destroyed.
alignas(app::Firmware) unsigned char g_fw_mem[sizeof(app::Firmware)];
alignas(app::SelfCalibration) unsigned char g_sc_mem[sizeof(app::SelfCalibration)];
alignas(hal_replay::ReplayBoard) unsigned char g_board_mem[sizeof(hal_replay::ReplayBoard)];
alignas(FrameSource) unsigned char g_src_mem[sizeof(FrameSource)];
alignas(Recorder) unsigned char g_rec_mem[sizeof(Recorder)];
ReplayConfig g_cfg;
// Work memory of the rins-emu recording reader (common/recording.h): one block + scan chunk.
std::uint8_t g_rec_work[rec::kReaderWorkBytes];

}  // namespace

RunStatus run(const Io& io, SummaryRecord* summary) {
  SummaryRecord& sum = *summary;
  std::memset(&sum, 0, sizeof sum);
  std::memcpy(sum.magic, "RINSSUM2", 8);
  {  // cost of an empty stamp pair (subtracted from every measurement)
    const std::uint32_t a = stamp_or_zero(io);
    const std::uint32_t b = stamp_or_zero(io);
    sum.stamp_overhead_ticks = (b - a) & 0x00FFFFFFu;
  }

  // ---- recording header + configuration ----
  Setup su;
  std::uint8_t magic[8] = {};
  const bool emu = io.read_at(io.ctx, 0u, magic, 8u) == 8u && std::memcmp(magic, rec::kMagic, sizeof magic) == 0;
  const rec::ByteSource bsrc = {const_cast<Io*>(&io), &read_source};
  rec::BlockReader br(bsrc, g_rec_work, sizeof g_rec_work);
  ReplayConfig& cfg = g_cfg;
  std::uint64_t first_frame = 0;
  if (emu) {
    rec::FileHeader fh;
    if (br.open(&fh) != rec::HeaderStatus::kOk || fh.frame_rate_hz != 4000u || fh.nav_rate_hz != 200u ||
        !(fh.fog_lsb_rad > 0.0) || !(fh.piga_lsb_mps > 0.0) || io.read_config == nullptr ||
        io.read_config(io.ctx, reinterpret_cast<std::uint8_t*>(&cfg), sizeof cfg) != sizeof cfg)
      return RunStatus::kBadHeader;
    su.fog_lsb_rad = fh.fog_lsb_rad;
    su.piga_lsb_mps = fh.piga_lsb_mps;
    su.dt_s = 1.0 / static_cast<double>(fh.frame_rate_hz);
    su.piga_bits = fh.piga_counter_bits;
    const double d = fh.fog_delay_s / su.dt_s + 0.5;
    su.delay_samples = d > 0.0 && d < 64.0 ? static_cast<int>(d) : -1;
    su.n_frames = 0;
  } else {
    RecordingHeader h;
    if (io.read_at(io.ctx, 0u, reinterpret_cast<std::uint8_t*>(&h), sizeof h) != sizeof h || !header_ok(h) ||
        io.read_at(io.ctx, sizeof h, reinterpret_cast<std::uint8_t*>(&cfg), sizeof cfg) != sizeof cfg)
      return RunStatus::kBadHeader;
    su.fog_lsb_rad = h.fog_lsb_rad;
    su.piga_lsb_mps = h.piga_lsb_mps;
    su.dt_s = h.sample_dt_s;
    su.piga_bits = static_cast<int>(h.piga_counter_bits);
    su.delay_samples = static_cast<int>(h.fog_delay_samples);
    su.n_frames = h.n_frames;
    first_frame = sizeof(RecordingHeader) + sizeof(ReplayConfig);
  }
  if (!config_ok(cfg)) return RunStatus::kBadHeader;

  // ---- the board, the self-calibration plug-in and the firmware ----
  FrameSource* src = new (g_src_mem) FrameSource(io, emu ? &br : nullptr, first_frame, su.n_frames);
  hal_replay::ReplayBoardConfig bc;
  bc.stamp = io.stamp;
  bc.cycles_per_second = io.cycles_per_second;
  bc.cycles_per_stamp_num = io.cycles_per_stamp_num;
  bc.cycles_per_stamp_den = io.cycles_per_stamp_den;
  bc.frame_dt_s = su.dt_s;
  bc.motion.accel_radps2 = cfg.n_stages > 0u ? cfg.path_accel_radps2 : bc.motion.accel_radps2;
  hal_replay::ReplayBoard* board = new (g_board_mem) hal_replay::ReplayBoard(bc, *src);
  app::SelfCalibration* sc = new (g_sc_mem) app::SelfCalibration();
  if ((cfg.options & kOptSelfCal) != 0u) sc->configure(selfcal_config(cfg));
  const app::FirmwareConfig fc = firmware_config(su, cfg);
  app::Firmware* fw = new (g_fw_mem) app::Firmware(board->board(), fc, sc);
  Recorder* recd = new (g_rec_mem) Recorder(io, &sum);
  recd->set_firmware(fw);
  fw->set_stage_probe(recd);
  board->set_observer(recd);
  if (!fw->boot()) return RunStatus::kBootFailed;

  fw->run();  // until the board's data ends (wait_for_interrupt() false)

  RunStatus status = RunStatus::kOk;
  if (src->short_read()) status = RunStatus::kReadError;
  if (!recd->flush()) status = RunStatus::kWriteError;
  if (status == RunStatus::kOk) {
    CalibRecord cr;
    std::memset(&cr, 0, sizeof cr);
    std::memcpy(cr.magic, "RINSCAL1", 8);
    const calib::CalibrationFilter& filter = sc->filter();
    if (sc->counters().runs > 0u) {
      const calib::CalibDiagnostics& d = filter.diagnostics();
      cr.epochs = d.epochs;
      cr.updates = d.updates;
      cr.gated = d.gated;
      cr.recoveries = d.recoveries;
      for (int i = 0; i < kNumImuParams; ++i) {
        cr.value_si[i] = imu_param_si(filter.estimate_total(), i);
        cr.sigma_si[i] = filter.param_sigma(i);
      }
    }
    if (!io.write(io.ctx, &cr, sizeof cr)) status = RunStatus::kWriteError;
  }
  const io::ReaderCounters& rc = fw->reader().counters();
  sum.frames = rc.frames_accepted;
  sum.bad_frames = rc.bad_check + rc.bad_sync + rc.torn_lost + src->damage_events();
  sum.rejected_cycles = fw->counters().nav_rejected;
  sum.final_mode = static_cast<std::uint32_t>(fw->mode());
  sum.mode_changes = fw->counters().mode_changes;
  sum.selfcal_runs = sc->counters().runs;
  sum.selfcal_finished = sc->finished() ? 1u : 0u;
  sum.param_saves = fw->counters().param_saves;
  sum.stages_done = fw->scheduler().counters().stages_done;
  sum.path_fault = static_cast<std::uint32_t>(fw->path_fault());
  sum.motion_acks = board->motion().counters().acks;
  sum.overrun_late = fw->counters().overrun_late;
  sum.catchup_cycles = fw->counters().catchup_cycles;
  return status;
}

}  // namespace replay
}  // namespace rins
