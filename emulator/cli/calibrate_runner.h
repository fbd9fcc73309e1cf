// The emulated online self-calibration, in-process (used by `rins-emu calibrate`, `rins-emu
// montecarlo`, tests/calib and tests/bench/bench_calib.cpp). Header-only so every user links only
// libraries (rins_emulator, rins_io, rins_nav, rins_calib).
//
// Chain (the firmware path): FrameGenerator (4 kHz encoded FPGA frames) -> decode_frame -> io::FrontEnd
// (pulse counting, FOG delay line) -> calib::SensorCompensation (current estimates, per sample) ->
// nav (coarse 120 s, fine 180 s, Strapdown with coning/sculling) -> calib::CalibrationFilter (43
// states, time-sliced, closed loop: nav corrections to the strapdown, estimates to the compensation).
// With an IMU CSV (interfaces.md section 5) the increments replace the first three stages.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "calib/compensation.h"
#include "calib/filter.h"
#include "calib/reference_attitude.h"
#include "common/fpga_frame.h"
#include "common/imu_params.h"
#include "common/units.h"
#include "emu/frame_generator.h"
#include "emu/scenario.h"
#include "emu/truth.h"
#include "io/front_end.h"
#include "nav/alignment.h"
#include "nav/attitude.h"
#include "nav/earth.h"
#include "nav/strapdown.h"

