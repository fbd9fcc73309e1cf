// The hardware-free part of the navigation firmware's 200 Hz cycle (docs/firmware.md "Cycle
// processor"): per-sample compensation with the current parameters, the mode machine (coarse
// alignment, fine alignment, the rotation path with the self-calibration plug-in, navigation), the
// closed-loop feedback and the output records. app::Firmware drives it from the GPIO interrupt after
// the EMIF reader and the front end; a host tool with an increment log (rins-emu calibrate --imu-csv)
// drives the same object with increments in place of EMIF + front end. Nothing here touches a
// peripheral: requests for the rotation path and for a parameter save are handed out
// (take_path_start / take_save) and served by the caller's background work.
//
// Firmware code: C++14, no heap, no exceptions; every call is bounded (at most kMaxSamples samples).
#pragma once

#include <cstdint>

#include "app/calibration_plugin.h"
#include "app/compensation.h"
#include "app/param_store.h"
#include "common/imu_params.h"
#include "common/types.h"
#include "nav/alignment.h"
#include "nav/strapdown.h"

namespace rins {
namespace app {

enum class Mode : std::uint8_t { kBoot = 0, kCoarseAlign = 1, kFineAlign = 2, kSelfCal = 3, kNavigation = 4, kFault = 5 };
// The board link's mode names (link::link_mode_name of the mode's link code): one vocabulary in
// nav.csv, log.txt, counters.json, rins status and the telemetry CSV.
const char* mode_name(Mode m);

enum OutputFlag : std::uint32_t {
  kOutCycleInvalid = 1u << 0,    // some cycle since the last record was invalid (rule in front_end.h)
  kOutBridged = 1u << 1,
  kOutOverflow = 1u << 2,
  kOutResync = 1u << 3,
  kOutFogInvalid = 1u << 4,
  kOutEncoderStale = 1u << 5,
  kOutPigaOverrange = 1u << 6,
  kOutOverrun = 1u << 7,         // late or long ISR since the last record
  kOutPathFault = 1u << 8,       // the rotation path was aborted
  kOutSerialErrors = 1u << 9,    // motion-controller serial errors since the last record
  kOutReadErrors = 1u << 10,     // torn/bad-check/repeat/late frames since the last record
  kOutNoStoredParams = 1u << 11, // booted without a valid stored parameter set
};

struct NavRecord {
  double t_s;
  Mode mode;
  std::uint32_t flags;           // OutputFlag, accumulated since the previous record
  double lat_rad, lon_rad, h_m;
  Vec3 v_n_mps;
  double roll_rad, pitch_rad, heading_rad;            // IMU (body) attitude
  double base_roll_rad, base_pitch_rad, base_heading_rad;  // turntable base from IMU + encoders
  double enc_outer_rad, enc_inner_rad;
  std::uint32_t cycle;
};

struct ProcessorConfig {
  double lat_rad = 0.0, lon_rad = 0.0, h_m = 0.0;  // site (static base)
  double coarse_s = 120.0;       // coarse alignment ends at this time (s, cycle time axis)
  double fine_s = 180.0;         // fine alignment length after it (s)
  bool rotation_path = false;    // a rotation path (and self-calibration) is configured
  // The path follows fine alignment without a request (false: only when armed, arm_path()).
  bool path_after_alignment = true;
  bool save_after_selfcal = true;
  // Test/bench entry: skip alignment, start navigating at the first full cycle from this state.
  bool start_in_navigation = false;
  nav::NavState initial_state;
  nav::StrapdownConfig strapdown;
  nav::FineConfig fine;
  nav::CoarseConfig coarse;
  std::uint32_t output_decimation = 200;  // cycles per output record (200 = 1 Hz at 200 Hz)
};

// One navigation cycle of raw (aligned, uncompensated) increments, as the front end delivers them.
struct IncrementCycle {
  static constexpr int kMaxSamples = nav::kMaxSubsamples;
  const Vec3* dtheta_rad = nullptr;  // n samples each
  const Vec3* dv_mps = nullptr;
  int n = 0;
  double dt_s = 0.0;                 // sample length
  double t_s = 0.0;                  // end of the cycle's last sample (cycle time axis)
  std::uint16_t flags = 0;           // io::CycleFlag bits
  double enc_outer_rad = 0.0, enc_inner_rad = 0.0;  // gimbal angles at t_s
};

// The rotation path as the caller sees it in this cycle (the scheduler on a board; the timeline for an
// increment log).
struct PathStatus {
  bool moving = false;     // a stage is being commanded or turning
  bool finished = false;   // all stages done and the path duration elapsed
  bool aborted = false;    // the path stopped with a fault
};

struct ProcessorCounters {
  std::uint32_t cycles = 0;            // cycles given to process()
  std::uint32_t priming_cycles = 0;
  std::uint32_t invalid_cycles = 0;
  std::uint32_t rejected_cycles = 0;   // n or dt out of range: not processed
  std::uint32_t coarse_failures = 0;
  std::uint32_t nav_rejected = 0;
  std::uint32_t output_dropped = 0;
  std::uint32_t mode_changes = 0;
  std::uint32_t selfcal_results = 0;   // self-calibrations whose result was applied
};

// Per-stage markers for timing probes (the target timing image measures each stage's cost).
// kInput: a cycle was handed to process() (what ran before it: EMIF reader and front end).
enum class Stage : std::uint8_t { kCompensation = 0, kModeWork = 1, kSelfCal = 2, kOutput = 3, kInput = 4 };
class StageProbe {
 public:
  virtual void mark(Stage finished_stage) = 0;

