#include "nav/strapdown.h"

#include <cmath>

#include "nav/attitude.h"

namespace rins {
namespace nav {

namespace {
#include "nav/coning_coeffs.inc"

inline bool finite3(const Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}
}  // namespace

double coning_coefficient(int n, int s) {
  if (n < 2 || n > kMaxSubsamples || s < 1 || s > n - 1) return 0.0;
  return kConingK[n][s - 1];
}

double coning_residual_per_cycle(int n, double lambda, bool with_correction) {
  if (n < 1 || n > kMaxSubsamples) return 0.0;
  const double x = n * lambda;
  // 1/2 (x - sin x), series for small x to avoid cancellation.
  double true_term;
  if (std::fabs(x) < 1e-3) {
    const double x2 = x * x;
    true_term = 0.5 * x * x2 / 6.0 * (1.0 - x2 / 20.0 + x2 * x2 / 840.0);
  } else {
    true_term = 0.5 * (x - std::sin(x));
  }
  if (!with_correction) return true_term;
  const double sh = std::sin(0.5 * lambda);
  const double one_minus_cos = 2.0 * sh * sh;
  double sum = 0.0;
  if (n == 1) {
    sum = kConingPrevCoeff * std::sin(lambda);
  } else {
    for (int s = 1; s < n; ++s) sum += kConingK[n][s - 1] * std::sin(s * lambda);
  }
  return true_term - 2.0 * one_minus_cos * sum;
}

void compensate_increments(const Vec3* dth, const Vec3* dv, int n, const Vec3* prev_dth,
                           const Vec3* prev_dv, const CompensationOptions& opt,
                           CompensatedIncrements* out) {
  Vec3 sth = Vec3::Zero();
  Vec3 sdv = Vec3::Zero();
  const int nn = (n < 0) ? 0 : (n > kMaxSubsamples ? kMaxSubsamples : n);
  for (int k = 0; k < nn; ++k) {
    sth += dth[k];
    sdv += dv[k];
  }
  out->dtheta_sum_rad = sth;
  out->dv_sum_mps = sdv;
  out->dphi_rad = sth;
  out->dv_b_mps = sdv;
  if (nn < 1) return;
  // Weighted sums of the earlier samples: c = sum_s K_s dtheta_{n-s}, d = sum_s K_s dv_{n-s}.
  Vec3 c = Vec3::Zero();
  Vec3 d = Vec3::Zero();
  if (nn == 1) {
    if (prev_dth != nullptr) c = kConingPrevCoeff * (*prev_dth);
    if (prev_dv != nullptr) d = kConingPrevCoeff * (*prev_dv);
  } else {
    for (int s = 1; s < nn; ++s) {
      const double k = kConingK[nn][s - 1];
      c += k * dth[nn - 1 - s];
      d += k * dv[nn - 1 - s];
    }
  }
  const Vec3& th_last = dth[nn - 1];
  const Vec3& dv_last = dv[nn - 1];
  if (opt.coning) out->dphi_rad += c.cross(th_last);
  if (opt.rotation) {
    // First order: 1/2 dtheta x dv (its exact remainder is the sculling term below).
    // Second order: 1/2 int alpha x (alpha x f) dt, alpha(t) the angle accumulated since the cycle
    // start; midpoint sum over the samples plus the (1/24) term that makes it exact for a constant
    // rate (for n = 1 this is 1/6 dtheta x (dtheta x dv)). docs/nav.md 3.3.
    Vec3 second = Vec3::Zero();
    Vec3 alpha = Vec3::Zero();
    for (int k = 0; k < nn; ++k) {
      const Vec3 a = alpha + 0.5 * dth[k];
      second += 0.5 * a.cross(a.cross(dv[k])) + (1.0 / 24.0) * dth[k].cross(dth[k].cross(dv[k]));
      alpha += dth[k];
    }
    out->dv_b_mps += 0.5 * sth.cross(sdv) + second;
  }
  if (opt.sculling) out->dv_b_mps += c.cross(dv_last) + d.cross(th_last);
}

void Strapdown::set_height_mode(HeightMode mode, double h_ref_m) {
  cfg_.height_mode = mode;
  cfg_.h_ref_m = h_ref_m;
}

void Strapdown::init(const NavState& s, double t_s) {
  s_ = s;
  s_.q_b_n = normalized(s.q_b_n);
  if (cfg_.height_mode != HeightMode::kFree) s_.h_m = cfg_.h_ref_m;
  if (cfg_.height_mode == HeightMode::kHeldHeightVelocity) s_.v_n_mps.z() = 0.0;
  s_prev_ = s_;
  have_prev_ = false;
  have_last_sample_ = false;
  t_s_ = t_s;
  init_ = true;
  cycles_ = 0;
  rejected_ = 0;
  cyc_ = CycleData();
  cyc_.t_s = t_s;
}

void Strapdown::set_state(const NavState& s) {
  s_ = s;
  s_.q_b_n = normalized(s.q_b_n);
  s_prev_ = s_;
  have_prev_ = false;
}

void Strapdown::correct(const Vec3& phi, const Vec3& dv, double dlat, double dlon, double dh) {
  s_.q_b_n = correct_attitude(s_.q_b_n, phi);
  s_.v_n_mps -= dv;
  s_.lat_rad -= dlat;
  s_.lon_rad -= dlon;
  s_prev_.v_n_mps -= dv;
  s_prev_.lat_rad -= dlat;
  s_prev_.lon_rad -= dlon;
  if (cfg_.height_mode == HeightMode::kFree) {
    s_.h_m -= dh;
    s_prev_.h_m -= dh;
  }
  if (cfg_.height_mode == HeightMode::kHeldHeightVelocity) s_.v_n_mps.z() = 0.0;
}

UpdateStatus Strapdown::update(const Vec3* dtheta_rad, const Vec3* dv_mps, int n,
                               double dt_sample_s) {
  if (!init_) {
    ++rejected_;
    return UpdateStatus::kNotInitialised;
  }
  if (n < 1 || n > kMaxSubsamples || dtheta_rad == nullptr || dv_mps == nullptr) {
    ++rejected_;
    return UpdateStatus::kBadSampleCount;
  }
  if (!(dt_sample_s > 0.0) || !(dt_sample_s <= 1.0)) {
    ++rejected_;
    return UpdateStatus::kBadSampleTime;
  }
  const double T = n * dt_sample_s;

  // Use the previous cycle's last sample for n = 1 only if it has the same sample interval.
  const bool use_prev = have_last_sample_ && std::fabs(last_dt_sample_s_ - dt_sample_s) <=
                                                 1e-9 * dt_sample_s;
  CompensatedIncrements ci;
  compensate_increments(dtheta_rad, dv_mps, n, use_prev ? &last_dtheta_rad_ : nullptr,
                        use_prev ? &last_dv_mps_ : nullptr, cfg_.comp, &ci);
  if (!finite3(ci.dtheta_sum_rad) || !finite3(ci.dv_sum_mps) || !finite3(ci.dphi_rad) ||
      !finite3(ci.dv_b_mps)) {
    ++rejected_;
    t_s_ += T;
    have_prev_ = false;
    have_last_sample_ = false;
    return UpdateStatus::kNonFinite;
  }

  const bool held = cfg_.height_mode != HeightMode::kFree;
  // Midpoint extrapolation from the last two cycle states (linear).
  Vec3 v_mid = s_.v_n_mps;
  double lat_mid = s_.lat_rad;
  double h_mid = held ? cfg_.h_ref_m : s_.h_m;
  if (have_prev_) {
    v_mid = 1.5 * s_.v_n_mps - 0.5 * s_prev_.v_n_mps;
    lat_mid = 1.5 * s_.lat_rad - 0.5 * s_prev_.lat_rad;
    if (!held) h_mid = 1.5 * s_.h_m - 0.5 * s_prev_.h_m;
  }
  const EarthState e_ext = earth_state(lat_mid, h_mid, v_mid);

  // Velocity.
  const Mat3 C_prev = s_.q_b_n.toRotationMatrix();
  const Vec3 zeta_ext = e_ext.omega_in_n_radps * T;
  const Vec3 dv_b_n = C_prev * ci.dv_b_mps;
  const Vec3 dv_sf_n = dv_b_n - 0.5 * zeta_ext.cross(dv_b_n);
  const Vec3 a_cor_g =
      e_ext.g_n_mps2 - (2.0 * e_ext.omega_ie_n_radps + e_ext.omega_en_n_radps).cross(v_mid);
  Vec3 v_new = s_.v_n_mps + dv_sf_n + a_cor_g * T;
  if (cfg_.height_mode == HeightMode::kHeldHeightVelocity) v_new.z() = 0.0;

  // Position (trapezoidal velocity, radii at the midpoint).
  const Vec3 v_avg = 0.5 * (s_.v_n_mps + v_new);
  const double lat_new = s_.lat_rad + T * v_avg.y() / (e_ext.RM_m + h_mid);
  const double lat_avg = 0.5 * (s_.lat_rad + lat_new);
  const double lon_new =
      s_.lon_rad + T * v_avg.x() / ((e_ext.RN_m + h_mid) * std::cos(lat_avg));
  const double h_new = held ? cfg_.h_ref_m : s_.h_m + T * v_avg.z();
  const double h_avg = held ? cfg_.h_ref_m : 0.5 * (s_.h_m + h_new);

  // Attitude with the navigation-frame rotation at the true midpoint.
  const EarthState e_mid = earth_state(lat_avg, h_avg, v_avg);
  const Vec3 zeta = e_mid.omega_in_n_radps * T;
  const Quat q_new =
      normalized(quat_from_rotvec(-zeta) * s_.q_b_n * quat_from_rotvec(ci.dphi_rad));

  // Cycle data for the calibration filter.
  cyc_.t_s = t_s_ + T;
  cyc_.T_s = T;
  cyc_.n_samples = n;
  cyc_.dtheta_sum_rad = ci.dtheta_sum_rad;
  cyc_.dv_sum_mps = ci.dv_sum_mps;
  cyc_.dphi_rad = ci.dphi_rad;
  cyc_.dv_b_mps = ci.dv_b_mps;
  cyc_.omega_ib_b_radps = ci.dtheta_sum_rad / T;
  cyc_.f_b_mps2 = ci.dv_sum_mps / T;
  cyc_.dv_sf_n_mps = dv_sf_n;
  cyc_.f_n_mps2 = dv_sf_n / T;
  cyc_.C_b_n_mid = (quat_from_rotvec(-0.5 * zeta) * s_.q_b_n * quat_from_rotvec(0.5 * ci.dphi_rad))
                       .toRotationMatrix();
  cyc_.earth = e_mid;

  s_prev_ = s_;
  have_prev_ = true;
  s_.q_b_n = q_new;
  s_.v_n_mps = v_new;
  s_.lat_rad = lat_new;
  s_.lon_rad = lon_new;
  s_.h_m = h_new;
  t_s_ += T;
  last_dtheta_rad_ = dtheta_rad[n - 1];
  last_dv_mps_ = dv_mps[n - 1];
  last_dt_sample_s_ = dt_sample_s;
  have_last_sample_ = true;
  ++cycles_;
  return UpdateStatus::kOk;
}

}  // namespace nav
}  // namespace rins
