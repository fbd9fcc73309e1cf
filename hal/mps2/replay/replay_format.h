// File formats of the target replay (hal/mps2/replay): the input recording the Cortex-M7 image reads
// through semihosting, and the result / timing records it writes. The host reference program
// (tests/target) reads and writes the same bytes, so the two runs can be compared byte for byte.
//
// Input "rins-target-recording/1" (little-endian):
//   RecordingHeader (128 bytes), then n_frames FPGA latch frames of 64 bytes each
//   (common/fpga_frame.h layout, one per 250 us sample, CRC-checked).
// The frames are what the FPGA would latch: FOG counts are 4 ms (16 samples) late, PIGA counters are
// free-running piga_counter_bits-bit snapshots. The header carries the scale factors and the initial
// navigation state (known alignment: the replay tests the mechanization, not the alignment).
//
// Output: one ResultRecord (128 bytes) per 200 Hz cycle, then one CalibRecord (the filter's final
// estimates), then one SummaryRecord.
#pragma once

#include <cstdint>

namespace rins {
namespace replay {

constexpr char kRecordingMagic[8] = {'R', 'I', 'N', 'S', 'T', 'R', 'C', '1'};
constexpr std::uint32_t kRecordingVersion = 1u;

struct RecordingHeader {
  char magic[8];                  // kRecordingMagic
  std::uint32_t version;          // kRecordingVersion
  std::uint32_t n_frames;         // frames that follow
  double fog_lsb_rad;             // FOG count weight (rad per count)
  double piga_lsb_mps;            // PIGA pulse weight (m/s per pulse)
  std::uint32_t piga_counter_bits;// width of the FPGA pulse counters
  std::uint32_t fog_delay_samples;// FOG output delay in whole samples (16 = 4 ms)
  double sample_dt_s;             // 250e-6
  double lat0_rad, lon0_rad, h0_m;// initial position
  double q0_b_n[4];               // initial attitude (w, x, y, z), Hamilton, body to ENU
  double t0_s;                    // time of the initial state: frame i ends at FPGA time
                                  // (i + 1) * sample_dt_s; cycle 0 (frames 0..19) only primes the
                                  // delay line and the pulse counters, so t0_s = (20 - delay) * dt
  std::uint8_t reserved[128 - 8 - 4 - 4 - 8 - 8 - 4 - 4 - 8 - 24 - 32 - 8];
};
static_assert(sizeof(RecordingHeader) == 128, "RecordingHeader is 128 bytes");

struct ResultRecord {
  std::uint32_t cycle;            // 1-based 200 Hz cycle index
  std::uint32_t status;           // nav::UpdateStatus of the cycle
  std::uint32_t missing_samples;  // samples of the cycle that were bridged (bad frame)
  std::uint32_t cycle_flags;      // io::CycleFlag bits
  double t_s;                     // time of the cycle end
  double q_b_n[4];                // attitude (w, x, y, z)
  double v_n_mps[3];              // ENU velocity
  double lat_rad, lon_rad, h_m;   // position
  double dtheta_sum_rad[3];       // raw increment sums of the cycle (after delay alignment)
};
static_assert(sizeof(ResultRecord) == 128, "ResultRecord is 128 bytes");

// Stages that are timed separately (instruction counts under QEMU -icount, docs/timing.md).
enum Stage : std::uint32_t {
  kStageIngest = 0,       // EMIF latch reader: poll the FIFO (32 bus reads + CRC per frame), take_cycle
  kStageFrontEnd = 1,     // io::FrontEnd: PIGA pulse counting + FOG delay line + bridging, counts ->
                          // increments
  kStageComp = 2,         // calib::SensorCompensation of the 20 samples with the current estimates
  kStageMech = 3,         // nav::Strapdown::update (coning/sculling, velocity, position, attitude)
  kStageFilterIsr = 4,    // CalibrationFilter::on_cycle_isr (Phi integration, epoch latch, feedback)
  kStageFilterSlice = 5,  // one CalibrationFilter::background_slice (propagation / update slices)
  kStageCycle = 6,        // the whole 200 Hz cycle: all of the above, incl. that cycle's slice
  kStageFrame = 7,        // per frame: ingest / 20 (worst = worst cycle's ingest / 20)
  kNumStages = 8,
};

struct StageTiming {
  std::uint32_t worst_ticks;      // worst single cycle (kStageFrame: worst single frame)
  std::uint32_t worst_cycle;      // cycle index of the worst (kStageFrame: frame index)
  std::uint64_t total_ticks;      // sum over the scenario
};

// The calibration filter's result at the end of the recording: every ImuParams entry
// (common/imu_params.h order, SI, forward sense) and its 1-sigma.
struct CalibRecord {
  char magic[8];                  // "RINSCAL1"
  std::uint32_t epochs, updates, gated, recoveries;
  double value_si[34];
  double sigma_si[34];
};

struct SummaryRecord {
  char magic[8];                  // "RINSSUM1"
  std::uint32_t cycles;
  std::uint32_t frames;
  std::uint32_t bad_frames;
  std::uint32_t rejected_cycles;
  std::uint32_t stamp_overhead_ticks;  // cost of one stamp pair, subtracted from every figure
  std::uint32_t stack_peak_bytes;      // 0 on the host
  StageTiming stage[kNumStages];
};

}  // namespace replay
}  // namespace rins
