// The emulation harness (docs/architecture.md): the one way every host tool runs the navigation
// firmware. It builds the emulated board (hal/emu), the frame source (the emulator's generator with
// the gimbal driven by the firmware's motion commands, or a recording), the truth, and app::Firmware
// with its self-calibration (app::SelfCalibration), and steps them on the board's virtual clock. An
// increment log (--imu-csv) enters the same firmware cycle processor (app::CycleProcessor) after the
// front end, in place of the board's EMIF + front end.
//
// Passes are boots: pass k+1 is a new boot of the same board with its flash kept, so it
// self-calibrates from the set that boot k stored (the input is replayed from its start: the same
// seed, recording or log). rins-emu run, calibrate, montecarlo and hil are thin wrappers.
#pragma once

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "app/firmware.h"
#include "app/link_service.h"
#include "app/self_calibration.h"
#include "emu/results.h"
#include "emu/scenario.h"
#include "emu/truth.h"
#include "hal_emu/emu_board.h"

namespace rins::emu {

// Boot durations the harness accepts: at least one 5 ms cycle, at most 1e7 s (116 days: the
// firmware's 32-bit cycle counters hold 248 days at 200 Hz).
constexpr double kMinRunDurationS = 0.005;
constexpr double kMaxRunDurationS = 1e7;

// Increment logs: the rates accepted, and the lowest white-noise levels the filter takes from a log
// (a noise-free log; docs/calibration-model.md "Noise from the data").
constexpr double kMinLogRateHz = 50.0;
constexpr double kMaxLogRateHz = 4000.0;
constexpr double kLogArwFloor_dpsh = 1e-6;     // deg/sqrt(h)
constexpr double kLogVrwFloor_ugpsHz = 1e-3;   // ug/sqrt(Hz)

// Bad input (file, field or option named in the message): the CLI maps it to exit status 2.
struct HarnessInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct HarnessOptions {
  std::uint64_t seed = 1;
  std::string recording;     // frames from this recording instead of the generator
  std::string imu_csv;       // an increment log through the firmware's cycle processor (no board)
  // Boots (1..5), the flash kept between them; 0 = auto, the recommended procedure: a second boot
  // when the first one self-calibrated from nominal parameters (a new board), else one.
  int passes = 0;
  double duration_s = 0.0;   // per boot; 0: a recording's length, else default_boot_duration_s
  bool selfcal = true;       // the self-calibration plug-in on the rotation path
  bool convergence = true;   // keep the 1 Hz estimate history of every boot's rotation path
  int fifo_depth = 64;       // FPGA latch FIFO, frames
  double rate_hz = 1.0;      // navigation records per second (nav.csv)
  hal_emu::FrameFaults faults;          // injected into every boot's FPGA
  // Synthesized frames made on a worker thread ahead of the board (SynthesisPipeline: the same
  // frames, results and files as in place); false: the generator runs in place in the board's latch.
  bool synthesis_thread = true;
  std::vector<std::uint8_t> flash;      // initial flash image (empty: erased)
  // rins-emu hil: a boot has no end time (the board runs on in navigation until rebooted or the
  // tool stops; generator input only), the firmware serves the board link (app::LinkService) on
  // the board's host link, and the path after fine alignment self-calibrates only when armed
  // (CAL_START) unless path_after_alignment.
  bool endless = false;
  bool link = false;
  app::LinkConfig link_cfg;
  bool path_after_alignment = true;
};

// A boot's default length: the scenario's timeline, + 1 s with a rotation path and the
// self-calibration so the path closes inside the boot. rins-emu generate writes recordings this long.
double default_boot_duration_s(const Scenario& s, bool selfcal);

// One line naming every count that shows damaged input (recording damage ranges, latch reader faults,
// missing frames, front-end plausibility) and the invalid cycles, or "" for clean input.
std::string input_damage_summary(const app::Firmware& fw, std::size_t recording_damage);

// The self-calibration the firmware is built with for a scenario: the filter's noise model from the
// sensor specs (the scenario's [noise], or [filter] overrides), the [filter] options, the site as
// rotation centre (rins-emu path-check runs the same filter configuration). data_arw / data_vrw
// (deg/sqrt(h), ug/sqrt(Hz)) >= 0: the levels an increment log's static part gave (the [filter] keys
// still win).
app::SelfCalConfig make_selfcal_config(const Scenario& s, double data_arw = -1.0, double data_vrw = -1.0);

// Flash geometry of the emulated board (hal_emu::BoardConfig defaults).
hal_emu::EmuFlash make_board_flash();

// What a tool watches while the harness runs (all optional).
class HarnessObserver {
 public:
  virtual ~HarnessObserver() = default;
  virtual void on_boot(int boot) { (void)boot; }
  virtual void on_step() {}                                 // after every main-loop pass
  virtual void on_record(const app::NavRecord& r) { (void)r; }
  virtual void on_boot_end(int boot) { (void)boot; }
};

class Harness {
 public:
  Harness(const Scenario& s, const HarnessOptions& o);
  ~Harness();
  Harness(const Harness&) = delete;
  Harness& operator=(const Harness&) = delete;

