#include "app/firmware.h"

#include <cmath>

#include "app/link_service.h"
#include "nav/attitude.h"

namespace rins {
namespace app {

ProcessorConfig processor_config(const FirmwareConfig& cfg) {
  ProcessorConfig p;
  p.lat_rad = cfg.lat_rad;
  p.lon_rad = cfg.lon_rad;
  p.h_m = cfg.h_m;
  p.coarse_s = cfg.coarse_s;
  p.fine_s = cfg.fine_s;
  p.rotation_path = cfg.path.n_stages > 0;
  p.path_after_alignment = cfg.path_after_alignment;
  p.save_after_selfcal = cfg.save_after_selfcal;
  p.start_in_navigation = cfg.start_in_navigation;
  p.initial_state = cfg.initial_state;
  p.strapdown = cfg.strapdown;
  p.fine = cfg.fine;
  p.coarse = cfg.coarse;
  p.output_decimation = cfg.output_decimation;
  return p;
}

Firmware::Firmware(hal::Board& board, const FirmwareConfig& cfg, CalibrationPlugin* plugin)
    : b_(board), cfg_(cfg), plugin_(plugin), reader_(board.fpga), store_(board.flash),
      sched_(board.motion_uart, cfg.scheduler) {
  proc_.configure(processor_config(cfg), plugin);
}

void Firmware::isr_trampoline(void* ctx) { static_cast<Firmware*>(ctx)->on_cycle_irq(); }

bool Firmware::boot() {
  if (!front_.configure(cfg_.front_end) || !reader_.probe()) {
    proc_.enter_fault();
    c_.mode_changes = proc_.counters().mode_changes;
    return false;
  }
  // Parameters: newest valid stored set, else the prior.
  ImuParams p = cfg_.prior;
  std::uint32_t run_count = 0;
  if (cfg_.use_store) {
    StoredParams sp;
    if (store_.load(&sp) == StoreStatus::kOk) {
      p = sp.params;
      run_count = sp.meta.run_count;
      loaded_params_ = true;
    }
  }
  proc_.start(p, loaded_params_, run_count);
  const std::uint32_t hz = b_.clock.cycles_per_second();
  period_cycles_ = hz / 200u;
  budget_cycles_ = static_cast<std::uint32_t>(cfg_.isr_budget_s * static_cast<double>(hz));
  reader_.reset_fifo();
  b_.watchdog.start(cfg_.watchdog_ms);
  if (!b_.cycle_irq.attach(&Firmware::isr_trampoline, this)) {
    proc_.enter_fault();
    c_.mode_changes = proc_.counters().mode_changes;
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
  const double t = proc_.time_s();
  const double eo = proc_.enc_outer_rad(), ei = proc_.enc_inner_rad();
  const bool stale = proc_.enc_stale();
  double t_start = 0.0;
  const bool start_req = proc_.take_path_start(&t_start);
  ImuParams to_save;
  ParamMeta meta;
  const bool save_req = proc_.take_save(&to_save, &meta);
  b_.cpu.irq_unlock();
  if (start_req) sched_.start(cfg_.path, t_start);
  sched_.update(t, eo, ei, stale);
  if (plugin_ != nullptr) plugin_->background_slice(cfg_.background_budget_us);
  if (save_req) {
    const StoreStatus st = store_.save(to_save, meta);
    if (st == StoreStatus::kOk) ++c_.param_saves;
    else ++c_.param_save_failures;
  }
  if (link_ != nullptr) link_->background();
}

void Firmware::on_cycle_irq() {
  const std::uint32_t t0 = b_.clock.cycles();
  ++c_.isr_runs;
  int edges = 1;
  if (have_entry_ && period_cycles_ > 0u) {
    const std::uint32_t since = t0 - last_entry_cycles_;
    if (since > period_cycles_ + period_cycles_ / 2u) {
      ++c_.overrun_late;
      proc_.add_flags(kOutOverrun);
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
    proc_.add_flags(kOutOverrun);
  }
}

void Firmware::process_cycle(const io::Slot slots[io::kSamplesPerCycle], std::uint16_t take_flags) {
  ++c_.cycles;
  front_.process(slots, take_flags, &cyc_);
  std::uint32_t flags = 0;
  const io::ReaderCounters& rc = reader_.counters();
  const std::uint32_t read_errors = rc.torn_lost + rc.bad_check + rc.bad_sync + rc.repeats + rc.late +
                                    rc.torn_recovered + rc.check_recovered + rc.reordered + rc.stray;
  if (read_errors != last_read_errors_) flags |= kOutReadErrors;
  last_read_errors_ = read_errors;
  const std::uint32_t serial_errors = sched_.parser_counters().bad_checksum + sched_.parser_counters().bad_syntax +
                                      sched_.parser_counters().overlong + sched_.parser_counters().stray_bytes +
                                      sched_.counters().serial_errors;
  if (serial_errors != last_serial_errors_) flags |= kOutSerialErrors;
  last_serial_errors_ = serial_errors;
  if (sched_.fault() != PathFault::kNone) flags |= kOutPathFault;
  proc_.add_flags(flags);

  const io::FrontEndConfig& fc = front_.config();
  for (int i = 0; i < io::kSamplesPerCycle; ++i) io::to_increments(cyc_.s[i], fc, &dth_[i], &dv_[i]);
  // Time: FPGA time of the cycle's last (PIGA) sample, unwrapped to 64 bit (priming cycles included,
  // so the time axis starts with the first frame).
  const std::uint32_t tu = cyc_.s[io::kSamplesPerCycle - 1].time_us;
  if ((cyc_.flags & io::kCyclePriming) == 0u) {
    if (!have_time_) {
      have_time_ = true;
      time_us64_ = tu;
    } else {
      // Signed step: after a lag resync (the stream fell behind the reader) the frames' time is
      // earlier than the bridged samples' extrapolated time; the time axis follows the frames.
      time_us64_ = static_cast<std::uint64_t>(static_cast<std::int64_t>(time_us64_) +
                                              static_cast<std::int32_t>(tu - last_time_us32_));
    }
    last_time_us32_ = tu;
  }
  IncrementCycle ic;
  ic.dtheta_rad = dth_;
  ic.dv_mps = dv_;
  ic.n = io::kSamplesPerCycle;
  ic.dt_s = io::kSamplePeriod_s;
  ic.t_s = static_cast<double>(time_us64_) * 1e-6;
  ic.flags = cyc_.flags;
  const io::AlignedSample& last = cyc_.s[io::kSamplesPerCycle - 1];
  ic.enc_outer_rad = io::encoder_to_rad(last.enc_outer);
  ic.enc_inner_rad = io::encoder_to_rad(last.enc_inner);
  PathStatus ps;
  ps.moving = sched_.moving();
  ps.finished = sched_.finished();
  ps.aborted = !sched_.active() && sched_.fault() != PathFault::kNone;
  proc_.process(ic, ps);
  const ProcessorCounters& pc = proc_.counters();
  c_.priming_cycles = pc.priming_cycles;
  c_.invalid_cycles = pc.invalid_cycles;
  c_.coarse_failures = pc.coarse_failures;
  c_.nav_rejected = pc.nav_rejected;
  c_.output_dropped = pc.output_dropped;
  c_.mode_changes = pc.mode_changes;
}

bool Firmware::pop_output(NavRecord* out) {
  b_.cpu.irq_lock();
  const bool have = proc_.pop_output(out);
  b_.cpu.irq_unlock();
  return have;
}

}  // namespace app
}  // namespace rins