 protected:
  ~StageProbe() = default;
};

constexpr int kOutputRing = 256;

class CycleProcessor {
 public:
  CycleProcessor() = default;
  void configure(const ProcessorConfig& cfg, CalibrationPlugin* plugin);
  // Boot: the compensation set in use (stored or prior; refused sets fall back to nominal), whether
  // it came from the store and the store's run count.
  void start(const ImuParams& params, bool from_store, std::uint32_t run_count);
  void set_probe(StageProbe* p) { probe_ = p; }
  // A fatal boot problem (bad configuration, no FPGA): kFault, no cycle is processed any more.
  void enter_fault() { set_mode(Mode::kFault); }

  // One cycle. Bounded: n <= kMaxSamples, else the cycle is counted as rejected.
  void process(const IncrementCycle& cyc, const PathStatus& path);
  // Flags from outside the processor (reader, serial, loop) for the next record.
  void add_flags(std::uint32_t f) { out_flags_ |= f; }

  // The path start requested at the end of fine alignment (time, s); true once per request.
  bool take_path_start(double* t_s);
  bool path_start_pending() const { return path_start_req_; }
  // A completed self-calibration's parameters to store; true once per result.
  bool take_save(ImuParams* params, ParamMeta* meta);

  // Requests from the board link (background, under the IRQ lock). During boot and alignment:
  // arm (or disarm) the path after fine alignment; false once alignment has ended.
  bool arm_path(bool armed);
  bool path_armed() const { return path_armed_; }
  // In navigation: a new rotation path with self-calibration from the current navigation state,
  // started at the next cycle. False in any other mode or without a configured path.
  bool request_path();
  // A new compensation set (the host's parameter write); false (nothing changed) if refused.
  bool set_params(const ImuParams& p) { return comp_.set(p); }

  bool pop_output(NavRecord* out);
  Mode mode() const { return mode_; }
  double time_s() const { return t_s_; }
  double nav_start_time_s() const { return nav_start_s_; }
  double path_start_time_s() const { return path_start_t_s_; }
  const nav::Strapdown& strapdown() const { return nav_; }
  const Compensation& compensation() const { return comp_; }
  const nav::FineAlignment& fine_alignment() const { return fine_; }
  const Quat& aligned_attitude() const { return q_aligned_; }
  const ProcessorCounters& counters() const { return c_; }
  const ProcessorConfig& config() const { return cfg_; }
  double enc_outer_rad() const { return enc_outer_rad_; }
  double enc_inner_rad() const { return enc_inner_rad_; }
  bool enc_stale() const { return enc_stale_; }
  // Base attitude C_t_n from the IMU attitude and the gimbal angles (docs/conventions.md):
  // C_b_t = R_x(outer) * R_z(inner), C_t_n = C_b_n * C_b_t^T.
  static Mat3 base_attitude(const Mat3& C_b_n, double outer_rad, double inner_rad);

 private:
  void set_mode(Mode m);
  void emit_record();
  void end_of_fine_alignment();
  void begin_path(const nav::NavState& s);
  void selfcal_cycle(const IncrementCycle& cyc, const PathStatus& path);
  void mark(Stage s) {
    if (probe_ != nullptr) probe_->mark(s);
  }

  ProcessorConfig cfg_;
  CalibrationPlugin* plugin_ = nullptr;
  StageProbe* probe_ = nullptr;
  Compensation comp_;
  nav::Strapdown nav_;
  nav::CoarseAlignment coarse_;
  nav::FineAlignment fine_;
  Mode mode_ = Mode::kBoot;
  Vec3 dth_[IncrementCycle::kMaxSamples];
  Vec3 dv_[IncrementCycle::kMaxSamples];
  double t_s_ = 0.0;
  double nav_start_s_ = 0.0;
  double coarse_end_s_ = 0.0, fine_end_s_ = 0.0;
  Quat q_aligned_ = Quat::Identity();
  double enc_outer_rad_ = 0.0, enc_inner_rad_ = 0.0;
  bool enc_stale_ = false;
  // requests to the caller's background work
  bool path_start_req_ = false;
  bool path_armed_ = false;
  bool path_req_ = false;          // a path from navigation, requested
  bool save_req_ = false;
  double path_start_t_s_ = 0.0;
  ImuParams params_to_save_;
  ImuParams params_before_selfcal_;  // the compensation when the self-calibration began
  ParamMeta meta_to_save_;
  std::uint32_t run_count_ = 0;
  // output
  std::uint32_t out_flags_ = 0;
  std::uint32_t cycles_since_out_ = 0;
  NavRecord ring_[kOutputRing];
  int ring_head_ = 0, ring_len_ = 0;
  ProcessorCounters c_;
};

}  // namespace app
}  // namespace rins
