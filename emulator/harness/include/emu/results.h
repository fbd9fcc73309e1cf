// The results of one emulated self-calibration as rins-emu writes them (docs/interfaces.md section 4):
// calibration.json, truth.json and convergence.csv, built from the firmware's own filter
// (app::SelfCalibration) after a completed rotation path.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/firmware.h"
#include "app/link_service.h"
#include "app/self_calibration.h"
#include "calib/filter.h"
#include "calib/residual_check.h"
#include "common/imu_params.h"
#include "common/types.h"
#include "emu/scenario.h"
#include "emu/truth.h"

namespace rins::emu {

// Euler angles and their sigmas: the firmware's own projection (the board link reports the same).
using AttitudeResult = app::AttitudeSigma;

// Names of the size-effect parameters (calib::SizeParam order): "size.NAME" in calibration.json
// "derived" and montecarlo.json.
constexpr const char* kSizeParamNames[6] = {"xy", "xz", "yx", "yz", "zx", "zy"};

// Truth of the biases: the scenario constant plus the mean of the emulated bias instability over
// the last kBiasTruthWindow_s of the timeline (the bias the sensors had when the calibration ended).
constexpr double kBiasTruthWindow_s = 100.0;

// The filter's white-noise level of one sensor triad (calibration.json "filter.noise"): from the
// static part of an increment log (short-tau Allan fit) or from the scenario.
struct NoiseLevel {
  std::string source = "scenario";  // "data" | "scenario"
  double value = 0.0;               // used by the filter: deg/sqrt(h) (gyro) or ug/sqrt(Hz) (accel)
  double axes[3] = {0.0, 0.0, 0.0}; // data: the fit of each axis, same unit (before the floor)
  double quantisation[3] = {0.0, 0.0, 0.0};  // data: the fitted quantisation, arcsec (gyro) or m/s (accel)
  double floor = 0.0;               // data: the floor applied to value
  double tau_min_s = 0.0, tau_max_s = 0.0, static_s = 0.0;  // data: taus fitted, static stretch used
};

struct RunResult {
  std::string model;
  ImuParams estimate;
  double sigma_si[kNumImuParams] = {};
  bool has_truth = false;
  ImuParams truth;          // biases: constant + instability mean of the last window
  ImuParams truth_nominal;  // the scenario constants
  ImuLayout imu_layout;     // [imu]: accelerometer offsets from the triad centre (m)
  Vec3 bias_instability_gyro_radps = Vec3::Zero(), bias_instability_accel_mps2 = Vec3::Zero();
  AttitudeResult alignment;       // end of fine alignment, as the firmware found it
  AttitudeResult alignment_truth;
  double duration_s = 0.0;        // cycle time of the last filter cycle
  double path_s = 0.0;            // rotation-path time with the filter
  // lever.outer + lever.inner (the only combination the data determine), value and sigma (m)
  Vec3 lever_sum_m = Vec3::Zero(), lever_sum_sigma_m = Vec3::Zero();
  // size-effect parameters (calib::SizeParam order), value and sigma (m): estimated by paper-size,
  // zero with the prior sigma otherwise
  calib::SizeVec size_m = calib::SizeVec::Zero(), size_sigma_m = calib::SizeVec::Zero();
  // Parameters and lever sums whose final sigma stays above half the prior sigma (emu/path_check.h).
  std::vector<std::string> poorly_observable;
  // 1 Hz history of every boot's rotation path, one row per second (the columns of convergence.csv):
  // t_s (boot cycle time), (value, sigma) per parameter and per lever sum x/y/z (report units),
  // pass (boot, 1-based), t_path_s (s since that boot's path start).
  std::vector<std::vector<double>> convergence;
  calib::CalibDiagnostics diag;
  // The residual check of the last boot's path (docs/calibration-model.md section 12).
  calib::ResidualSummary residual;
  std::uint32_t invalid_cycles = 0, priming_cycles = 0, nav_rejected = 0, encoder_fallbacks = 0;
  int passes = 1;                 // boots of the board (each one self-calibration)
  int passes_requested = 0;       // HarnessOptions::passes (0 = auto)
  bool calibrated_start = false;  // the first boot started from a calibrated set
  std::string start_set = "nominal";  // the first boot's set: "nominal" | "stored" (parameter store) | "prior"
  bool reference_attitude = false;
  int reference_attitude_from_pass = 0;  // first boot (1-based) with F/H at the reference attitude
  double relinearised_at_path_s = -1.0;  // the last boot's relinearisation (s into its path); < 0: none
  bool relinearisation_skipped = false;  // the last boot's was due, the residual check rejected the data
  std::string input;              // "frames" | "recording" | "imu-csv"
  std::uint64_t seed = 0;
  FilterOptions filter;           // the [filter] options the run used (echoed)
  NoiseLevel gyro_noise, accel_noise;  // the filter's ARW and VRW
  std::string scenario;           // the scenario file
  double coarse_alignment_s = 0.0, fine_alignment_s = 0.0;  // [timeline] of the scenario
};

// The estimates, sigmas, lever sums and diagnostics of a finished self-calibration.
RunResult selfcal_result(const app::SelfCalibration& sc, const app::CycleProcessor& proc);
// Truth of the run from the scenario and the emulator's truth model (t_align_s: end of fine alignment).
void fill_truth(const Scenario& s, const TruthModel& truth, double t_align_s, const Vec3& flicker_g_mean_radps,
                const Vec3& flicker_a_mean_mps2, RunResult* r);

nlohmann::json calibration_json(const RunResult& r);
// calibration.json "residual_check" (docs/interfaces.md); the one-line warning when the residuals
// reject an assumption ("" when they do not).
nlohmann::json residual_check_json(const calib::ResidualSummary& s);
std::string residual_warning(const calib::ResidualSummary& s);
// The result carries kNominalStartWarning: one boot that began from nominal parameters and was not
// relinearised (calibration.json warnings, the stderr line of calibrate and run).
inline bool nominal_start_untrusted(const RunResult& r) {
  return r.passes == 1 && !r.calibrated_start && r.relinearised_at_path_s < 0.0;
}
nlohmann::json truth_json(const RunResult& r);
std::string convergence_csv(const RunResult& r);
// Writes text to path through a temporary file renamed into place (no partial file is left);
// throws std::runtime_error naming the file.
void write_text(const std::string& path, const std::string& text);

}  // namespace rins::emu