namespace rins::emu::calrun {

// Bad input (file, line, field named in the message): the CLI maps it to exit status 2.
struct CalibInputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// The procedure failed (alignment impossible, filter diverged beyond recovery): exit status 1.
struct CalibFailure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct RunOptions {
  calib::CalibModel model = calib::CalibModel::kPaper;
  std::uint64_t seed = 1;
  std::string imu_csv;           // non-empty: process this increment log instead of frames
  bool convergence = true;       // keep the 1 Hz history
  bool time_sliced = true;
  int cycles_per_step = 20;
  double duration_s = 0.0;       // > 0: stop earlier (tests; the result is then marked partial)
  // Passes over the data: pass k+1 starts from the estimates of pass k (the linearisation point and
  // the compensation; the prior sigmas stay the uncalibrated ones, so no information is reused).
  // From a zero prior the Table 2 errors (600 ppm, 10 arcmin, 800 ug, Kw 3) make second-order terms
  // the linear model misses: pass 1 ends up to ~5 sigma off (30 runs: RMS(e/s) up to 5.2), pass 2 is
  // consistent; a single pass from a calibrated [prior] is consistent too (calibration-results.md
  // section 2f). Default 1: the online firmware (rins-emu hil) makes one pass; the CLI's --passes 2
  // is the recommended procedure from an uncalibrated prior.
  int passes = 1;
  int pass_index = 0;  // set by run_calibration: 0 for the first pass (the reference attitude from 1)
  // The filter's white-noise model when > 0 (tests: noise-free sensors with a paper-grade filter);
  // otherwise the scenario's [noise] (the same ARW/VRW the emulated sensors have).
  double filter_gyro_arw_rad_per_sqrt_s = 0.0;
  double filter_accel_vrw_mps_per_sqrt_s = 0.0;
};

struct AttitudeResult {
  double roll_rad = 0, pitch_rad = 0, heading_rad = 0;
  double roll_sigma_rad = 0, pitch_sigma_rad = 0, heading_sigma_rad = 0;
};

struct RunResult {
  std::string model;
  ImuParams estimate;
  double sigma_si[kNumImuParams] = {};
  bool has_truth = false;
  // Truth of the run. The biases are those the sensors had at the end of the calibration: the
  // scenario's constant plus the mean of the bias-instability process over the last
  // kBiasTruthWindow_s (what the calibrated value is used for next; the constant alone differs from
  // it by ~1.5 B, e.g. +-1 ug for the paper-grade accelerometers). truth_nominal: the constants.
  ImuParams truth;
  ImuParams truth_nominal;
  Vec3 bias_instability_gyro_radps = Vec3::Zero(), bias_instability_accel_mps2 = Vec3::Zero();
  AttitudeResult alignment;       // end of fine alignment, as the firmware found it
  AttitudeResult alignment_truth;
  double duration_s = 0.0;        // data processed
  double path_s = 0.0;            // rotation-path time with the filter
  // lever.outer + lever.inner (the only combination the data determine), value and sigma (m)
  Vec3 lever_sum_m = Vec3::Zero(), lever_sum_sigma_m = Vec3::Zero();
  std::vector<std::vector<double>> convergence;  // t_s, then (value, sigma) per parameter, report units
  calib::CalibDiagnostics diag;
  std::uint32_t invalid_cycles = 0, priming_cycles = 0, nav_rejected = 0;
  int passes = 1;
  // How the (last) pass was run: from a calibrated set (false: nominal parameters), and with F/H at
  // the reference attitude. run_calibration: calibrated_start of the first pass, the first pass
  // (1-based) with the reference attitude (0: none).
  bool calibrated_start = false;
  bool reference_attitude = false;
  int reference_attitude_from_pass = 0;
};

// The lever-arm sums of r->estimate (lever.outer + lever.inner, the combination the data determine)
// and their sigmas from the filter's covariance.
inline void lever_sums(const calib::CalibrationFilter& f, RunResult* r) {
  const calib::CovMat& P = f.covariance();
  for (int i = 0; i < 3; ++i) {
    r->lever_sum_m[i] = r->estimate.lever_outer_m[i] + r->estimate.lever_inner_m[i];
    const int a = calib::kLox + i, b = calib::kRix + i;
    r->lever_sum_sigma_m[i] = std::sqrt(std::max(0.0, P(a, a) + P(b, b) + 2 * P(a, b)));
  }
}

// ---------------------------------------------------------------------------------------------
namespace detail {

inline AttitudeResult attitude_of(const Quat& q, const Mat3& P_phi) {
  AttitudeResult a;
  const nav::Euler e = nav::euler_from_quat(q);
  a.roll_rad = e.roll_rad;
  a.pitch_rad = e.pitch_rad;
  a.heading_rad = e.heading_rad;
  // phi (n frame) -> Euler: for a near-level body, pitch ~ rotation about the body x axis, roll about
  // body y, heading = -phi_U. Project the covariance on the horizontal body axes.
  const Mat3 C = nav::dcm_from_quat(q);
  Vec3 xh = C.col(0);
  xh.z() = 0;
  Vec3 yh = C.col(1);
  yh.z() = 0;
  if (xh.norm() > 1e-6) xh.normalize();
  if (yh.norm() > 1e-6) yh.normalize();
  a.pitch_sigma_rad = std::sqrt(std::max(0.0, double(xh.transpose() * P_phi * xh)));
  a.roll_sigma_rad = std::sqrt(std::max(0.0, double(yh.transpose() * P_phi * yh)));
  a.heading_sigma_rad = std::sqrt(std::max(0.0, P_phi(2, 2)));
  return a;
}

// The per-cycle processing, common to frames and CSV input.
class Pipeline {
 public:
  Pipeline(const Scenario& s, const RunOptions& o) : scn_(s), opt_(o) {
    site_.lat_rad = s.site.lat_deg * units::kDeg_rad;
    site_.lon_rad = s.site.lon_deg * units::kDeg_rad;
    site_.h_m = s.site.height_m;
    comp_.set_params(s.prior);
    t_coarse_end_ = s.timeline.coarse_alignment_s;
    t_fine_end_ = s.timeline.coarse_alignment_s + s.timeline.fine_alignment_s;
    t_path_end_ = s.total_duration_s();
    const double arw = s.noise.gyro_arw_dpsh * units::kDpsh_radps;
    const double vrw = s.noise.accel_vrw_ugpsHz * units::kUgpsHz_mps2;
    // RINS_CALIB_FLICKER_G / RINS_CALIB_FLICKER_A (diagnostics): "tangent_s,factor" of the gyro /
    // accel bias-instability bound (calib::FlickerBound), instead of the defaults.
    auto bound = [](const char* name, calib::FlickerBound b) {
      const char* e = std::getenv(name);
      double t = 0.0, k = 0.0;
      if (e && std::sscanf(e, "%lf,%lf", &t, &k) == 2 && t > 0.0 && k > 0.0) b = {t, k};
      return b;
    };
    const double arw_f = o.filter_gyro_arw_rad_per_sqrt_s > 0.0 ? o.filter_gyro_arw_rad_per_sqrt_s : arw;
    const double vrw_f = o.filter_accel_vrw_mps_per_sqrt_s > 0.0 ? o.filter_accel_vrw_mps_per_sqrt_s : vrw;
    cfg_ = calib::default_calib_config(arw_f, vrw_f, s.noise.gyro_bias_instability_dph * units::kDph_radps,
                                       s.noise.accel_bias_instability_ug * units::kUg_mps2,
                                       bound("RINS_CALIB_FLICKER_G", calib::kGyroFlickerBound),
                                       bound("RINS_CALIB_FLICKER_A", calib::kAccelFlickerBound));
    // Velocity measurement noise, used only when the velocity rows are switched on
    // (CalibConfig::use_velocity_measurement, off by default): the PIGA pulse quantisation (the
    // velocity the strapdown integrates from pulses lags the true one by the I/F converter's carried
    // remainder, uniform over one pulse: lsb / sqrt(12) per axis), floored at 1e-6 m/s. The remainder
    // is a slowly varying sawtooth, not white: no R_v made the velocity rows consistent (measured,
    // docs/calibration-results.md section 2c).
    cfg_.vel_meas_sigma_mps = std::max(1e-6, s.board.piga_lsb_mps / std::sqrt(12.0));
    if (const char* e = std::getenv("RINS_CALIB_VRWF")) cfg_.accel_vrw_mps_per_sqrt_s *= std::atof(e);
    cfg_.model = o.model;
    cfg_.time_sliced = o.time_sliced;
    cfg_.cycles_per_step = o.cycles_per_step;
    // The reference attitude of F/H (calib::ReferenceAttitude) in every pass that starts from a
    // calibrated set: the second and later passes, and a first pass from a non-zero [prior] (what the
    // board has stored from an earlier calibration). A pass from nominal parameters keeps the
    // strapdown attitude: its real mrad attitude errors must reach F/H at once (calibration-model.md
    // section 5, calibration-results.md section 2f).
    calibrated_start_ = o.pass_index > 0 || !imu_params_nominal(s.prior);
    use_reference_attitude_ = calibrated_start_ || std::getenv("RINS_CALIB_REFC1") != nullptr;
    if (std::getenv("RINS_CALIB_VEL")) cfg_.use_velocity_measurement = true;  // velocity rows on
    if (const char* e = std::getenv("RINS_CALIB_RV")) {
      cfg_.vel_meas_sigma_mps = std::atof(e);
      cfg_.use_velocity_measurement = true;
    }
    if (const char* e = std::getenv("RINS_CALIB_FBR")) cfg_.feedback_sigma_ratio = std::atof(e);
    // RINS_CALIB_REFC (diagnostics): the reference attitude's time constant, s (0: strapdown).
    if (const char* e = std::getenv("RINS_CALIB_REFC")) cfg_.reference_attitude_tau_s = std::atof(e);
    // RINS_CALIB_FBR2 (diagnostics): the feedback ratio of passes 2.. (0: the compensation stays at the
    // previous pass's estimates, residuals kept in the state).
    if (const char* e = std::getenv("RINS_CALIB_FBR2"))
      if (o.pass_index > 0) cfg_.feedback_sigma_ratio = std::atof(e);
    if (std::getenv("RINS_CALIB_NOLEVERPROJ")) cfg_.lever_split_unobservable = false;
    if (const char* e = std::getenv("RINS_CALIB_RP")) cfg_.pos_meas_sigma_m = std::atof(e);
    if (const char* e = std::getenv("RINS_CALIB_QS")) {
      cfg_.gyro_arw_rad_per_sqrt_s *= std::atof(e);
      cfg_.accel_vrw_mps_per_sqrt_s *= std::atof(e);
    }
    if (std::getenv("RINS_CALIB_NOSLICE")) cfg_.time_sliced = false;
    if (std::getenv("RINS_CALIB_NOMID")) cfg_.midpoint_linearisation = false;
    if (std::getenv("RINS_CALIB_MID")) cfg_.midpoint_linearisation = true;
    if (std::getenv("RINS_CALIB_NOLEVERFB")) cfg_.feed_back_lever_arms = false;
    if (const char* e = std::getenv("RINS_CALIB_SO")) cfg_.second_order_corr_s = std::atof(e);
    if (const char* e = std::getenv("RINS_CALIB_N")) cfg_.cycles_per_step = std::atoi(e);
    if (const char* e = std::getenv("RINS_CALIB_RI")) cfg_.prior_sigma.lever_inner_m.setConstant(std::atof(e));
    if (const char* e = std::getenv("RINS_CALIB_RO")) cfg_.prior_sigma.lever_outer_m.setConstant(std::atof(e));
    if (const char* e = std::getenv("RINS_CALIB_KWP")) cfg_.prior_sigma.Kw_mps2_per_radps.setConstant(std::atof(e));
    if (const char* e = std::getenv("RINS_CALIB_ARW")) cfg_.gyro_arw_rad_per_sqrt_s = std::atof(e);
    if (const char* e = std::getenv("RINS_CALIB_VRW")) cfg_.accel_vrw_mps_per_sqrt_s = std::atof(e);
    if (const char* e = std::getenv("RINS_CALIB_BS")) {
      cfg_.gyro_bias_rw_radps_per_sqrt_s *= std::atof(e);
      cfg_.accel_bias_rw_mps2_per_sqrt_s *= std::atof(e);
    }
    nav::StrapdownConfig sc;
    sc.height_mode = nav::HeightMode::kFree;
    if (std::getenv("RINS_CALIB_NOSCULL")) sc.comp.sculling = false;
    nav_.set_config(sc);
    nav::FineConfig fc;
    fc.gyro_arw_rad_per_sqrt_s = arw;
    fc.accel_vrw_mps_per_sqrt_s = vrw;
    fine_.set_config(fc);
    coarse_.reset();
    // Uncalibrated sensors: up to ~1000 ppm scale + ~2000 ug bias on |f| (3e-3 relative).
    nav::CoarseConfig cc;
    cc.gravity_tol_rel = 1e-2;
    coarse_.set_config(cc);
    // Regressors of F and H (w_ib_b, wdot_ib_b) from the commanded gimbal profile (the firmware
    // commands the turntable, so it knows the trapezoidal rate profile) plus the earth rate in body:
    // noise-free and independent of the estimates, like the specific force of stationary_base_forces.
    // A linear KF whose F/H are built from noisy measured rates is not consistent (half-cycle gyro
    // wdot: 5.4e-4 rad/s^2 rms of FOG quantisation, non-telescoping). IMU CSV input: gyro-derived.
    if (o.imu_csv.empty() && std::getenv("RINS_CALIB_GYRO_REGRESSORS") == nullptr)
      cmd_ = std::make_unique<TruthModel>(s, MotionSource::kScenarioPath);
  }

