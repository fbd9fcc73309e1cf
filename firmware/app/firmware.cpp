#include "app/firmware.h"

#include <cmath>

#include "nav/attitude.h"

namespace rins {
namespace app {

const char* mode_name(Mode m) {
  switch (m) {
    case Mode::kBoot: return "boot";
    case Mode::kCoarseAlign: return "coarse";
    case Mode::kFineAlign: return "fine";
    case Mode::kSelfCal: return "selfcal";
    case Mode::kNavigation: return "nav";
    case Mode::kFault: return "fault";
  }
  return "?";
}


Firmware::Firmware(hal::Board& board, const FirmwareConfig& cfg, CalibrationPlugin* plugin)
    : b_(board), cfg_(cfg), plugin_(plugin), reader_(board.fpga), store_(board.flash),
      sched_(board.motion_uart, cfg.scheduler), nav_(cfg.strapdown) {

}

Mat3 Firmware::base_attitude(const Mat3& C_b_n, double outer_rad, double inner_rad) {
  const Mat3 C_b_t = nav::rot_x(outer_rad) * nav::rot_z(inner_rad);
  return C_b_n * C_b_t.transpose();
}

void Firmware::isr_trampoline(void* ctx) { static_cast<Firmware*>(ctx)->on_cycle_irq(); }

void Firmware::set_mode(Mode m) {
  if (m != mode_) ++c_.mode_changes;
  mode_ = m;
}

bool Firmware::boot() {
  set_mode(Mode::kBoot);
  if (!front_.configure(cfg_.front_end) || !reader_.probe()) {
    set_mode(Mode::kFault);
    return false;
  }
  // Parameters: newest valid stored set, else the prior.
  ImuParams p = cfg_.prior;
  if (cfg_.use_store) {
    StoredParams sp;
    if (store_.load(&sp) == StoreStatus::kOk) {
      p = sp.params;
      run_count_ = sp.meta.run_count;
      loaded_params_ = true;
    }
  }
  if (!comp_.set(p)) comp_.set(ImuParams());
  if (!loaded_params_) out_flags_ |= kOutNoStoredParams;
  fine_.set_config(cfg_.fine);
  coarse_.set_config(cfg_.coarse);
  coarse_.reset();
  const std::uint32_t hz = b_.clock.cycles_per_second();
  period_cycles_ = hz / 200u;
  budget_cycles_ = static_cast<std::uint32_t>(cfg_.isr_budget_s * static_cast<double>(hz));
  reader_.reset_fifo();
  set_mode(cfg_.start_in_navigation ? Mode::kNavigation : Mode::kCoarseAlign);
  b_.watchdog.start(cfg_.watchdog_ms);
  if (!b_.cycle_irq.attach(&Firmware::isr_trampoline, this)) {
    set_mode(Mode::kFault);
    return false;
  }
  b_.cycle_irq.enable();
  return true;
}

void Firmware::run() {
  // Bounded by the board: wait_for_interrupt() returns false when it shuts down.
  while (step()) {
  }
}

bool Firmware::step() {
  if (!b_.cpu.wait_for_interrupt()) return false;
  background();
  return true;
}

void Firmware::background() {
  ++c_.background_passes;
  b_.watchdog.kick();
  b_.cpu.irq_lock();
  const double t = t_s_;
  const double eo = enc_outer_rad_, ei = enc_inner_rad_;
  const bool stale = enc_stale_;
  const bool start_req = path_start_req_;
  path_start_req_ = false;
  b_.cpu.irq_unlock();
  if (start_req) sched_.start(cfg_.path, path_start_t_s_);
  sched_.update(t, eo, ei, stale);
  if (plugin_ != nullptr) plugin_->background_slice(cfg_.background_budget_us);
  if (save_req_) {
    save_req_ = false;
    const StoreStatus st = store_.save(params_to_save_, meta_to_save_);
    if (st == StoreStatus::kOk) ++c_.param_saves;
    else ++c_.param_save_failures;
  }
}

void Firmware::on_cycle_irq() {
  const std::uint32_t t0 = b_.clock.cycles();
  ++c_.isr_runs;
  int edges = 1;
  if (have_entry_ && period_cycles_ > 0u) {
    const std::uint32_t since = t0 - last_entry_cycles_;
    if (since > period_cycles_ + period_cycles_ / 2u) {
      ++c_.overrun_late;
      out_flags_ |= kOutOverrun;
      const std::uint32_t e = (since + period_cycles_ / 2u) / period_cycles_;  // rounded
      edges = e > 4u ? 4 : static_cast<int>(e);
    }
  }
  have_entry_ = true;
  last_entry_cycles_ = t0;
  cycles_owed_ += edges;
  if (cycles_owed_ > 4) cycles_owed_ = 4;  // further behind: the FIFO has overflowed anyway
  reader_.poll();
  const int n = cycles_owed_ > 2 ? 2 : cycles_owed_;  // bounded catch-up
  for (int k = 0; k < n; ++k) {
    const std::uint16_t tf = reader_.take_cycle(slots_);
    process_cycle(slots_, tf);
    --cycles_owed_;
    if (k > 0) ++c_.catchup_cycles;
  }
  const std::uint32_t d = b_.clock.cycles() - t0;
  c_.isr_cycles_last = d;
  c_.isr_cycles_sum += d;
  if (d > c_.isr_cycles_max) c_.isr_cycles_max = d;
  if (d > budget_cycles_) {
    ++c_.overrun_long;
    out_flags_ |= kOutOverrun;
  }
}

void Firmware::process_cycle(const io::Slot slots[io::kSamplesPerCycle], std::uint16_t take_flags) {
  ++c_.cycles;
  front_.process(slots, take_flags, &cyc_);
  const std::uint16_t cf = cyc_.flags;
  if ((cf & io::kCycleInvalid) != 0u) out_flags_ |= kOutCycleInvalid;
  if ((cf & io::kCycleBridged) != 0u) out_flags_ |= kOutBridged;
  if ((cf & io::kCycleOverflow) != 0u) out_flags_ |= kOutOverflow;
  if ((cf & io::kCycleResync) != 0u) out_flags_ |= kOutResync;
  if ((cf & io::kCycleFogInvalid) != 0u) out_flags_ |= kOutFogInvalid;
  if ((cf & io::kCycleEncoderStale) != 0u) out_flags_ |= kOutEncoderStale;
  if ((cf & io::kCyclePigaOverrange) != 0u) out_flags_ |= kOutPigaOverrange;
  const io::ReaderCounters& rc = reader_.counters();
  const std::uint32_t read_errors = rc.torn_lost + rc.bad_check + rc.bad_sync + rc.repeats + rc.late +
                                    rc.torn_recovered + rc.check_recovered + rc.reordered;
  if (read_errors != last_read_errors_) out_flags_ |= kOutReadErrors;
  last_read_errors_ = read_errors;
  const std::uint32_t serial_errors = sched_.parser_counters().bad_checksum + sched_.parser_counters().bad_syntax +
                                      sched_.parser_counters().overlong + sched_.parser_counters().stray_bytes +
                                      sched_.counters().serial_errors;
  if (serial_errors != last_serial_errors_) out_flags_ |= kOutSerialErrors;
  last_serial_errors_ = serial_errors;
  if (sched_.fault() != PathFault::kNone) out_flags_ |= kOutPathFault;

  if ((cf & io::kCyclePriming) != 0u) {
    ++c_.priming_cycles;
    return;
  }
  if ((cf & io::kCycleInvalid) != 0u) ++c_.invalid_cycles;
  const io::FrontEndConfig& fc = front_.config();
  const double Ts = io::kSamplePeriod_s;
  for (int i = 0; i < io::kSamplesPerCycle; ++i) {
    io::to_increments(cyc_.s[i], fc, &dth_[i], &dv_[i]);
    comp_.apply(&dth_[i], &dv_[i], Ts);
  }
  // Time: FPGA time of the cycle's last (PIGA) sample, unwrapped to 64 bit.
  const std::uint32_t tu = cyc_.s[io::kSamplesPerCycle - 1].time_us;
  if (!have_time_) {
    have_time_ = true;
    time_us64_ = tu;
  } else {
    time_us64_ += static_cast<std::uint32_t>(tu - last_time_us32_);
  }
  last_time_us32_ = tu;
  const double T = Ts * io::kSamplesPerCycle;
  t_s_ = static_cast<double>(time_us64_) * 1e-6;
  const io::AlignedSample& last = cyc_.s[io::kSamplesPerCycle - 1];
  enc_outer_rad_ = io::encoder_to_rad(last.enc_outer);
  enc_inner_rad_ = io::encoder_to_rad(last.enc_inner);
  enc_stale_ = (cf & io::kCycleEncoderStale) != 0u;

  Vec3 sum_th = Vec3::Zero(), sum_dv = Vec3::Zero();
  for (int i = 0; i < io::kSamplesPerCycle; ++i) {
    sum_th += dth_[i];
    sum_dv += dv_[i];
  }
  switch (mode_) {
    case Mode::kBoot:
    case Mode::kFault:
      break;
    case Mode::kCoarseAlign:
      if (coarse_end_s_ == 0.0) coarse_end_s_ = cfg_.coarse_s;
      if (cyc_.valid()) coarse_.add_cycle(sum_th, sum_dv, T);
      if (t_s_ >= coarse_end_s_) {
        Quat q;
        if (coarse_.solve(cfg_.lat_rad, cfg_.h_m, &q) == nav::CoarseStatus::kOk) {
          q_aligned_ = q;
          fine_.start(q, cfg_.lat_rad, cfg_.h_m, t_s_);
          fine_end_s_ = coarse_end_s_ + cfg_.fine_s;
          set_mode(Mode::kFineAlign);
        } else {
          ++c_.coarse_failures;  // retry over a new window
          coarse_.reset();
          coarse_end_s_ = t_s_ + cfg_.coarse_s;
        }
      }
      break;
    case Mode::kFineAlign: {
      nav::CompensatedIncrements ci;
      nav::compensate_increments(dth_, dv_, io::kSamplesPerCycle, nullptr, nullptr, cfg_.strapdown.comp, &ci);
      fine_.step(ci.dphi_rad, ci.dv_b_mps, T);
      if (t_s_ >= fine_end_s_) {
        q_aligned_ = fine_.q_b_n();
        nav::NavState s;
        s.q_b_n = fine_.q_b_n();
        s.v_n_mps = Vec3::Zero();
        s.lat_rad = cfg_.lat_rad;
        s.lon_rad = cfg_.lon_rad;
        s.h_m = cfg_.h_m;
        const bool selfcal = cfg_.path.n_stages > 0;
        bool plugin_active = false;
        if (selfcal) {
          path_start_t_s_ = t_s_;
          path_start_req_ = true;
          params_before_selfcal_ = comp_.params();
          if (plugin_ != nullptr) plugin_active = plugin_->begin(s, t_s_, comp_.params());
        }
        // An active self-calibration filter measures the height every epoch and models its error: the
        // vertical channel runs free on the path (the configured mode again afterwards). Without one
        // (no plug-in, or it stays inactive) the configured mode holds it.
        nav_.set_height_mode(plugin_active ? nav::HeightMode::kFree : cfg_.strapdown.height_mode, cfg_.h_m);
        nav_.init(s, t_s_);
        nav_start_s_ = t_s_;
        set_mode(selfcal ? Mode::kSelfCal : Mode::kNavigation);
      }
      break;
    }
    case Mode::kSelfCal:
    case Mode::kNavigation: {
      if (!nav_.initialised()) {
        // start_in_navigation: the state given is the state at the start of this cycle.
        nav_.init(cfg_.initial_state, t_s_ - T);
        nav_start_s_ = t_s_ - T;
      }
      if (nav_.update(dth_, dv_, io::kSamplesPerCycle, Ts) != nav::UpdateStatus::kOk) ++c_.nav_rejected;
      if (mode_ == Mode::kSelfCal) {
        if (plugin_ != nullptr) {
          CalCycle cc;
          cc.t_s = t_s_;
          cc.T_s = T;
          cc.valid = cyc_.valid();
          cc.flags = cf;
          cc.n_samples = io::kSamplesPerCycle;
          cc.dtheta_rad = dth_;
          cc.dv_mps = dv_;
          cc.nav = &nav_.last_cycle();
          cc.state = &nav_.state();
          cc.enc_outer_rad = enc_outer_rad_;
          cc.enc_inner_rad = enc_inner_rad_;
          cc.gimbal_moving = sched_.moving();
          plugin_->on_cycle(cc);
          NavCorrection corr;
          if (plugin_->take_nav_correction(&corr))
            nav_.correct(corr.phi_n_rad, corr.dv_n_mps, corr.dlat_rad, corr.dlon_rad, corr.dh_m);
          ImuParams p;
          if (plugin_->take_params(&p)) comp_.set(p);
        }
        const bool done = sched_.finished();
        const bool aborted = !sched_.active() && sched_.fault() != PathFault::kNone;
        if (!path_start_req_ && (done || aborted)) {
          ImuParams fin = comp_.params();
          const bool have = plugin_ != nullptr && plugin_->end(done, &fin);
          // No result (aborted path, refused estimates): back to the set the run started from, not
          // the intermediate estimates the plug-in fed to the compensation on the way.
          if (!have && plugin_ != nullptr) comp_.set(params_before_selfcal_);
          if (have) {
            comp_.set(fin);
            if (cfg_.save_after_selfcal && done) {
              params_to_save_ = fin;
              meta_to_save_.estimate_time_s = t_s_;
              meta_to_save_.duration_s = t_s_ - path_start_t_s_;
              meta_to_save_.source = 1;
              meta_to_save_.run_count = ++run_count_;
              save_req_ = true;
            }
          }
          nav_.set_height_mode(cfg_.strapdown.height_mode, cfg_.h_m);  // a held height: the site's again
          set_mode(Mode::kNavigation);
        }
      }
      break;
    }
  }
  if (++cycles_since_out_ >= cfg_.output_decimation) {
    cycles_since_out_ = 0;
    emit_record();
  }
}

void Firmware::emit_record() {
  NavRecord r;
  r.t_s = t_s_;
  r.mode = mode_;
  r.flags = out_flags_;
  out_flags_ = 0;
  r.cycle = c_.cycles;
  r.enc_outer_rad = enc_outer_rad_;
  r.enc_inner_rad = enc_inner_rad_;
  Mat3 C = Mat3::Identity();
  if (nav_.initialised()) {
    const nav::NavState& s = nav_.state();
    r.lat_rad = s.lat_rad;
    r.lon_rad = s.lon_rad;
    r.h_m = s.h_m;
    r.v_n_mps = s.v_n_mps;
    C = s.q_b_n.toRotationMatrix();
  } else {
    r.lat_rad = cfg_.lat_rad;
    r.lon_rad = cfg_.lon_rad;
    r.h_m = cfg_.h_m;
    r.v_n_mps = mode_ == Mode::kFineAlign ? fine_.v_n_mps() : Vec3(Vec3::Zero());
    C = (mode_ == Mode::kFineAlign ? fine_.q_b_n() : q_aligned_).toRotationMatrix();
  }
  const nav::Euler e = nav::euler_from_dcm(C);
  r.roll_rad = e.roll_rad;
  r.pitch_rad = e.pitch_rad;
  r.heading_rad = e.heading_rad;
  const nav::Euler eb = nav::euler_from_dcm(base_attitude(C, enc_outer_rad_, enc_inner_rad_));
  r.base_roll_rad = eb.roll_rad;
  r.base_pitch_rad = eb.pitch_rad;
  r.base_heading_rad = eb.heading_rad;
  if (ring_len_ == kOutputRing) {
    ring_head_ = (ring_head_ + 1) % kOutputRing;
    --ring_len_;
    ++c_.output_dropped;
  }
  ring_[(ring_head_ + ring_len_) % kOutputRing] = r;
  ++ring_len_;
}

bool Firmware::pop_output(NavRecord* out) {
  b_.cpu.irq_lock();
  const bool have = ring_len_ > 0;
  if (have) {
    *out = ring_[ring_head_];
    ring_head_ = (ring_head_ + 1) % kOutputRing;
    --ring_len_;
  }
  b_.cpu.irq_unlock();
  return have;
}

}  // namespace app
}  // namespace rins
