// The online self-calibration inside the navigation firmware: app::CalibrationPlugin around the
// 43-state filter (calib::CalibrationFilter), so the image flashed to the board calibrates itself on
// the rotation path (docs/firmware.md "Self-calibration", docs/calibration-model.md section 8).
//
// Per navigation cycle (ISR context, bounded): the gimbal motion from the encoders (GimbalTracker:
// body rotation relative to the turntable base, its rate and angular acceleration), the regressors
// of F and H from it plus the earth rate (noise-free up to the encoder quantisation: F/H built from
// noisy gyro rates are not consistent, docs/calibration-model.md section 8), the noise-free
// specific forces of the stationary base (calib::stationary_base_forces), F integration, the epoch
// latch and the closed-loop feedback (nav correction, new compensation set). Background (main loop,
// one bounded slice per pass): covariance propagation and the measurement update, time-sliced.
//
// Linearisation: a pass that starts from a calibrated set (the compensation is not the nominal
// all-zero set: stored parameters of an earlier calibration) evaluates F and H at the reference
// attitude (calib::ReferenceAttitude: encoders carried by the low-passed base attitude); a pass from
// nominal parameters uses the strapdown attitude, whose real mrad errors F/H must follow at once
// (docs/calibration-model.md section 5) and, with relinearise_after_s > 0, relinearises once that
// long into the path (the filter restarts from its prior around the estimates so far; section 8).
// The Kw term of the compensation uses the compensated gyro rate (app::Compensation), so F keeps
// the Kw x gyro-error coupling (kw_rate_independent = false).
//
// Firmware code: C++14, no heap, no exceptions; the object is ~47 kB (the filter): static or member.
#pragma once

#include <cstdint>

#include "app/calibration_plugin.h"
#include "calib/filter.h"
#include "calib/reference_attitude.h"
#include "calib/residual_check.h"
#include "common/imu_params.h"
#include "common/types.h"

namespace rins {
namespace app {

// Gimbal kinematics from the encoder angles of consecutive cycles (docs/conventions.md:
// C_b_t = R_x(outer) R_z(inner), body -> turntable base). Per cycle: the body rotation relative to
// the base over the cycle (body frame), the mean relative rate (the cycle midpoint's), its change
// from the previous cycle, and the gimbal attitude at the cycle midpoint and end. The encoder
// quantisation telescopes: the rotations of consecutive cycles sum to the encoder difference.
// A stale or implausible encoder reading (a jump beyond max_rate_radps over the cycle, non-finite)
// is bridged with the gyro-derived relative rotation of that cycle (counted); the next good reading
// re-anchors the attitude to the encoders.
class GimbalTracker {
 public:
  static constexpr double kMaxRate_radps = 2.0;  // ~115 deg/s: far above any path rate

  void reset() { have_ = false; have_w_ = false; }
  // No encoders at all (an increment log): the relative rotation comes from the gyros from the first
  // cycle on, anchored at the identity; not counted as fallbacks.
  void set_gyro_only(bool g) { gyro_only_ = g; }
  // One cycle of length T_s ending at the encoder reading (outer_rad, inner_rad). fallback_dtheta_rad:
  // the body rotation relative to the base from the gyros over the cycle (compensated increments minus
  // the earth rate), used when encoder_ok is false or the reading is implausible.
  void update(double outer_rad, double inner_rad, bool encoder_ok, const Vec3& fallback_dtheta_rad,
              double T_s);
  const Vec3& rotation_rad() const { return dth_; }      // over the last cycle (body, rel. base)
  const Vec3& rate_radps() const { return w_; }           // mean over the last cycle
  const Vec3& accel_radps2() const { return wdot_; }      // (rate - previous rate) / T
  const Mat3& C_b_t_mid() const { return G_mid_; }
  const Mat3& C_b_t_end() const { return G_end_; }
  std::uint32_t fallbacks() const { return fallbacks_; }
  bool valid() const { return have_; }