  void set_cycles_per_step(int n) { cfg_.cycles_per_step = n; }

  // One navigation cycle of n raw (aligned, uncompensated) samples of length dt, ending at t_end
  // (scenario time axis). Returns false when the procedure is complete.
  // dth_gimbal (optional): body rotation relative to the base over each sample from the gimbal
  // encoders; on the path it replaces the gyro in the Kw term (plus the earth rate).
  bool cycle(const Vec3* dth_raw, const Vec3* dv_raw, int n, double dt, double t_end, bool valid,
             const Vec3* dth_gimbal = nullptr) {
    if (done_) return false;
    Vec3 dth[64], dv[64], dkw[64];
    calib::CycleSums sums;
    const bool use_kw = dth_gimbal != nullptr && path_started_ && kw_from_encoders_;
    Vec3 kw_sum = Vec3::Zero();
    if (use_kw) {
      const Vec3 we_b = nav::dcm_from_quat(nav_.state().q_b_n).transpose() *
                        Vec3(0.0, nav::wgs84::kOmegaIe_radps * std::cos(site_.lat_rad),
                             nav::wgs84::kOmegaIe_radps * std::sin(site_.lat_rad));
      if (cmd_ && !kw_encoder_) {
        // Commanded gimbal rate (linear over the 5 ms cycle): the encoder words are 250-500 us old,
        // and with Kw up to 3.3 (m/s^2)/(rad/s) their lag at 20 deg/s^2 is ~40 ug during each ramp.
        // Evaluated at the accelerometers' time t - dt_a (the PIGA respond to the rate then: at
        // 20 deg/s^2, Kw 3.3 (m/s^2)/(rad/s) and 0.3 ms the difference is 35 ug during each ramp).
        const double lag_s = comp_.params().accel_lag_s;
        const Vec3 wa = cmd_->state(t_end - n * dt - lag_s).omega_tb_b_radps;
        const Vec3 wb = cmd_->state(t_end - lag_s).omega_tb_b_radps;
        for (int k = 0; k < n && k < 64; ++k) {
          const double u = (k + 0.5) / n;
          dkw[k] = ((1.0 - u) * wa + u * wb + we_b) * dt;
          kw_sum += dkw[k];
        }
      } else {
        for (int k = 0; k < n && k < 64; ++k) {
          dkw[k] = dth_gimbal[k] + we_b * dt;
          kw_sum += dkw[k];
        }
      }
    }
    comp_.compensate_cycle(dth_raw, dv_raw, n, dt, dth, dv, &sums, use_kw ? dkw : nullptr);
    kw_rate_ = use_kw ? Vec3(kw_sum / (n * dt)) : Vec3::Zero();
    use_kw_ = use_kw;
    const double T = sums.T_s;
    t_last_ = t_end;
    if (t_end <= t_coarse_end_ + 1e-9) {
      coarse_.add_cycle(sums.dtheta_rad, sums.dv_mps, T);
      return true;
    }
    if (!fine_.started()) {
      Quat q;
      const nav::CoarseStatus st = coarse_.solve(site_.lat_rad, site_.h_m, &q);
      if (st != nav::CoarseStatus::kOk)
        throw CalibFailure("coarse alignment failed (status " + std::to_string(int(st)) +
                           "): the base is not static or the data are not an IMU at rest");
      fine_.start(q, site_.lat_rad, site_.h_m, t_end - T);
    }
    if (t_end <= t_fine_end_ + 1e-9) {
      nav::CompensatedIncrements ci;
      nav::compensate_increments(dth, dv, n, have_prev_ ? &prev_dth_ : nullptr,
                                 have_prev_ ? &prev_dv_ : nullptr, nav::CompensationOptions(), &ci);
      prev_dth_ = dth[n - 1];
      prev_dv_ = dv[n - 1];
      have_prev_ = true;
      fine_.step(ci.dphi_rad, ci.dv_b_mps, T);
      return true;
    }
    if (!path_started_) start_path(t_end - T);
    path_cycle(dth, dv, n, dt, sums, t_end, valid);
    if (opt_.duration_s > 0.0 && t_end >= opt_.duration_s - 1e-9) done_ = true;
    if (t_end >= t_path_end_ - 1e-9) done_ = true;
    return !done_;
  }

