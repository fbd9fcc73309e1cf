// The navigation firmware: boot, the 200 Hz interrupt loop, the mode machine, the rotation path,
// the parameter store and the output records (docs/firmware.md). Written against hal::Board only.
//
// ISR (GPIO edge, every 5 ms): poll the latch FIFO; take the cycles owed: one per edge, the number of
// edges estimated from the entry-to-entry interval (an ISR that comes 10 ms after the previous one
// owes two cycles: an edge was lost while the previous ISR overran), at most two per ISR (bounded
// catch-up, the rest in the next ISR, at most 4 owed); front end (pulse counting, FOG
// delay line, bridging); per-sample compensation with the current parameters; the mode's work
// (coarse accumulation / fine-alignment step / strapdown update + calibration on_cycle); loop
// accounting. Background (main loop after every ISR): watchdog, rotation-path scheduler (serial),
// calibration background slice, parameter-store writes.
// Overruns: an ISR entry later than 1.5 periods after the previous one (an edge was missed) counts
// overrun_late; an ISR longer than isr_budget_s counts overrun_long. Both show in the output flags.
#pragma once

#include <cstdint>

#include "app/calibration_plugin.h"
#include "app/compensation.h"
#include "app/cycle_processor.h"
#include "app/param_store.h"
#include "app/rotation_scheduler.h"
#include "hal/hal.h"
#include "io/emif_latch_reader.h"
#include "io/front_end.h"
#include "nav/alignment.h"
#include "nav/strapdown.h"

namespace rins {
namespace app {

class LinkService;

struct FirmwareConfig {
  io::FrontEndConfig front_end;
  double lat_rad = 0.0, lon_rad = 0.0, h_m = 0.0;  // site (static base)
  double coarse_s = 120.0;
  double fine_s = 180.0;
  RotationPath path;             // n_stages = 0: no rotation, navigation after fine alignment
  bool path_after_alignment = true;  // false: the path runs only on a request (link CAL_START)
  SchedulerConfig scheduler;
  ImuParams prior;               // compensation used when the store is empty (or use_store false)
  bool use_store = true;         // load the stored parameters at boot
  bool save_after_selfcal = true;
  // Test/bench entry: skip alignment, start navigating at the first full cycle from this state.
  bool start_in_navigation = false;
  nav::NavState initial_state;
  nav::StrapdownConfig strapdown;
  nav::FineConfig fine;
  // Coarse-alignment acceptance: the sensors are not yet calibrated (scale errors up to ~1000 ppm,
  // biases up to ~1 mg on this class of IMU), so |f| may differ from normal gravity by ~2e-3.
  nav::CoarseConfig coarse = make_coarse_config();
  static nav::CoarseConfig make_coarse_config() {
    nav::CoarseConfig c;
    c.gravity_tol_rel = 5e-3;
    return c;
  }
  double isr_budget_s = 0.004;   // 80 % of the 5 ms period
  std::uint32_t output_decimation = 200;  // cycles per output record (200 = 1 Hz)
  std::uint32_t watchdog_ms = 100;
  std::uint32_t background_budget_us = 2000;
};

// The cycle processor's configuration for a firmware configuration (site, timeline, path, nav).
ProcessorConfig processor_config(const FirmwareConfig& cfg);

struct LoopCounters {
  std::uint32_t isr_runs = 0;
  std::uint32_t cycles = 0;            // navigation cycles processed (incl. catch-up)
  std::uint32_t catchup_cycles = 0;    // second cycles processed in one ISR
  std::uint32_t overrun_late = 0;
  std::uint32_t overrun_long = 0;
  std::uint32_t isr_cycles_max = 0;    // CPU cycles, worst ISR
  std::uint32_t isr_cycles_last = 0;
  std::uint64_t isr_cycles_sum = 0;
  std::uint32_t priming_cycles = 0;    // the cycle processor's counters, copied after each cycle
  std::uint32_t invalid_cycles = 0;
  std::uint32_t coarse_failures = 0;
  std::uint32_t nav_rejected = 0;
  std::uint32_t output_dropped = 0;
  std::uint32_t background_passes = 0;
  std::uint32_t param_saves = 0, param_save_failures = 0;
  std::uint32_t mode_changes = 0;
};

class Firmware {
 public:
  Firmware(hal::Board& board, const FirmwareConfig& cfg, CalibrationPlugin* plugin = nullptr);
  // Probes the FPGA, loads parameters, configures the front end, attaches the ISR. False on a fatal
  // problem (bad configuration, no FPGA): the firmware stays in kFault.
  bool boot();
  // Main loop until the board shuts down (returns then).
  void run();
  // One main-loop pass: sleep until an interrupt has been serviced, then the background work.
  // False when the board has shut down.
  bool step();
  void background();
  // The ISR body (public for the static trampoline and for tests that drive it directly).
  void on_cycle_irq();

