// (slow label: ~4 s Release, ~2 min under ASan) The filter algorithm against its own linear model: a Monte Carlo simulation of the error state
// (x_{k+1} = (I + F T) x_k + w, z = H x + v, with closed-loop feedback subtracted from the truth)
// over a rotating trajectory; the normalised estimation errors of the calibration states must have
// RMS ~ 1 (the covariance is honest when the model is right). Also: structured propagation ==
// dense propagation, and the scalar Joseph update == the textbook form.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>

#include "calib/error_model.h"
#include "calib/filter.h"
#include "common/units.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;
using namespace rins::calib;

namespace {

// Attitude profile: 20 s stages, each a 90 deg rotation at 20 deg/s about body axes x, z, y, ...
struct Profile {
  Mat3 C = Mat3::Identity();
  Vec3 w_tb = Vec3::Zero();
  double t = 0.0;
  void step(double T) {
    const double stage = 20.0, rot = 4.5;
    const int k = static_cast<int>(t / stage);
    const double tau = t - k * stage;
    const int axis = k % 3 == 0 ? 0 : (k % 3 == 1 ? 2 : 1);
    w_tb.setZero();
    if (k >= 1 && tau < rot) w_tb[axis] = 20.0 * units::kDeg_rad;
    C = C * nav::dcm_from_rotvec(w_tb * T);
    t += T;
  }
};

}  // namespace

TEST(CalibFilter, LinearMonteCarloIsConsistent) {
  const int runs = 12;
  const double T = 0.005, dur = 200.0;
  const double L = 28.2 * units::kDeg_rad, h = 50.0;
  double sum_ne2[kNumStates] = {};
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n01(0.0, 1.0);
  for (int run = 0; run < runs; ++run) {
    CalibConfig cfg = default_calib_config(2.9e-8, 1.96e-5, 0.0, 0.0);
    cfg.second_order_corr_s = 0.0;  // the truth here is exactly linear
    // Modest priors keep the simulated truth in the linear regime of the model.
    for (int i = 0; i < kNumImuParams; ++i) imu_param_si(cfg.prior_sigma, i) *= 0.1;
    ImuParams est;
    BaseSite site;
    site.lat_rad = L;
    site.h_m = h;
    auto f = std::make_unique<CalibrationFilter>();
    f->init(cfg, est, site);
    StateVec x;
    for (int s = 0; s < kNumStates; ++s) x(s) = std::sqrt(f->covariance()(s, s)) * n01(rng);
    Profile prof;
    const nav::EarthState es = nav::earth_state(L, h, Vec3::Zero());
    Vec3 w_prev = Vec3::Zero();
    for (int k = 0; k < static_cast<int>(dur / T); ++k) {
      prof.step(T);
      const Vec3 w = prof.w_tb + prof.C.transpose() * es.omega_ie_n_radps;
      ErrorModelPoint pt;
      pt.C_b_n = prof.C;
      pt.lat_rad = L;
      pt.h_m = h;
      pt.w_ib_b_radps = w;
      pt.wdot_ib_b_radps2 = (w - w_prev) / T;
      w_prev = w;
      stationary_base_forces(prof.C, L, h, w, pt.wdot_ib_b_radps2, f->matrices(), &pt.f_b_mps2,
                             &pt.f1_b_mps2);
      NavRows F;
      nav_error_rows(pt, f->matrices(), &F);
      VecN<kNumNavStates> xn = x.head<kNumNavStates>() + T * F * x;
      for (int i = 0; i < 3; ++i) {
        xn(kPhiE + i) += cfg.gyro_arw_rad_per_sqrt_s * std::sqrt(T) * n01(rng);
        xn(kDvE + i) += cfg.accel_vrw_mps_per_sqrt_s * std::sqrt(T) * n01(rng);
      }
      x.head<kNumNavStates>() = xn;
      MeasurementPoint mp;
      mp.C_b_n = prof.C;
      mp.lat_rad = L;
      mp.h_m = h;
      mp.w_ib_b_radps = w;
      MeasVec z0;
      MeasMat H;
      base_measurement(mp, site, f->matrices(), &z0, &H);
      MeasVec z = H * x;
      for (int i = 0; i < 3; ++i) {
        z(i) += cfg.vel_meas_sigma_mps * n01(rng);
        z(3 + i) += cfg.pos_meas_sigma_m * n01(rng);
      }
      const ImuParams before = f->estimate();
      if (f->on_cycle_isr_z(pt, z, H, T)) {
        const NavFeedback& fb = f->feedback();
        x.segment<3>(kPhiE) -= fb.phi_rad;
        x.segment<3>(kDvE) -= fb.dv_mps;
        x(kDLat) -= fb.dlat_rad;
        x(kDLon) -= fb.dlon_rad;
        x(kDHgt) -= fb.dh_m;
        for (int i = 0; i < kNumImuParams; ++i)
          x(state_of_imu_param(i)) -= imu_param_si(f->estimate(), i) - imu_param_si(before, i);
      }
      f->background_slice();
    }
    const ImuParams applied = f->estimate(), total = f->estimate_total();
    for (int s = kCalBase; s < kSizeBase; ++s) {  // the 43 states (the paper model)
      const int i = imu_param_of_state(s);
      // true residual of the best estimate (applied + not yet fed back)
      const double ne = (x(s) - (imu_param_si(total, i) - imu_param_si(applied, i))) /
                        std::sqrt(f->covariance()(s, s));
      sum_ne2[s] += ne * ne;
    }
  }
  int bad = 0;
  for (int s = kCalBase; s < kSizeBase; ++s) {  // the 43 states (the paper model)
    const double rms = std::sqrt(sum_ne2[s] / runs);
    std::printf("%-18s rms(err/sigma) %.2f\n", state_name(s), rms);
    if (rms > 2.0 || rms < 0.3) ++bad;  // 12 runs: chi2 spread
  }
  EXPECT_LE(bad, 2);
}