  void finish(RunResult* r) {
    if (!path_started_) throw CalibInputError("input too short: ends at t = " + fmt_s(t_last_) +
                                              " s, before the end of fine alignment (" +
                                              fmt_s(t_fine_end_) + " s)");
    r->model = cfg_.model == calib::CalibModel::kPaper ? "paper" : "traditional";
    r->calibrated_start = calibrated_start_;
    r->reference_attitude = cmd_ && use_reference_attitude_ && cfg_.reference_attitude_tau_s > 0.0;
    r->estimate = filter_.estimate_total();
    for (int i = 0; i < kNumImuParams; ++i) r->sigma_si[i] = filter_.param_sigma(i);
    r->alignment = align_;
    r->duration_s = t_last_;
    r->path_s = t_last_ - t_fine_end_;
    r->diag = filter_.diagnostics();
    r->nav_rejected = nav_.rejected_cycles();
    lever_sums(filter_, r);
    r->convergence = std::move(conv_);
  }

  double fine_end_s() const { return t_fine_end_; }
  const calib::CalibrationFilter& filter() const { return filter_; }
  double last_time_s() const { return t_last_; }

 private:
  static std::string fmt_s(double t) {
    char b[32];
    std::snprintf(b, sizeof b, "%.3f", t);
    return b;
  }

  void start_path(double t0) {
    path_started_ = true;
    const Mat3 P_align = fine_.attitude_covariance();
    // Honest alignment sigma: the fine alignment's own covariance plus what the uncalibrated
    // sensor errors (prior sigmas of bias) do to a static alignment: tilt ~ b_a/g, heading ~ b_g,E/(W cos L).
    Mat3 P_att = P_align;
    const double g = nav::normal_gravity_mps2(site_.lat_rad, site_.h_m);
    const double tilt = cfg_.prior_sigma.b_a_mps2.norm() / std::sqrt(3.0) / g;
    const double head = cfg_.prior_sigma.b_g_radps.norm() / std::sqrt(3.0) /
                        (nav::wgs84::kOmegaIe_radps * std::cos(site_.lat_rad));
    P_att(0, 0) += tilt * tilt;
    P_att(1, 1) += tilt * tilt;
    P_att(2, 2) += head * head;
    align_ = attitude_of(fine_.q_b_n(), P_att);
    nav::NavState s;
    s.q_b_n = fine_.q_b_n();
    s.v_n_mps.setZero();
    // IMU centre = rotation centre + C_b_n l_outer (prior lever arm).
    const Vec3 l_n = nav::dcm_from_quat(s.q_b_n) * scn_.prior.lever_outer_m;
    const double RMh = nav::meridian_radius_m(site_.lat_rad) + site_.h_m;
    const double RNh = nav::prime_vertical_radius_m(site_.lat_rad) + site_.h_m;
    s.lat_rad = site_.lat_rad + l_n.y() / RMh;
    s.lon_rad = site_.lon_rad + l_n.x() / (RNh * std::cos(site_.lat_rad));
    s.h_m = site_.h_m + l_n.z();
    nav_.init(s, t0);
    filter_.init(cfg_, comp_.params(), site_);
    next_conv_t_ = std::floor(t0) + 1.0;
  }

