// Residual check of the self-calibration's model assumptions over the rotation path
// (docs/calibration-model.md section 12). Two fixed-size accumulators, O(1) per input:
//  1. the filter's normalised innovations nu / sqrt(h P h^T + r) per measurement row, one per epoch:
//     their mean square (the normalised innovation squared, NIS; chi-square with one degree of
//     freedom per epoch when the model holds: mean 1) and their lag-1 autocorrelation (0 for the
//     white innovations of a consistent filter);
//  2. the base rotation the gyros see while the gimbal is at rest (encoders unchanged, settled):
//     compensated gyro increment minus the earth rate minus the encoder rotation, in the navigation
//     frame, averaged over windows of kRateWindow_s. The filter models a stationary base: on it this
//     rate is the residual gyro bias and white noise; a swaying base shows up as its rotation rate,
//     with sign changes at twice the sway frequency (the period estimate).
// The verdict (rejected, and which assumption) is formed from fixed bounds (summary()).
// Firmware code: C++14, no heap, no exceptions; a few dozen operations per cycle.
#pragma once

#include <cstdint>

#include "common/types.h"

namespace rins {
namespace calib {

// What the residuals reject.
enum class ResidualVerdict : std::uint8_t {
  kConsistent = 0,         // nothing rejected
  kBaseMotion = 1,         // stationary base: the gyros measure base rotation at rest (sway)
  kInnovations = 2,        // the innovations exceed what the filter's covariance allows (model/noise)
};

struct ResidualCheckConfig {
  // Bound of the at-rest base rotation rate, RMS over the windows, per navigation axis (rad/s):
  // set from the gyro-bias prior and the ARW (SelfCalibration: 10 x their combined 1-sigma over a
  // window), far above what a still base gives.
  double rate_bound_radps = 5e-6;
  // Bound of the mean NIS of a measurement row over the path: the upper quantile of chi-square / k
  // at z_nis standard deviations (Wilson-Hilferty), with k the effective number of independent
  // innovations N (1 - rho) / (1 + rho) from the row's lag-1 autocorrelation rho (the innovations of
  // the 10 Hz position rows are far from white: rho ~ 0.99).
  double nis_z = 3.09;  // 99.9 %, one-sided
  // Settling time after the gimbal comes to rest before the rate is used (FOG delay line, encoder
  // latency), s.
  double settle_s = 1.0;
};

struct ResidualSummary {
  // Innovations, per row of the measurement (v E N U, then N E U position; rows not used: n = 0).
  std::uint32_t nis_n[6] = {0, 0, 0, 0, 0, 0};
  double nis_mean[6] = {0, 0, 0, 0, 0, 0};   // mean nu^2, 1 when consistent
  double nis_dof[6] = {0, 0, 0, 0, 0, 0};    // effective independent innovations
  double nis_bound_row[6] = {0, 0, 0, 0, 0, 0};
  double lag1_corr[6] = {0, 0, 0, 0, 0, 0};  // sum nu_k nu_k-1 / sum nu^2
  double nis_max = 0.0;                       // the largest row mean
  double nis_max_bound = 0.0;                 // the bound of that row
  int nis_max_row = 0;
  // Base rotation at rest, navigation frame E N U.
  std::uint32_t rate_windows = 0;             // windows used (kRateWindow_s each)
  double rate_rms_radps[3] = {0, 0, 0};
  double rate_period_s[3] = {0, 0, 0};        // 2 x time / sign changes; 0 without a sign change
  double rate_rms_max_radps = 0.0;
  bool rate_available = false;                // at-rest windows seen (not in an increment log)
  // Verdict.
  bool nis_rejected = false, rate_rejected = false, rejected = false;
  ResidualVerdict verdict = ResidualVerdict::kConsistent;
  int dominant_axis = 0;                      // axis (0 E, 1 N, 2 U) of the largest rate RMS
  double rate_bound_radps = 0.0;
};

class ResidualCheck {
 public:
  static constexpr double kRateWindow_s = 0.1;
  void configure(const ResidualCheckConfig& cfg) { cfg_ = cfg; }
  const ResidualCheckConfig& config() const { return cfg_; }
  void reset();
  // One epoch's normalised innovations (nu_norm[6], row order as above); used[i]: row i was updated
  // (or gated) at this epoch.
  void add_innovations(const double* nu_norm, const bool* used);
  // One navigation cycle: at_rest = the gimbal did not move (encoders, no fallback); base_rot_n_rad =
  // the rotation the gyros measured beyond the earth rate and the encoders over the cycle (n frame).
  void add_cycle(bool at_rest, const Vec3& base_rot_n_rad, double T_s);
  ResidualSummary summary() const;

 private:
  ResidualCheckConfig cfg_{};
  std::uint32_t n_[6] = {0, 0, 0, 0, 0, 0};
  double sq_[6] = {0, 0, 0, 0, 0, 0}, lag_[6] = {0, 0, 0, 0, 0, 0}, prev_[6] = {0, 0, 0, 0, 0, 0};
  double rest_s_ = 0.0;          // time at rest so far in this rest interval
  Vec3 win_rot_ = Vec3::Zero();  // rotation accumulated in the current window
  double win_s_ = 0.0;
  Vec3 prev_rate_ = Vec3::Zero();
  bool have_prev_rate_ = false;  // the previous window is in the same rest interval
  std::uint32_t windows_ = 0, pairs_ = 0;
  double rate_sq_[3] = {0, 0, 0};
  std::uint32_t crossings_[3] = {0, 0, 0};
};

}  // namespace calib
}  // namespace rins