 private:
  Mat3 G_end_ = Mat3::Identity(), G_mid_ = Mat3::Identity();
  Vec3 dth_ = Vec3::Zero(), w_ = Vec3::Zero(), wdot_ = Vec3::Zero();
  bool have_ = false, have_w_ = false, gyro_only_ = false;
  std::uint32_t fallbacks_ = 0;
};

// The kinematics of one cycle the filter's inputs are built from (SelfCalibration::on_cycle; rins-emu
// path-check builds them from the nominal trajectory): the gimbal rate relative to the base (mean over
// the cycle, rad/s) and its change (rad/s^2), body frame; the attitudes (body -> ENU) at the cycle
// midpoint for the earth rate in body (the strapdown's) and for F (C_mid), at the cycle end for z
// (C_end) and for H (C_lin_end when have_lin); the navigation velocity and position at the cycle end.
struct CycleKinematics {
  Vec3 w_tb_radps = Vec3::Zero(), wdot_tb_radps2 = Vec3::Zero();
  Mat3 C_rate_mid = Mat3::Identity(), C_mid = Mat3::Identity(), C_end = Mat3::Identity();
  bool have_lin = false;
  Mat3 C_lin_end = Mat3::Identity();
  Vec3 v_n_mps = Vec3::Zero();
  double lat_rad = 0.0, lon_rad = 0.0, h_m = 0.0;
  double T_s = 0.0;
};
// The filter's error-model point (F) and measurement point (H, z) of a cycle, with the regressors
// w = w_tb + C_n_b w_ie (encoders + earth rate) and the noise-free stationary-base forces at the
// filter's current compensation m.
void filter_points(const CycleKinematics& k, const calib::CompensationMatrices& m, calib::ErrorModelPoint* pt,
                   calib::MeasurementPoint* mp);

struct SelfCalConfig {
  calib::CalibConfig filter;  // calib::default_calib_config() from the sensor specs
  double lat_rad = 0.0, lon_rad = 0.0, h_m = 0.0;  // the rotation centre (the static base site)
  // The reference attitude whatever the start (the target timing replay: the heavier path of the
  // cycle is the one measured). Off: by the calibrated-start rule above.
  bool force_reference_attitude = false;
  // A boot from nominal parameters relinearises the filter once, this long after the path start (s;
  // <= 0: never; a boot from a calibrated set: never; not when the residual check rejects the data
  // so far): calib::CalibrationFilter::request_relinearisation. The estimates of the path so far
  // become the linearisation point of the rest (docs/calibration-model.md section 8).
  double relinearise_after_s = 0.0;
  // The gimbal angles come with the cycles (encoders). False (an increment log): the gimbal motion
  // from the gyros, and F/H at the strapdown attitude (the reference attitude needs the encoders).
  bool encoders = true;
};

struct SelfCalCounters {
  std::uint32_t runs = 0;               // begin() calls
  std::uint32_t cycles = 0;             // cycles given to the filter
  std::uint32_t skipped_cycles = 0;     // cycles without usable data (missing nav data, T <= 0)
  std::uint32_t feedbacks = 0;          // epochs whose feedback was handed to the firmware
  std::uint32_t param_sets = 0;         // new compensation sets handed to the firmware
  std::uint32_t slices = 0;             // background slices run
  std::uint32_t refused_results = 0;    // end(): result not stored (non-finite, covariance reset)
  // end(): the residual check found the base moving (ResidualVerdict::kBaseMotion): the result is
  // reported (finished()) but not applied or stored (the stored set kept)
  std::uint32_t rejected_results = 0;
};

class SelfCalibration final : public CalibrationPlugin {
 public:
  // Must be called before the firmware reaches the rotation path; without it begin() stays inactive.
  void configure(const SelfCalConfig& cfg);

  // Inactive (returns false) unless configure() ran.
  bool begin(const nav::NavState& state, double t_s, const ImuParams& current) override;
  void on_cycle(const CalCycle& cycle) override;
  bool take_nav_correction(NavCorrection* out) override;
  bool take_params(ImuParams* out) override;
  bool take_size_effect(VecN<6>* out) override;
  bool background_slice(std::uint32_t budget_us) override;
  bool end(bool path_completed, ImuParams* final_params) override;
  bool estimates(CalEstimates* out) const override;

  bool active() const { return active_; }
  bool finished() const { return finished_; }      // end() ran after a completed path
  bool calibrated_start() const { return calibrated_start_; }
  bool reference_attitude() const { return use_reference_; }
  // Path time (s since begin()) of this boot's relinearisation; < 0: none requested.
  double relinearised_at_path_s() const { return relin_at_s_; }
  // The relinearisation was due but the residual check rejected the data so far: not done.
  bool relinearisation_skipped() const { return relin_skipped_; }
  double start_time_s() const { return t_begin_s_; }
  double last_time_s() const { return t_last_s_; }
  const calib::CalibrationFilter& filter() const { return filter_; }
  const GimbalTracker& gimbal() const { return gimbal_; }
  const SelfCalCounters& counters() const { return c_; }
  // The residual check of the path so far (docs/calibration-model.md section 12).
  calib::ResidualSummary residual_check() const { return resid_.summary(); }
  // lever.outer + lever.inner of the total estimates and its sigma from the covariance, m.
  void lever_sum(Vec3* value_m, Vec3* sigma_m) const;

 private:
  SelfCalConfig cfg_;
  calib::BaseSite site_;
  calib::CalibrationFilter filter_;
  calib::ReferenceAttitude reference_;
  calib::ResidualCheck resid_;
  GimbalTracker gimbal_;
  bool configured_ = false, active_ = false, finished_ = false;
  bool calibrated_start_ = false, use_reference_ = false;
  double t_begin_s_ = 0.0, t_last_s_ = 0.0;
  double relin_at_s_ = -1.0;
  bool relin_skipped_ = false;  // the residuals rejected the data when the relinearisation was due
  bool nav_pending_ = false, params_pending_ = false, size_pending_ = false;
  calib::SizeVec size_ = calib::SizeVec::Zero();
  NavCorrection corr_;
  ImuParams params_;
  SelfCalCounters c_;
};

}  // namespace app
}  // namespace rins