  void path_cycle(const Vec3* dth, const Vec3* dv, int n, double dt, const calib::CycleSums& sums,
                  double t_end, bool valid) {
    const nav::UpdateStatus st = nav_.update(dth, dv, n, dt);
    if (st != nav::UpdateStatus::kOk) return;
    if (inject_vrw_ > 0.0) {  // diagnostic: white velocity noise added in the n frame, bypassing the sensors
      std::normal_distribution<double> n01(0.0, 1.0);
      const double sd = inject_vrw_ * std::sqrt(n * dt);
      const Vec3 dvn(sd * n01(inject_rng_), sd * n01(inject_rng_), sd * n01(inject_rng_));
      nav_.correct(Vec3::Zero(), -dvn, 0.0, 0.0, 0.0);
    }
    const nav::CycleData& cd = nav_.last_cycle();
    const nav::NavState& s = nav_.state();
    const double T = sums.T_s;
    const Vec3 w = sums.dtheta_rad / T;
    Vec3 wdot = Vec3::Zero();
    const int n1 = (n + 1) / 2, n2 = n - n1;
    if (n1 > 0 && n2 > 0) {
      wdot = (sums.dtheta_second_half_rad / (n2 * dt) - sums.dtheta_first_half_rad / (n1 * dt)) /
             (0.5 * n * dt);
    } else if (have_w_prev_) {
      wdot = (w - w_prev_) / T;
    }
    w_prev_ = w;
    have_w_prev_ = true;
    Vec3 w_reg = w, wdot_reg = wdot, w_end_reg = w + 0.5 * T * wdot;
    const Mat3 C_b_n_end = nav::dcm_from_quat(s.q_b_n);  // strapdown attitude at the cycle end
    TruthState cmd_mid, cmd_end;  // the commanded profile at the cycle midpoint and end
    if (cmd_) {
      cmd_mid = cmd_->state(t_end - 0.5 * T);
      cmd_end = cmd_->state(t_end);
      const Vec3 wie_n(0.0, nav::wgs84::kOmegaIe_radps * std::cos(site_.lat_rad),
                       nav::wgs84::kOmegaIe_radps * std::sin(site_.lat_rad));
      const Vec3 wie_b = cd.C_b_n_mid.transpose() * wie_n;
      const double tm = t_end - 0.5 * T, h = 0.25 * T;
      const Vec3 wtb = cmd_mid.omega_tb_b_radps;
      const Vec3 wtb_dot = (cmd_->state(tm + h).omega_tb_b_radps - cmd_->state(tm - h).omega_tb_b_radps) / (2.0 * h);
      w_reg = wtb + wie_b;
      wdot_reg = wtb_dot - wtb.cross(wie_b);  // d/dt (C_n_b w_ie) = -(w_nb x C_n_b w_ie)
      w_end_reg = cmd_end.omega_tb_b_radps + C_b_n_end.transpose() * wie_n;
    }
    calib::ErrorModelPoint pt;
    const bool true_c = cmd_ && true_c_;
    // F and H at the reference attitude (calib::ReferenceAttitude): the gimbal attitude of the
    // commanded profile (body -> turntable base, what the encoders give) carried by the low-passed
    // base attitude of the strapdown, in a pass from a calibrated set (use_reference_attitude_). Without a
    // commanded profile (IMU CSV input): the strapdown's.
    bool ref_c = false;
    Mat3 C_ref_mid, C_ref_end;
    if (cmd_ && use_reference_attitude_ && cfg_.reference_attitude_tau_s > 0.0) {
      const Mat3 C_n_t = cmd_->C_t_n().transpose();
      const Mat3 G_mid = C_n_t * cmd_mid.C_b_n, G_end = C_n_t * cmd_end.C_b_n;
      ref_att_.update(C_b_n_end, G_end, T, cfg_.reference_attitude_tau_s);
      C_ref_mid = ref_att_.at(G_mid);
      C_ref_end = ref_att_.at(G_end);
      ref_c = true;
    }
    pt.C_b_n = true_c ? cmd_mid.C_b_n : (ref_c ? C_ref_mid : cd.C_b_n_mid);
    pt.v_n_mps = s.v_n_mps;
    pt.lat_rad = s.lat_rad;
    pt.h_m = s.h_m;
    pt.w_ib_b_radps = w_reg;
    pt.wdot_ib_b_radps2 = wdot_reg;
    pt.kw_rate_independent = use_kw_;
    pt.w_kw_b_radps = (cmd_ && use_kw_) ? w_reg : kw_rate_;  // commanded = encoder rate without quantisation
    pt.wdot_kw_b_radps2 = (cmd_ && use_kw_) ? wdot_reg : Vec3::Zero();
    if (measured_forces_) {
      pt.f1_b_mps2 = sums.dv_point_mps / T;
      pt.f_b_mps2 = sums.dv_mps / T;
    } else {
      calib::stationary_base_forces(ref_c && refc_forces_ ? C_ref_mid : cd.C_b_n_mid, s.lat_rad, s.h_m,
                                    w_reg, wdot_reg, filter_.matrices(), &pt.f_b_mps2, &pt.f1_b_mps2);
    }
    calib::MeasurementPoint mp;
    mp.C_b_n = true_c ? cmd_end.C_b_n : C_b_n_end;
    if (ref_c) {
      mp.have_C_lin = true;
      mp.C_b_n_lin = C_ref_end;
    }
    mp.v_n_mps = s.v_n_mps;
    mp.lat_rad = s.lat_rad;
    mp.lon_rad = s.lon_rad;
    mp.h_m = s.h_m;
    mp.w_ib_b_radps = w_end_reg;
    mp.w_error_free = static_cast<bool>(cmd_);
    if (cmd_) {
      const double h = 0.25 * T;
      mp.wdot_ib_b_radps2 = (cmd_->state(t_end + h).omega_tb_b_radps - cmd_->state(t_end - h).omega_tb_b_radps) / (2.0 * h);
    }
    (void)valid;  // invalid (bridged) cycles still propagate; their data error is in the nav error
    if (filter_.cycle(pt, mp, T)) {
      if (debug_) {
        const calib::CalibDiagnostics& dg = filter_.diagnostics();
        std::fprintf(stderr, "DBG t=%.3f nu=%+.2f %+.2f %+.2f %+.2f %+.2f %+.2f nis=%.2f w=%.3f %.3f %.3f sv=%.3e %.3e sp=%.3e\n", t_end,
                     dg.last_nu_norm[0], dg.last_nu_norm[1], dg.last_nu_norm[2], dg.last_nu_norm[3],
                     dg.last_nu_norm[4], dg.last_nu_norm[5], dg.last_nis, w.x(), w.y(), w.z(),
                     std::sqrt(filter_.covariance()(calib::kDvE, calib::kDvE)),
                     std::sqrt(filter_.covariance()(calib::kPhiE, calib::kPhiE)),
                     std::sqrt(filter_.covariance()(calib::kDLat, calib::kDLat)));
      }
      const calib::NavFeedback& fb = filter_.feedback();
      if (debug_) std::fprintf(stderr, "FB t=%.3f phi %+.3e %+.3e %+.3e\n", t_end, fb.phi_rad.x(), fb.phi_rad.y(), fb.phi_rad.z());
      nav_.correct(fb.phi_rad, fb.dv_mps, fb.dlat_rad, fb.dlon_rad, fb.dh_m);
      if (fb.params_changed) comp_.set_params(filter_.estimate());
    }
    if (opt_.convergence && t_end >= next_conv_t_ - 1e-9) {
      std::vector<double> row;
      row.reserve(1 + 2 * kNumImuParams);
      row.push_back(next_conv_t_);
      const ImuParams est = filter_.estimate_total();
      for (int i = 0; i < kNumImuParams; ++i) {
        const double k = imu_param_info(i).si_per_unit;
        row.push_back(imu_param_si(est, i) / k);
        row.push_back(filter_.param_sigma(i) / k);
      }
      conv_.push_back(std::move(row));
      next_conv_t_ += 1.0;
    }
  }

