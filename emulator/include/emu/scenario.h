// Scenario: everything the emulator needs to synthesize a run (docs/interfaces.md section 4,
// extended with [board]). Loaded from TOML with strict checking: unknown keys, wrong types and
// out-of-range values throw ScenarioError("FILE:LINE:COL: what is wrong"); a typo never falls back
// to a default. docs/emulator.md lists every key, unit and default.
//
// Time origin (the "scenario time axis", seconds): t = 0 is the start of coarse alignment, i.e. the
// start of the recording. The rotation path starts at path_start_s() = coarse + fine alignment; the
// path's own clock (Table 1 of the paper, 0..1800 s) is t - path_start_s(). The base is static for
// t < path_start_s() + initial_static_s, and also for t < 0 (the board was powered before).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/imu_params.h"

namespace rins::emu {

struct ScenarioError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// kOuter/kInner: the dual-axis gimbal. kBodyX/Y/Z: an ideal three-axis turntable rotating the IMU
// about its own body axis (docs/emulator.md "Three-axis turntable"); no encoders see these.
enum class GimbalAxis : std::uint8_t { kOuter = 0, kInner = 1, kBodyX = 2, kBodyY = 3, kBodyZ = 4 };
inline bool is_body_axis(GimbalAxis a) { return a == GimbalAxis::kBodyX || a == GimbalAxis::kBodyY || a == GimbalAxis::kBodyZ; }
const char* axis_name(GimbalAxis a);  // "outer", "inner", "x", "y", "z"

struct Stage {
  GimbalAxis axis = GimbalAxis::kOuter;
  double angle_rad = 0.0;  // signed rotation, right-handed about the axis (docs/conventions.md)
};

struct Site {
  double lat_deg = 28.2;   // geodetic latitude of the turntable rotation centre
  double lon_deg = 112.99;  // longitude
  double height_m = 50.0;  // ellipsoidal height
};

struct Timeline {
  double coarse_alignment_s = 120.0;
  double fine_alignment_s = 180.0;
};

struct Path {
  double rate_dps = 20.0;          // cruise rate of every stage, deg/s
  double accel_dps2 = 20.0;        // finite angular acceleration/deceleration, deg/s^2 (trapezoid)
  double initial_static_s = 180.0; // static time at the start of the path
  double stage_period_s = 90.0;    // one stage = rotate, then park for the rest of the period
  std::vector<Stage> stages;       // default: the paper's Table 1 (540 s stage corrected)
  bool given = false;              // the scenario file has a [path] table (an increment log checks it)
  bool has_body_stages() const {
    for (const Stage& st : stages)
      if (is_body_axis(st.axis)) return true;
    return false;
  }
};

// Noise of the sensors (reporting units, as in the TOML). Bias instability is generated as a
// flicker (1/f) approximation by a sum of first-order Gauss-Markov processes (docs/emulator.md);
// the value is the IEEE-952 coefficient B: the Allan-deviation floor is B * sqrt(2 ln2 / pi) = 0.664 B.
struct Noise {
  double gyro_arw_dpsh = 1.0e-4;                 // deg/sqrt(h)
  double gyro_bias_instability_dph = 2.0e-4;     // deg/h
  double accel_vrw_ugpsHz = 2.0;                 // ug/sqrt(Hz)
  double accel_bias_instability_ug = 0.5;        // ug
};

// Board (FPGA, sensor electronics, motion controller) parameters: extension of interfaces.md.
struct Board {
  double fog_lsb_rad = 0.001 * 4.84813681109536e-6;  // FOG output pulse weight (0.001 arcsec)
  double fog_delay_s = 0.004;       // group delay of the FOG's output low-pass filter
  double fog_cutoff_hz = 200.0;     // cut-off of that low-pass filter
  double piga_lsb_mps = 1.0e-5;     // I/F converter pulse weight, m/s per pulse
  int piga_counter_bits = 24;       // width of the FPGA's free-running up/down counters, 8..32
  int encoder_bits = 23;            // encoder resolution, bits per revolution (1..32)
  double encoder_rate_hz = 2000.0;  // motion-controller encoder sampling rate
  double encoder_latency_s = 200e-6;// serial-link latency from encoder sample to FPGA register
  double frame_rate_hz = 4000.0;    // FPGA latch rate
  double nav_rate_hz = 200.0;       // navigation interrupt rate (frame_rate_hz / nav_rate_hz integer)
  // Sensor ranges: the firmware's per-sample plausibility limits (docs/firmware.md "Front end").
  double fog_range_dps = 2000.0;          // FOG rate range, deg/s
  double piga_range_g = 30.0;             // PIGA specific-force range, g
  double gimbal_rate_range_dps = 1000.0;  // highest gimbal axis rate, deg/s (the [path] rate_dps limit)
  int outer_axis = 0;               // outer gimbal axis in the base frame: 0 = base x (East), 1 = base y (North)
  // Orientation of the base (marble) in ENU, docs/conventions.md Euler angles: C_t_n =
  // Rz(-heading) Rx(pitch) Ry(roll). Default 0: base x East, y North, z Up.
  double base_heading_deg = 0.0;    // base y axis from North, clockwise
  double base_pitch_deg = 0.0;      // base y axis above the horizontal
  double base_roll_deg = 0.0;       // base x axis down about base y
};

// [filter]: options of the firmware's self-calibration filter (docs/emulator.md "[filter]"). The
// defaults are the documented model; every value a run used is echoed in calibration.json "filter".
struct FilterOptions {
  std::string model = "paper";  // "paper" (43 states) | "traditional" (no Kw) | "paper-size" (+6 size-effect)
  // The filter's white-noise model; < 0: the scenario's [noise] (the emulated sensors' own values).
  double gyro_arw_dpsh = -1.0;             // deg/sqrt(h)
  double accel_vrw_ugpsHz = -1.0;          // ug/sqrt(Hz)
  double reference_attitude_tau_s = 300.0; // F/H at the reference attitude (0: the strapdown's)
  // "auto": the reference attitude in a pass that starts from a calibrated set; "always": in every
  // pass (also from nominal parameters).
  std::string reference_attitude = "auto";
  double feedback_sigma_ratio = 0.2;       // feed a calibration state back once sigma < ratio * prior
  bool velocity_rows = false;              // the velocity rows of the measurement (eq. 23)
  bool lever_split_unobservable = true;    // reset the lever-arm split to its prior after each epoch
  bool midpoint_linearisation = false;     // F/H between the applied and the best estimates
  int cycles_per_step = 20;                // navigation cycles per Kalman epoch (1..200)
  double size_prior_sigma_mm = 50.0;       // paper-size: 1-sigma of the six size-effect parameters
  // A boot from nominal parameters relinearises the filter at this fraction of its path (0: never;
  // 0.5 for a board that gets one path, docs/calibration-model.md section 8).
  double relinearise_fraction = 0.0;
};

// [imu]: where each accelerometer sits (docs/emulator.md "[imu]").
struct ImuLayout {
  // Offset (m, body frame) of accelerometer x, y, z from the accelerometer-triad centre
  // (lever_outer + lever_inner); default all zero: every accelerometer at the triad centre.
  Vec3 accel_offset_m[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  bool any() const {
    return !accel_offset_m[0].isZero(0.0) || !accel_offset_m[1].isZero(0.0) || !accel_offset_m[2].isZero(0.0);
  }
};

// [alignment]: options of the firmware's coarse and fine alignment (docs/emulator.md "[alignment]");
// the fine alignment's white-noise model is the scenario's [noise]. Echoed by rins-emu align.
struct AlignmentOptions {
  std::string coarse_method = "inertial";  // "inertial" | "analytic"
  double zero_velocity_sigma_mps = 1e-5;   // zero-velocity measurement noise (base motion, quantisation)
  double gyro_bias_sigma_dph = 0.01;       // fine alignment's gyro bias prior (1 sigma)
  double accel_bias_sigma_ug = 50.0;       // accel bias prior (1 sigma)
};
// [base_motion]: sway and vibration of the base (docs/emulator.md "[base_motion]"); default none. The
// sway turns the base about its rotation centre: S(t) = Rz(a_z) Rx(a_x) Ry(a_y) between the nominal
// base frame ([board] base_*_deg) and the swaying one, a_k = deterministic sine + random part. The
// vibration displaces the base in ENU. Random parts: first-order Gauss-Markov spectra (sigma, tau)
// cut off at random_bandwidth_hz, synthesised as kBaseMotionComponents sines per axis from the
// scenario's seed; everything is analytic in time, so the truth attitude/increments stay exact.
constexpr int kBaseMotionComponents = 16;
struct BaseMotion {
  double sway_amplitude_deg[3] = {0.0, 0.0, 0.0};  // about base x, y, z
  double sway_period_s[3] = {10.0, 10.0, 10.0};
  double sway_phase_deg[3] = {0.0, 0.0, 0.0};
  double random_angle_sigma_deg = 0.0;             // per axis
  double random_angle_tau_s = 1.0;
  double vibration_amplitude_m[3] = {0.0, 0.0, 0.0};  // displacement E, N, U
  double vibration_period_s[3] = {1.0, 1.0, 1.0};
  double vibration_phase_deg[3] = {0.0, 0.0, 0.0};
  double random_displacement_sigma_m = 0.0;        // per axis
  double random_displacement_tau_s = 1.0;
  double random_bandwidth_hz = 5.0;                // cut-off of both random parts
  bool active() const {
    bool a = random_angle_sigma_deg > 0.0 || random_displacement_sigma_m > 0.0;
    for (int k = 0; k < 3; ++k) a = a || sway_amplitude_deg[k] > 0.0 || vibration_amplitude_m[k] > 0.0;
    return a;
  }
};
struct Scenario {
  std::string schema = "rins-scenario/1";
  std::uint64_t seed = 1;
  Site site;
  Timeline timeline;
  Path path;
  ImuParams truth;  // SI, forward sense (common/imu_params.h)
  ImuParams prior;  // SI, the compensation the firmware starts from (not used by the emulator)
  ImuLayout imu;
  Noise noise;
  Board board;
  FilterOptions filter;
  BaseMotion base_motion;
  AlignmentOptions alignment;
  std::string source;  // file it was loaded from ("<default>" for default_scenario())