  bool pop_output(NavRecord* out);
  Mode mode() const { return proc_.mode(); }
  double time_s() const { return proc_.time_s(); }
  double nav_start_time_s() const { return proc_.nav_start_time_s(); }
  const nav::Strapdown& strapdown() const { return proc_.strapdown(); }
  const LoopCounters& counters() const { return c_; }
  const io::EmifLatchReader& reader() const { return reader_; }
  const io::FrontEnd& front_end() const { return front_; }
  const RotationScheduler& scheduler() const { return sched_; }
  const ParamStore& store() const { return store_; }
  const Compensation& compensation() const { return proc_.compensation(); }
  const nav::FineAlignment& fine_alignment() const { return proc_.fine_alignment(); }
  const Quat& aligned_attitude() const { return proc_.aligned_attitude(); }
  const CycleProcessor& processor() const { return proc_; }
  void set_stage_probe(StageProbe* p) { proc_.set_probe(p); }
  // The board link (app/link_service.h), served from background(); attach before boot().
  void attach_link(LinkService* l) { link_ = l; }
  bool stored_params_loaded() const { return loaded_params_; }
  PathFault path_fault() const { return sched_.fault(); }
  // Base attitude C_t_n from the IMU attitude and the gimbal angles (docs/conventions.md):
  // C_b_t = R_x(outer) * R_z(inner), C_t_n = C_b_n * C_b_t^T.
  static Mat3 base_attitude(const Mat3& C_b_n, double outer_rad, double inner_rad) {
    return CycleProcessor::base_attitude(C_b_n, outer_rad, inner_rad);
  }

 private:
  friend class LinkService;  // serves link requests on the processor, scheduler and store
  static void isr_trampoline(void* ctx);
  void process_cycle(const io::Slot slots[io::kSamplesPerCycle], std::uint16_t take_flags);

  hal::Board& b_;
  FirmwareConfig cfg_;
  CalibrationPlugin* plugin_;
  LinkService* link_ = nullptr;
  io::EmifLatchReader reader_;
  io::FrontEnd front_;
  ParamStore store_;
  RotationScheduler sched_;
  CycleProcessor proc_;
  io::Slot slots_[io::kSamplesPerCycle];
  io::AlignedCycle cyc_;
  Vec3 dth_[io::kSamplesPerCycle];
  Vec3 dv_[io::kSamplesPerCycle];
  // time
  bool have_time_ = false;
  std::uint32_t last_time_us32_ = 0;
  std::uint64_t time_us64_ = 0;
  // loop accounting
  bool have_entry_ = false;
  int cycles_owed_ = 0;  // GPIO edges (cycles) seen but not yet processed
  std::uint32_t last_entry_cycles_ = 0;
  std::uint32_t period_cycles_ = 0, budget_cycles_ = 0;
  bool loaded_params_ = false;
  std::uint32_t last_read_errors_ = 0;
  std::uint32_t last_serial_errors_ = 0;
  LoopCounters c_;
};

}  // namespace app
}  // namespace rins