  Scenario scn_;
  RunOptions opt_;
  std::unique_ptr<TruthModel> cmd_;  // commanded gimbal profile (regressors), synthetic runs
  calib::BaseSite site_;
  calib::CalibConfig cfg_;
  calib::SensorCompensation comp_;
  nav::CoarseAlignment coarse_;
  nav::FineAlignment fine_;
  nav::Strapdown nav_;
  calib::CalibrationFilter filter_;
  AttitudeResult align_;
  double t_coarse_end_, t_fine_end_, t_path_end_;
  double t_last_ = 0.0;
  bool path_started_ = false, done_ = false, have_prev_ = false, have_w_prev_ = false;
  Vec3 prev_dth_ = Vec3::Zero(), prev_dv_ = Vec3::Zero(), w_prev_ = Vec3::Zero();
  double next_conv_t_ = 0.0;
  std::vector<std::vector<double>> conv_;
  bool debug_ = std::getenv("RINS_CALIB_DEBUG") != nullptr;
  // RINS_CALIB_TRUEC (diagnostics, synthetic runs): F and H at the emulator's true attitude instead
  // of the strapdown's (docs/calibration-results.md section 2b). Read once, not every cycle.
  bool true_c_ = std::getenv("RINS_CALIB_TRUEC") != nullptr;
  calib::ReferenceAttitude ref_att_;
  // RINS_CALIB_REFC_NOF (diagnostics): the F regressors' specific force at the strapdown attitude.
  bool refc_forces_ = std::getenv("RINS_CALIB_REFC_NOF") == nullptr;
  // The reference attitude in a pass from a calibrated set (constructor): a pass from nominal
  // parameters has real, mrad-size attitude errors (600 ppm scale errors leave ~2 mrad per rotation
  // until estimated) that F and H must follow (Table 2 seed 1, one pass: max 8.9 sigma with it, 4.4
  // without); once the compensation is calibrated, what moves the strapdown attitude is noise.
  // RINS_CALIB_REFC1 (diagnostics): also in a first pass from nominal parameters.
  bool use_reference_attitude_ = false;  // set in the constructor
  bool calibrated_start_ = false;        // the pass starts from a calibrated set (constructor)
  bool measured_forces_ = std::getenv("RINS_CALIB_MEASURED_F") != nullptr;
  bool kw_from_encoders_ = std::getenv("RINS_CALIB_KW_GYRO") == nullptr;
  bool kw_encoder_ = std::getenv("RINS_CALIB_KW_ENC") != nullptr;  // Kw rate from the raw encoders
  bool use_kw_ = false;
  Vec3 kw_rate_ = Vec3::Zero();
  double inject_vrw_ = std::getenv("RINS_CALIB_INJECT_VRW") ? std::atof(std::getenv("RINS_CALIB_INJECT_VRW")) : 0.0;
  std::mt19937_64 inject_rng_{std::getenv("RINS_CALIB_INJECT_SEED") ? std::strtoull(std::getenv("RINS_CALIB_INJECT_SEED"), nullptr, 10) : 1ull};
};

constexpr double kBiasTruthWindow_s = 100.0;

inline void fill_truth(const Scenario& s, RunResult* r, const TruthModel& truth, double t_align,
                       const Vec3& flicker_g_mean_radps, const Vec3& flicker_a_mean_mps2) {
  r->has_truth = true;
  r->truth_nominal = s.truth;
  r->truth = s.truth;
  r->bias_instability_gyro_radps = flicker_g_mean_radps;
  r->bias_instability_accel_mps2 = flicker_a_mean_mps2;
  r->truth.b_g_radps += flicker_g_mean_radps;
  r->truth.b_a_mps2 += flicker_a_mean_mps2;
  const Quat q(truth.C_b_n(t_align));
  r->alignment_truth = attitude_of(q, Mat3::Zero());
}

}  // namespace detail

// Synthetic run, one 200 Hz cycle per step(): frames from the emulator through the firmware chain.
// run_synthetic() and `rins-emu hil` (which serves the link between cycles) share this one loop.
class SyntheticRun {
 public:
  SyntheticRun(const Scenario& s, const RunOptions& o) : s_(s) {
    if (std::fabs(s.board.frame_rate_hz / s.board.nav_rate_hz - io::kSamplesPerCycle) > 1e-9)
      throw CalibInputError(s.source + ": [board] frame_rate_hz / nav_rate_hz must be " +
                            std::to_string(io::kSamplesPerCycle));
    pipe_ = std::make_unique<detail::Pipeline>(s, o);
    GeneratorOptions go;
    go.fill_truth_state = false;
    if (o.duration_s > 0.0) go.duration_s = o.duration_s + 0.1;
    gen_ = std::make_unique<FrameGenerator>(s, o.seed, go);
    fc_.piga_counter_bits = s.board.piga_counter_bits;
    fc_.fog_lsb_rad = s.board.fog_lsb_rad;
    for (int i = 0; i < 3; ++i) fc_.piga_lsb_mps[i] = s.board.piga_lsb_mps;
    fc_.fog_delay_samples = static_cast<int>(std::lround(s.board.fog_delay_s * s.board.frame_rate_hz));
    if (!fe_.configure(fc_)) throw CalibInputError(s.source + ": [board] not accepted by the front end");
    Ts_ = s.sample_period_s();
    outer_axis_ = s.board.outer_axis == 1 ? Vec3(0, 1, 0) : Vec3(1, 0, 0);
  }
  // One navigation cycle; false when the procedure has finished (then result() is valid).
  bool step() {
    if (done_) return false;
    int k = 0;
    for (; k < io::kSamplesPerCycle; ++k) {
      std::uint8_t bytes[kFrameBytes];
      if (!gen_->next(bytes)) break;
      FpgaFrame f;
      const FrameDecode d = decode_frame(bytes, &f);
      slots_[k].present = d == FrameDecode::kOk;
      slots_[k].seq = f.seq;
      slots_[k].frame = f;
    }
    bool more = k == io::kSamplesPerCycle;
    if (more && gen_time_s() > s_.total_duration_s() - detail::kBiasTruthWindow_s) {
      fl_g_sum_ += gen_->fog().flicker().value();
      fl_a_sum_ += gen_->piga().flicker().value();
      ++fl_n_;
    }
    if (more) {
      fe_.process(slots_, 0, &ac_);
      ++cyc_;
      if ((ac_.flags & io::kCyclePriming) != 0u) {
        ++priming_;
        t_s_ = static_cast<double>(cyc_) * io::kSamplesPerCycle * Ts_;
        return true;
      }
      if (!ac_.valid()) ++invalid_;
      Vec3 dgim[io::kSamplesPerCycle];
      for (int j = 0; j < io::kSamplesPerCycle; ++j) {
        io::to_increments(ac_.s[j], fe_.config(), &dth_[j], &dv_[j]);
        // Gimbal angles at the sample end: encoder reading extrapolated over its age (as run_synthetic).
        const double ao = io::encoder_to_rad(ac_.s[j].enc_outer), ai = io::encoder_to_rad(ac_.s[j].enc_inner);
        if (!have_enc_) {
          enc_o_ = ao;
          enc_i_ = ai;
          have_enc_ = true;
        }
        const double d_o = nav::wrap_pi(ao - enc_o_), d_i = nav::wrap_pi(ai - enc_i_);
        enc_o_ = ao;
        enc_i_ = ai;
        const double inner_mid = ai - 0.5 * d_i;
        dgim[j] = nav::rot_z(inner_mid).transpose() * (d_o * outer_axis_) + Vec3(0.0, 0.0, d_i);
      }
      t_s_ = (static_cast<double>(cyc_) * io::kSamplesPerCycle - fc_.fog_delay_samples) * Ts_;
      more = pipe_->cycle(dth_, dv_, io::kSamplesPerCycle, Ts_, t_s_, ac_.valid(), dgim);
    }
    if (!more) {
      done_ = true;
      pipe_->finish(&r_);
      r_.priming_cycles = priming_;
      r_.invalid_cycles = invalid_;
      const double nfl = fl_n_ > 0 ? static_cast<double>(fl_n_) : 1.0;
      detail::fill_truth(s_, &r_, gen_->truth(), pipe_->fine_end_s(), fl_g_sum_ / nfl, fl_a_sum_ / nfl);
    }
    return more;
  }
  double t_s() const { return t_s_; }
  // Emulated time of the last generated frame (scenario time axis, s).
  double gen_time_s() const { return static_cast<double>(cyc_ + 1) * io::kSamplesPerCycle * Ts_; }
  double total_s() const { return s_.total_duration_s(); }
  bool done() const { return done_; }
  const RunResult& result() const { return r_; }
  const detail::Pipeline& pipeline() const { return *pipe_; }
  bool path_started() const { return t_s_ > pipe_->fine_end_s(); }