  double path_start_s() const { return timeline.coarse_alignment_s + timeline.fine_alignment_s; }
  double path_duration_s() const {
    return path.initial_static_s + path.stage_period_s * static_cast<double>(path.stages.size());
  }
  // coarse + fine + path; the default is 120 + 180 + 1800 = 2100 s.
  double total_duration_s() const { return path_start_s() + path_duration_s(); }
  double sample_period_s() const { return 1.0 / board.frame_rate_hz; }
};

// The paper's Table 1 (18 stages, 540 s stage corrected: I+180 from U/W/S gives D/E/S).
std::vector<Stage> table1_stages();
// Defaults everywhere, Table 1 path, zero truth and prior.
Scenario default_scenario();
// Throws ScenarioError("FILE:LINE:COL: message"); a missing file is "FILE: cannot open".
Scenario load_scenario(const std::string& path);
// Same from text; `source_name` is used in messages.
Scenario parse_scenario(const std::string& toml_text, const std::string& source_name);
// Checks ranges and consistency of a programmatically built scenario (load_* call it too).
void validate_scenario(const Scenario& s);

// Canonical text of the resolved content (every value, %.17g, fixed order; the seed and source are
// NOT included) and its CRC-32, stored in recording headers.
std::string canonical_text(const Scenario& s);
std::uint32_t scenario_digest(const Scenario& s);

}  // namespace rins::emu
