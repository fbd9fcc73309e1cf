// File formats of the target replay (targets/replay): the input the Cortex-M7 image reads through
// semihosting, and the result / timing records it writes. The host reference program (tests/target)
// reads and writes the same bytes, so the two runs can be compared field by field.
//
// Input "rins-target-recording/2" (little-endian):
//   RecordingHeader (128 bytes), ReplayConfig (the firmware's configuration: site, timeline, rotation
//   path, prior, self-calibration options), then n_frames FPGA latch frames of 64 bytes each
//   (common/fpga_frame.h layout, one per 250 us sample, CRC-checked), written by
//   tests/target/scenario_gen.cpp. The frames are what the FPGA would latch: FOG counts are 4 ms
//   (16 samples) late, PIGA counters are free-running piga_counter_bits-bit snapshots, gimbal encoder
//   words of each frame's time.
// Or a rins-emu recording (common/recording.h) plus a separate file holding one ReplayConfig.
//
// Output: one ResultRecord (128 bytes) per 200 Hz cycle, then one CalibRecord (the self-calibration
// filter's final estimates; zero epochs when it never ran), then one SummaryRecord.
#pragma once

#include <cstdint>

namespace rins {
namespace replay {

constexpr char kRecordingMagic[8] = {'R', 'I', 'N', 'S', 'T', 'R', 'C', '1'};
constexpr std::uint32_t kRecordingVersion = 2u;
constexpr char kConfigMagic[8] = {'R', 'I', 'N', 'S', 'C', 'F', 'G', '1'};

struct RecordingHeader {
  char magic[8];                  // kRecordingMagic
  std::uint32_t version;          // kRecordingVersion
  std::uint32_t n_frames;         // frames that follow the ReplayConfig
  double fog_lsb_rad;             // FOG count weight (rad per count)
  double piga_lsb_mps;            // PIGA pulse weight (m/s per pulse)
  std::uint32_t piga_counter_bits;// width of the FPGA pulse counters
  std::uint32_t fog_delay_samples;// FOG output delay in whole samples (16 = 4 ms)
  double sample_dt_s;             // 250e-6; frame i ends at FPGA time (i + 1) * sample_dt_s
  std::uint8_t reserved[128 - 8 - 4 - 4 - 8 - 8 - 4 - 4 - 8];
};
static_assert(sizeof(RecordingHeader) == 128, "RecordingHeader is 128 bytes");

enum ConfigOption : std::uint32_t {
  kOptSelfCal = 1u << 0,           // app::SelfCalibration configured (else the plug-in stays inactive)
  kOptVelocityRows = 1u << 1,      // CalibConfig::use_velocity_measurement
  kOptMidpoint = 1u << 2,          // CalibConfig::midpoint_linearisation
  kOptForceReference = 1u << 3,    // SelfCalConfig::force_reference_attitude
  kOptLeverSplit = 1u << 4,        // CalibConfig::lever_split_unobservable
  kOptTraditional = 1u << 5,       // CalibModel::kTraditional (else kPaper)
};

constexpr int kMaxPathStages = 32;  // app::kMaxStages

struct PathStageRecord {
  std::uint32_t axis;             // 0 outer, 1 inner (hal::motion::AxisId)
  std::uint32_t reserved;
  double angle_rad;               // signed, relative
  double t_start_s;               // relative to the path start (end of fine alignment)
};

// The firmware's configuration (what emulator/harness builds from a scenario: make_firmware_config,
// make_selfcal_config), in SI units.
struct ReplayConfig {
  char magic[8];                  // kConfigMagic
  double lat_rad, lon_rad, h_m;   // site (static base)
  double coarse_s, fine_s;        // timeline: coarse alignment ends at coarse_s, fine lasts fine_s
  double path_rate_radps, path_accel_radps2, path_duration_s;
  std::uint32_t n_stages;         // rotation path stages (0: navigation after fine alignment)
  std::uint32_t options;          // ConfigOption bits
  std::int32_t cycles_per_step;   // navigation cycles per Kalman epoch
  std::uint32_t relinearise_after_ms;  // SelfCalConfig::relinearise_after_s in ms (0: never)
  // The arguments of calib::default_calib_config (SI: rad/sqrt(s), (m/s)/sqrt(s), rad/s, m/s^2).
  double gyro_arw, accel_vrw, gyro_bias_instability, accel_bias_instability;
  double vel_meas_sigma_mps;
  double reference_attitude_tau_s;
  double feedback_sigma_ratio;
  double prior_si[34];            // the compensation the firmware boots with (imu_params.h order)
  PathStageRecord stages[kMaxPathStages];
};

// app::Mode values (boot, coarse, fine, selfcal, nav, fault).
constexpr int kNumModes = 6;

struct ResultRecord {
  std::uint32_t cycle;            // the firmware's processed cycles so far (LoopCounters::cycles)
  std::uint32_t mode;             // app::Mode after the cycle
  std::uint32_t bridged_samples;  // front end: samples bridged so far
  std::uint32_t invalid_cycles;   // cycle processor: invalid cycles so far
  double t_s;                     // cycle time (FPGA time of its last sample)
  double q_b_n[4];                // attitude (w, x, y, z): strapdown, fine alignment, coarse result
  double v_n_mps[3];              // ENU velocity
  double lat_rad, lon_rad, h_m;   // position
  double dtheta_sum_rad[3];       // strapdown: compensated increment sums of the cycle (0 before)
};
static_assert(sizeof(ResultRecord) == 128, "ResultRecord is 128 bytes");
static_assert(sizeof(PathStageRecord) == 24, "no padding");

// Parts of the 200 Hz cycle that are timed separately (instruction counts under QEMU -icount,
// docs/timing.md), delimited by the board's ISR entry/exit and the cycle processor's StageProbe.
enum Stage : std::uint32_t {
  kStageInput = 0,       // ISR entry -> cycle processor: EMIF latch reader (poll + take_cycle), front
                         // end, counts -> increments, loop accounting (incl. the ISR's tail)
  kStageComp = 1,        // per-sample compensation with the current parameters
  kStageModeWork = 2,    // the mode's work: coarse accumulation / fine-alignment step / strapdown
  kStageSelfCalIsr = 3,  // the self-calibration plug-in's ISR part (on_cycle, feedback)
  kStageOutput = 4,      // output record (every output_decimation cycles)
  kStageIsr = 5,         // the whole ISR
  kStageBackground = 6,  // the main-loop pass after it (scheduler, filter background slice, store)
  kStageCycle = 7,       // ISR + background pass
  kNumStages = 8,
};

struct StageTiming {
  std::uint32_t worst_ticks;      // worst single cycle
  std::uint32_t worst_cycle;      // board edge index of the worst
  std::uint64_t total_ticks;      // sum over the cycles of this mode
};

// The self-calibration filter's result at the end of the recording: every ImuParams entry
// (common/imu_params.h order, SI, forward sense) and its 1-sigma.
struct CalibRecord {
  char magic[8];                  // "RINSCAL1"
  std::uint32_t epochs, updates, gated, recoveries;
  double value_si[34];
  double sigma_si[34];
};

struct SummaryRecord {
  char magic[8];                  // "RINSSUM2"
  std::uint32_t cycles;           // 200 Hz edges raised
  std::uint32_t frames;           // frames the latch reader accepted
  std::uint32_t bad_frames;       // reader rejects + recording damage events
  std::uint32_t rejected_cycles;  // strapdown updates rejected
  std::uint32_t stamp_overhead_ticks;  // cost of one stamp pair, subtracted from every figure
  std::uint32_t stack_peak_bytes;      // 0 on the host
  std::uint32_t final_mode;       // app::Mode at the end
  std::uint32_t mode_changes;
  std::uint32_t selfcal_runs;     // app::SelfCalibration begin() calls
  std::uint32_t selfcal_finished; // 1: end() ran after a completed path
  std::uint32_t param_saves;      // parameter sets written to the (RAM) flash
  std::uint32_t stages_done;      // rotation-path stages the scheduler saw completed
  std::uint32_t path_fault;       // app::PathFault
  std::uint32_t output_records;   // NavRecords the firmware emitted
  std::uint32_t motion_acks;      // stage commands the motion responder acknowledged
  std::uint32_t overrun_late;     // firmware loop counters
  std::uint32_t catchup_cycles;
  std::uint32_t mode_cycles[kNumModes];           // cycles per mode (mode at ISR entry)
  std::uint32_t reserved;
  StageTiming stage[kNumModes][kNumStages];       // per mode (at ISR entry) and stage
};

static_assert(sizeof(ReplayConfig) == 1184, "ReplayConfig is 1184 bytes (no padding)");
static_assert(sizeof(SummaryRecord) == 104 + 16 * kNumModes * kNumStages, "no padding");

}  // namespace replay
}  // namespace rins