 private:
  Scenario s_;
  std::unique_ptr<detail::Pipeline> pipe_;
  std::unique_ptr<FrameGenerator> gen_;
  io::FrontEndConfig fc_;
  io::FrontEnd fe_;
  io::Slot slots_[io::kSamplesPerCycle];
  io::AlignedCycle ac_;
  Vec3 dth_[io::kSamplesPerCycle], dv_[io::kSamplesPerCycle];
  double Ts_ = 0.0, t_s_ = 0.0;
  std::uint64_t cyc_ = 0;
  Vec3 fl_g_sum_ = Vec3::Zero(), fl_a_sum_ = Vec3::Zero();  // bias-instability sums, last window
  std::uint64_t fl_n_ = 0;
  std::uint32_t priming_ = 0, invalid_ = 0;
  bool have_enc_ = false;
  double enc_o_ = 0.0, enc_i_ = 0.0;
  Vec3 outer_axis_ = Vec3(1, 0, 0);
  bool done_ = false;
  RunResult r_;
};

inline RunResult run_synthetic(const Scenario& s, const RunOptions& o) {
  SyntheticRun run(s, o);
  while (run.step()) {
  }
  return run.result();
}

// IMU CSV (interfaces.md section 5): any constant rate. Streams the file.
inline RunResult run_csv(const Scenario& s, const RunOptions& o) {
  std::ifstream in(o.imu_csv);
  if (!in) throw CalibInputError(o.imu_csv + ": cannot open");
  auto pipe = std::make_unique<detail::Pipeline>(s, o);
  std::string line;
  long lineno = 0;
  std::vector<Vec3> dth, dv;
  double t_prev = 0.0, dt = 0.0, t0 = 0.0;
  long rows = 0;
  int n_per_cycle = 0;
  bool more = true;
  while (more && std::getline(in, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    if (std::isalpha(static_cast<unsigned char>(line[0])) || line[0] == '#') {
      if (rows == 0) continue;
      throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) + ": header line after data");
    }
    double v[7];
    int nf = 0;
    const char* p = line.c_str();
    while (nf < 8) {
      char* end = nullptr;
      const double x = std::strtod(p, &end);
      if (end == p) break;
      if (nf < 7) v[nf] = x;
      ++nf;
      p = end;
      while (*p == ' ' || *p == '\t') ++p;
      if (*p == ',') ++p;
      else break;
    }
    while (*p == ' ' || *p == '\t') ++p;
    if (nf != 7 || *p != '\0')
      throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) +
                            ": expected 7 numeric columns t_s,dtheta_x_rad,dtheta_y_rad,dtheta_z_rad,"
                            "dv_x_mps,dv_y_mps,dv_z_mps");
    for (double x : v)
      if (!std::isfinite(x))
        throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) + ": non-finite value");
    const Vec3 a(v[1], v[2], v[3]), b(v[4], v[5], v[6]);
    if (a.cwiseAbs().maxCoeff() > 1.0 || b.cwiseAbs().maxCoeff() > 100.0)
      throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) +
                            ": increment out of range (|dtheta| > 1 rad or |dv| > 100 m/s per row)");
    if (rows == 1) {
      dt = v[0] - t_prev;
      if (!(dt > 1e-6) || dt > 0.1)
        throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) +
                              ": sample interval " + std::to_string(dt) + " s not in (1e-6, 0.1]");
      const double rate = 1.0 / dt;
      n_per_cycle = rate >= 200.0 ? static_cast<int>(std::lround(rate / 200.0)) : 1;
      if (n_per_cycle > 64) n_per_cycle = 64;
      const double Tc = n_per_cycle * dt;
      pipe->set_cycles_per_step(std::max(5, static_cast<int>(std::lround(0.1 / Tc))));
      t0 = t_prev - dt;  // start of the first interval = scenario time 0
    } else if (rows > 1) {
      const double d = v[0] - t_prev;
      if (std::fabs(d - dt) > 0.01 * dt)
        throw CalibInputError(o.imu_csv + ":" + std::to_string(lineno) + ": time step " +
                              std::to_string(d) + " s differs from the rate's " +
                              std::to_string(dt) + " s (rate must be constant, no gaps)");
    }
    t_prev = v[0];
    ++rows;
    dth.push_back(a);
    dv.push_back(b);
    if (rows == 1) continue;  // the rate is known from the second row
    while (static_cast<int>(dth.size()) >= n_per_cycle) {
      const double t_end = (v[0] - t0) - (static_cast<double>(dth.size()) - n_per_cycle) * dt;
      more = pipe->cycle(dth.data(), dv.data(), n_per_cycle, dt, t_end, true);
      dth.erase(dth.begin(), dth.begin() + n_per_cycle);
      dv.erase(dv.begin(), dv.begin() + n_per_cycle);
      if (!more) break;
    }
  }
  if (rows < 2) throw CalibInputError(o.imu_csv + ": fewer than two data rows");
  const double need = o.duration_s > 0.0 ? o.duration_s : s.total_duration_s();
  if (pipe->last_time_s() < need - 2.0 * n_per_cycle * dt)
    throw CalibInputError(o.imu_csv + ": input too short: data end at t = " +
                          std::to_string(pipe->last_time_s()) + " s, the scenario's timeline needs " +
                          std::to_string(need) + " s");
  RunResult r;
  pipe->finish(&r);
  return r;
}