  // Every boot from start to end. Throws HarnessInputError on bad input, std::runtime_error when the
  // firmware cannot boot.
  void run(HarnessObserver* obs = nullptr);

  // Step interface (rins-emu hil): boot() starts the next boot, step() runs one main-loop pass
  // (false once this boot's board has shut down), end_boot() collects its result and keeps its flash.
  void boot();
  bool step();
  void end_boot();
  // A reboot of the board: this boot ends (its flash kept), the next one starts.
  void reboot() {
    end_boot();
    boot();
  }

  int boots_started() const { return boots_; }
  bool board_mode() const { return opt_.imu_csv.empty(); }
  // The current boot's firmware (board input only) and board.
  app::Firmware* firmware();
  hal_emu::EmuBoard* board();
  app::LinkService* link();  // the current boot's link service (options.link), else null
  // The current boot's cycle processor and self-calibration (every input).
  const app::CycleProcessor& processor() const;
  const app::SelfCalibration* selfcal() const;
  const TruthModel* truth() const;   // generator input only
  // Damaged byte ranges the current boot's recording reader found so far (0 without a recording).
  std::size_t recording_damage_count() const;
  // input_damage_summary of the last ended boot whose input was damaged ("" when every boot was clean).
  const std::string& input_damage() const { return damage_; }
  double boot_duration_s() const { return duration_s_; }
  const std::vector<std::uint8_t>& flash() const { return flash_; }

  // The last completed self-calibration (result() valid when have_result()); all boots' counts.
  bool have_result() const { return have_result_; }
  const RunResult& result() const { return result_; }
  int completed_selfcals() const { return completed_; }
  // After run(): throws unless every boot completed its self-calibration (HarnessInputError for an
  // increment log too short for the scenario's timeline, std::runtime_error otherwise).
  void require_result() const;

  const Scenario& scenario() const { return s_; }
  const app::FirmwareConfig& firmware_config() const { return fw_cfg_; }
  const app::SelfCalConfig& selfcal_config() const { return sc_cfg_; }

 private:
  struct BoardBoot;
  struct LogBoot;
  void sample(double t_s);
  void finish_boot_result();
  void probe_log();
  int boots_planned() const;  // options.passes, or the auto rule given the boots so far

  Scenario s_;
  HarnessOptions opt_;
  app::FirmwareConfig fw_cfg_;
  app::SelfCalConfig sc_cfg_;
  double duration_s_ = 0.0;
  std::string damage_;
  std::vector<std::uint8_t> flash_;
  NoiseLevel gyro_noise_, accel_noise_;
  double log_end_s_ = 0.0;   // increment log: cycle time of its last row
  double log_stop_s_ = 0.0;  // > 0: the rotation path closes here ([path]'s end or --duration)
  std::unique_ptr<BoardBoot> bb_;
  std::unique_ptr<LogBoot> lb_;
  int boots_ = 0;
  int completed_ = 0;
  double last_time_s_ = 0.0;  // cycle time at the end of the last boot
  bool first_calibrated_start_ = false;
  bool boot_from_store_ = false;  // the current boot loaded a stored parameter set
  std::string first_start_set_ = "nominal";
  int reference_from_ = 0;
  bool have_result_ = false;
  RunResult result_;
  // truth window of the bias instability, convergence history of the current boot and of the
  // completed boots before it
  Vec3 fl_g_ = Vec3::Zero(), fl_a_ = Vec3::Zero();
  std::uint64_t fl_n_ = 0;
  double next_conv_t_ = -1.0;
  std::vector<std::vector<double>> conv_, conv_done_;
};

// Every boot of a harness; the result of the last one. Throws HarnessInputError on bad input (an
// increment log too short for the scenario's timeline included) and std::runtime_error when a boot's
// self-calibration did not complete.
RunResult run_calibration(const Scenario& s, const HarnessOptions& o);

}  // namespace rins::emu
