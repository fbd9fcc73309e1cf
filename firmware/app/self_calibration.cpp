#include "app/self_calibration.h"

#include <cmath>

#include "io/front_end.h"
#include "nav/attitude.h"
#include "nav/earth.h"

namespace rins {
namespace app {

namespace {
// The gimbal counts as at rest below this encoder rate (the encoder LSB over a cycle is far above).
constexpr double kAtRestRate_radps = 1e-6;
bool finite3(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }
}  // namespace

void GimbalTracker::update(double outer_rad, double inner_rad, bool encoder_ok, const Vec3& fallback_dtheta_rad,
                           double T_s) {
  if (gyro_only_) {
    if (!have_) {
      G_end_ = Mat3::Identity();
      have_ = true;
    }
    const Vec3 d = finite3(fallback_dtheta_rad) ? fallback_dtheta_rad : Vec3::Zero();
    G_mid_ = G_end_ * nav::dcm_from_rotvec(0.5 * d);
    G_end_ = G_end_ * nav::dcm_from_rotvec(d);
    dth_ = d;
    const Vec3 w = T_s > 0.0 ? Vec3(d / T_s) : Vec3::Zero();
    wdot_ = (have_w_ && T_s > 0.0) ? Vec3((w - w_) / T_s) : Vec3::Zero();
    w_ = w;
    have_w_ = true;
    return;
  }
  const bool enc_finite = std::isfinite(outer_rad) && std::isfinite(inner_rad);
  Mat3 G = enc_finite ? Mat3(nav::rot_x(outer_rad) * nav::rot_z(inner_rad)) : G_end_;
  if (!have_) {
    // First reading: no motion known over this cycle (the path starts from rest).
    G_end_ = G;
    G_mid_ = G;
    dth_.setZero();
    w_.setZero();
    wdot_.setZero();
    have_ = enc_finite && encoder_ok;
    have_w_ = false;
    if (!have_) ++fallbacks_;
    return;
  }
  Vec3 d = Vec3::Zero();
  bool use_enc = encoder_ok && enc_finite;
  if (use_enc) {
    d = nav::rotvec_from_dcm(G_end_.transpose() * G);
    if (!finite3(d) || !(T_s > 0.0) || d.norm() > kMaxRate_radps * T_s) use_enc = false;
  }
  if (!use_enc) {
    d = finite3(fallback_dtheta_rad) ? fallback_dtheta_rad : Vec3::Zero();
    G = G_end_ * nav::dcm_from_rotvec(d);
    ++fallbacks_;
  }
  G_mid_ = G_end_ * nav::dcm_from_rotvec(0.5 * d);
  G_end_ = G;
  dth_ = d;
  const Vec3 w = T_s > 0.0 ? Vec3(d / T_s) : Vec3::Zero();
  wdot_ = (have_w_ && T_s > 0.0) ? Vec3((w - w_) / T_s) : Vec3::Zero();
  w_ = w;
  have_w_ = true;
}

void filter_points(const CycleKinematics& k, const calib::CompensationMatrices& m, calib::ErrorModelPoint* pt,
                   calib::MeasurementPoint* mp) {
  const double W = nav::wgs84::kOmegaIe_radps;
  const Vec3 wie_n(0.0, W * std::cos(k.lat_rad), W * std::sin(k.lat_rad));
  const Vec3 wie_b = k.C_rate_mid.transpose() * wie_n;
  const Vec3& w_tb = k.w_tb_radps;
  const Vec3& wdot_tb = k.wdot_tb_radps2;
  // Regressors: the relative rate plus the earth rate in body; d/dt (C_n_b w_ie) = -(w_nb x C_n_b w_ie).
  const Vec3 w_reg = w_tb + wie_b;
  const Vec3 wdot_reg = wdot_tb - w_tb.cross(wie_b);
  *pt = calib::ErrorModelPoint();
  pt->C_b_n = k.C_mid;
  pt->v_n_mps = k.v_n_mps;
  pt->lat_rad = k.lat_rad;
  pt->h_m = k.h_m;
  pt->w_ib_b_radps = w_reg;
  pt->wdot_ib_b_radps2 = wdot_reg;
  pt->kw_rate_independent = false;  // app::Compensation drives Kw with the compensated gyro rate
  calib::stationary_base_forces(k.C_mid, k.lat_rad, k.h_m, w_reg, wdot_reg, m, &pt->f_b_mps2, &pt->f1_b_mps2);
  *mp = calib::MeasurementPoint();
  mp->C_b_n = k.C_end;
  mp->have_C_lin = k.have_lin;
  if (k.have_lin) mp->C_b_n_lin = k.C_lin_end;
  mp->v_n_mps = k.v_n_mps;
  mp->lat_rad = k.lat_rad;
  mp->lon_rad = k.lon_rad;
  mp->h_m = k.h_m;
  mp->w_ib_b_radps = w_tb + 0.5 * k.T_s * wdot_tb + k.C_end.transpose() * wie_n;
  mp->w_error_free = true;  // encoders + earth rate: no gyro error in the lever-arm rate
  mp->wdot_ib_b_radps2 = wdot_tb;
}

void SelfCalibration::configure(const SelfCalConfig& cfg) {
  cfg_ = cfg;
  site_.lat_rad = cfg.lat_rad;
  site_.lon_rad = cfg.lon_rad;
  site_.h_m = cfg.h_m;
  configured_ = true;
}

bool SelfCalibration::begin(const nav::NavState& state, double t_s, const ImuParams& current) {
  active_ = false;
  finished_ = false;
  nav_pending_ = false;
  params_pending_ = false;
  if (!configured_) return false;
  ++c_.runs;
  calibrated_start_ = !imu_params_nominal(current);
  relin_at_s_ = -1.0;
  relin_skipped_ = false;
  use_reference_ = cfg_.encoders && (calibrated_start_ || cfg_.force_reference_attitude) &&
                   cfg_.filter.reference_attitude_tau_s > 0.0;
  filter_.init(cfg_.filter, current, site_);
  // Residual-check bounds: the at-rest base rate against 10 x what the gyro-bias prior and the ARW
  // over one window allow (docs/calibration-model.md section 12).
  {
    calib::ResidualCheckConfig rc;
    double bias_var = 0.0;  // rad^2/s^2, largest axis
    for (int i = 0; i < 3; ++i) {
      const double sb = cfg_.filter.prior_sigma.b_g_radps[i];
      if (sb * sb > bias_var) bias_var = sb * sb;
    }
    const double arw = cfg_.filter.gyro_arw_rad_per_sqrt_s;
    rc.rate_bound_radps = 10.0 * std::sqrt(bias_var + arw * arw / calib::ResidualCheck::kRateWindow_s);
    resid_.configure(rc);
    resid_.reset();
  }
  reference_.reset();
  gimbal_.reset();
  gimbal_.set_gyro_only(!cfg_.encoders);
  t_begin_s_ = t_s;
  t_last_s_ = t_s;
  // The strapdown starts at the rotation centre; the IMU centre is C_b_n l_outer away from it (the
  // lever arm of the current set), where the filter's measurement expects the navigation point.
  const Vec3 l_n = nav::dcm_from_quat(state.q_b_n) * current.lever_outer_m;
  const double RMh = nav::meridian_radius_m(state.lat_rad) + state.h_m;
  const double RNh = nav::prime_vertical_radius_m(state.lat_rad) + state.h_m;
  corr_ = NavCorrection();
  corr_.dlat_rad = -l_n.y() / RMh;
  corr_.dlon_rad = -l_n.x() / (RNh * std::cos(state.lat_rad));
  corr_.dh_m = -l_n.z();
  nav_pending_ = l_n.squaredNorm() > 0.0;
  active_ = true;
  return true;
}

void SelfCalibration::on_cycle(const CalCycle& cyc) {
  if (!active_) return;
  if (cyc.nav == nullptr || cyc.state == nullptr || !(cyc.T_s > 0.0)) {
    ++c_.skipped_cycles;
    return;
  }
  const double T = cyc.T_s;
  const nav::CycleData& cd = *cyc.nav;
  const nav::NavState& s = *cyc.state;
  const Mat3 C_end = nav::dcm_from_quat(s.q_b_n);
  const double W = nav::wgs84::kOmegaIe_radps;
  const Vec3 wie_n(0.0, W * std::cos(s.lat_rad), W * std::sin(s.lat_rad));
  const Vec3 wie_b = cd.C_b_n_mid.transpose() * wie_n;

  const bool enc_ok = (cyc.flags & io::kCycleEncoderStale) == 0u;
  const std::uint32_t fallbacks_before = gimbal_.fallbacks();
  gimbal_.update(cyc.enc_outer_rad, cyc.enc_inner_rad, enc_ok, cd.dtheta_sum_rad - wie_b * T, T);
  // Residual check, base rotation at rest: what the gyros turned beyond the earth rate while the
  // encoders stood still (9 multiply-adds; a still base leaves gyro bias and noise).
  const bool at_rest = cfg_.encoders && enc_ok && gimbal_.fallbacks() == fallbacks_before &&
                       gimbal_.rate_radps().squaredNorm() < kAtRestRate_radps * kAtRestRate_radps;
  resid_.add_cycle(at_rest, cd.C_b_n_mid * (cd.dtheta_sum_rad - wie_b * T - gimbal_.rotation_rad()), T);
  CycleKinematics k;
  k.w_tb_radps = gimbal_.rate_radps();
  k.wdot_tb_radps2 = gimbal_.accel_radps2();
  k.C_rate_mid = cd.C_b_n_mid;
  k.C_mid = cd.C_b_n_mid;
  k.C_end = C_end;
  if (use_reference_) {
    reference_.update(C_end, gimbal_.C_b_t_end(), T, cfg_.filter.reference_attitude_tau_s);
    k.C_mid = reference_.at(gimbal_.C_b_t_mid());
    k.have_lin = true;
    k.C_lin_end = reference_.at(gimbal_.C_b_t_end());
  }
  k.v_n_mps = s.v_n_mps;
  k.lat_rad = s.lat_rad;
  k.lon_rad = s.lon_rad;
  k.h_m = s.h_m;
  k.T_s = T;
  calib::ErrorModelPoint pt;
  calib::MeasurementPoint mp;
  filter_points(k, filter_.matrices(), &pt, &mp);
  ++c_.cycles;
  t_last_s_ = cyc.t_s;
  if (relin_at_s_ < 0.0 && !relin_skipped_ && !calibrated_start_ && cfg_.relinearise_after_s > 0.0 &&
      cyc.t_s - t_begin_s_ >= cfg_.relinearise_after_s) {
    // Not when the residuals so far reject the model or the still base: the estimates are then no
    // better a linearisation point than the start (one summary per boot, bounded).
    if (resid_.summary().rejected) {
      relin_skipped_ = true;
    } else {
      filter_.request_relinearisation();
      relin_at_s_ = cyc.t_s - t_begin_s_;
    }
  }
  if (filter_.on_cycle_isr(pt, mp, T)) {
    // The epoch's update is complete: its normalised innovations into the residual check.
    bool used[6];
    const int first_row = filter_.config().use_velocity_measurement ? 0 : 3;
    for (int i = 0; i < 6; ++i) used[i] = i >= first_row;
    resid_.add_innovations(filter_.diagnostics().last_nu_norm, used);
    const calib::NavFeedback& fb = filter_.feedback();
    // Accumulate onto a correction not yet taken (the first one: the lever-arm offset of begin()).
    corr_.phi_n_rad += fb.phi_rad;
    corr_.dv_n_mps += fb.dv_mps;
    corr_.dlat_rad += fb.dlat_rad;
    corr_.dlon_rad += fb.dlon_rad;
    corr_.dh_m += fb.dh_m;
    nav_pending_ = true;
    ++c_.feedbacks;
    if (fb.params_changed) {
      params_ = filter_.estimate();
      params_pending_ = true;
      size_ = filter_.size_estimate();
      size_pending_ = filter_.config().model == calib::CalibModel::kPaperSize;
    }
  }
}

bool SelfCalibration::take_nav_correction(NavCorrection* out) {
  if (!nav_pending_ || out == nullptr) return false;
  *out = corr_;
  corr_ = NavCorrection();
  nav_pending_ = false;
  return true;
}

bool SelfCalibration::take_params(ImuParams* out) {
  if (!params_pending_ || out == nullptr) return false;
  *out = params_;
  params_pending_ = false;
  ++c_.param_sets;
  return true;
}

bool SelfCalibration::take_size_effect(VecN<6>* out) {
  if (!size_pending_ || out == nullptr) return false;
  *out = size_;
  size_pending_ = false;
  return true;
}

bool SelfCalibration::background_slice(std::uint32_t budget_us) {
  (void)budget_us;  // one slice is bounded by construction (calib/filter.h), far inside the budget
  if (!active_) return false;
  ++c_.slices;
  return filter_.background_slice();
}

bool SelfCalibration::end(bool path_completed, ImuParams* final_params) {
  const bool was_active = active_;
  active_ = false;
  nav_pending_ = false;
  params_pending_ = false;
  if (!was_active || !path_completed || final_params == nullptr) return false;
  const ImuParams est = filter_.estimate_total();
  bool ok = filter_.diagnostics().covariance_resets == 0u;
  for (int i = 0; i < kNumImuParams && ok; ++i)
    ok = std::isfinite(imu_param_si(est, i)) && std::isfinite(filter_.param_sigma(i));
  if (!ok) {
    ++c_.refused_results;
    return false;
  }
  finished_ = true;  // reported (estimates()) either way
  if (resid_.summary().verdict == calib::ResidualVerdict::kBaseMotion) {
    // The gyros saw the base move while the gimbal rested: the data do not fit a still base, the
    // estimates are not a calibration. Not applied, not stored.
    ++c_.rejected_results;
    return false;
  }
  *final_params = est;
  return true;
}

void SelfCalibration::lever_sum(Vec3* value_m, Vec3* sigma_m) const {
  const ImuParams est = filter_.estimate_total();
  const calib::CovMat& P = filter_.covariance();
  for (int i = 0; i < 3; ++i) {
    const int a = calib::kLox + i, b = calib::kRix + i;
    (*value_m)[i] = est.lever_outer_m[i] + est.lever_inner_m[i];
    const double v = P(a, a) + P(b, b) + 2.0 * P(a, b);
    (*sigma_m)[i] = v > 0.0 ? std::sqrt(v) : 0.0;
  }
}

bool SelfCalibration::estimates(CalEstimates* out) const {
  if (!(active_ || finished_) || out == nullptr) return false;
  out->estimate = filter_.estimate_total();
  for (int i = 0; i < kNumImuParams; ++i) out->sigma_si[i] = filter_.param_sigma(i);
  out->t_s = t_last_s_;
  out->model = static_cast<std::uint8_t>(filter_.config().model);
  lever_sum(&out->lever_sum_m, &out->lever_sum_sigma_m);
  out->path_s = t_last_s_ - t_begin_s_;
  const calib::CalibDiagnostics& d = filter_.diagnostics();
  out->epochs = d.epochs;
  out->scalar_updates = d.updates;
  out->gated = d.gated;
  out->recoveries = d.recoveries;
  out->covariance_resets = d.covariance_resets;
  out->calibrated_start = calibrated_start_;
  out->reference_attitude = use_reference_;
  out->relinearised_at_path_s = relin_at_s_;
  return true;
}

}  // namespace app
}  // namespace rins