inline RunResult run_calibration(const Scenario& s, const RunOptions& o) {
  RunResult r = o.imu_csv.empty() ? run_synthetic(s, o) : run_csv(s, o);
  const int passes = o.passes < 1 ? 1 : (o.passes > 5 ? 5 : o.passes);
  const bool calibrated_start = r.calibrated_start;
  int ref_from = r.reference_attitude ? 1 : 0;
  Scenario sk = s;
  for (int k = 1; k < passes; ++k) {
    sk.prior = r.estimate;  // relinearise about the previous pass (same data, same prior sigmas)
    RunOptions ok = o;
    ok.pass_index = k;
    r = o.imu_csv.empty() ? run_synthetic(sk, ok) : run_csv(sk, ok);
    if (ref_from == 0 && r.reference_attitude) ref_from = k + 1;
  }
  r.passes = passes;
  r.calibrated_start = calibrated_start;
  r.reference_attitude_from_pass = ref_from;
  return r;
}

// ---------------------------------------------------------------------------------------------
// Output files (interfaces.md section 4).
inline nlohmann::json attitude_json(const AttitudeResult& a, bool with_sigma) {
  auto one = [&](double v, double s) {
    nlohmann::json j;
    j["value"] = v / units::kDeg_rad;
    if (with_sigma) j["sigma"] = s / units::kDeg_rad;
    j["unit"] = "deg";
    return j;
  };
  nlohmann::json j;
  j["roll_deg"] = one(a.roll_rad, a.roll_sigma_rad);
  j["pitch_deg"] = one(a.pitch_rad, a.pitch_sigma_rad);
  j["heading_deg"] = one(a.heading_rad, a.heading_sigma_rad);
  return j;
}

inline nlohmann::json calibration_json(const RunResult& r, bool truth) {
  nlohmann::json j;
  j["schema"] = "rins-calibration/1";
  j["model"] = r.model;
  j["duration_s"] = r.duration_s;
  nlohmann::json p = nlohmann::json::object();
  const ImuParams& src = truth ? r.truth : r.estimate;
  for (int i = 0; i < kNumImuParams; ++i) {
    const ImuParamInfo& info = imu_param_info(i);
    nlohmann::json e;
    e["value"] = imu_param_si(src, i) / info.si_per_unit;
    if (!truth) e["sigma"] = r.sigma_si[i] / info.si_per_unit;
    if (truth) e["value_nominal"] = imu_param_si(r.truth_nominal, i) / info.si_per_unit;
    e["unit"] = info.unit;
    p[info.name] = e;
  }
  j["parameters"] = p;
  j["alignment"] = attitude_json(truth ? r.alignment_truth : r.alignment, !truth);
  if (truth)
    j["bias_truth"] = "value = value_nominal (scenario constant) + mean of the emulated bias instability over "
                      "the last " + std::to_string(static_cast<int>(detail::kBiasTruthWindow_s)) +
                      " s of the run: the bias the sensor had when the calibration ended";
  if (!truth) {
    nlohmann::json ls;
    const char* ax[3] = {"x", "y", "z"};
    for (int i = 0; i < 3; ++i)
      ls[std::string("lever.total.") + ax[i]] = {{"value", r.lever_sum_m[i] / units::kMm_m},
                                                 {"sigma", r.lever_sum_sigma_m[i] / units::kMm_m},
                                                 {"unit", "mm"}};
    j["derived"] = ls;
    j["filter"] = {{"epochs", r.diag.epochs},          {"scalar_updates", r.diag.updates},
                   {"gated", r.diag.gated},            {"recoveries", r.diag.recoveries},
                   {"covariance_resets", r.diag.covariance_resets},
                   {"late_slices", r.diag.late_slices}, {"bad_inputs", r.diag.bad_inputs},
                   {"divergence_inflations", r.diag.divergence_inflations},
                   {"invalid_cycles", r.invalid_cycles}, {"nav_rejected_cycles", r.nav_rejected}, {"path_s", r.path_s},
                   {"passes", r.passes},
                   {"start", r.calibrated_start ? "calibrated" : "nominal"},
                   {"reference_attitude_from_pass", r.reference_attitude_from_pass}};
  }
  return j;
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot write");
  f << text;
  if (!f) throw std::runtime_error(path + ": write failed");
}

inline std::string convergence_csv(const RunResult& r) {
  std::string s = "t_s";
  for (int i = 0; i < kNumImuParams; ++i) {
    s += ",";
    s += imu_param_info(i).name;
    s += ",";
    s += imu_param_info(i).name;
    s += ".sigma";
  }
  s += "\n";
  char b[40];
  for (const auto& row : r.convergence) {
    for (std::size_t k = 0; k < row.size(); ++k) {
      std::snprintf(b, sizeof b, k == 0 ? "%.1f" : ",%.9g", row[k]);
      s += b;
    }
    s += "\n";
  }
  return s;
}

}  // namespace rins::emu::calrun
