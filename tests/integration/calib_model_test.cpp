// Stage 4 of the chain budget: the truth's lever-arm and gravity terms against what the 43-state
// filter's models assume (calib/error_model.h): the base measurement at the exact truth state must be
// zero, and the regressor forces of F (stationary_base_forces) must match the truth specific force.
// Also the per-cycle rate estimates of the calibrate runner (cycle mean + half-cycle extrapolation)
// against the exact rate at the measurement instant. Findings: docs/calibration-model.md.
#include <gtest/gtest.h>

#include <cstdio>

#include "calib/compensation.h"
#include "calib/error_model.h"
#include "chain_budget.h"

namespace rins::itest {
namespace {

constexpr double kUg = units::kUg_mps2;

struct Stage4 {
  double max_zv_mps = 0, max_zp_m = 0;          // base measurement at the exact state
  double max_df_imu_mps2 = 0, max_df_acc_mps2 = 0;  // model force - truth force
  double max_coriolis_pred_mps2 = 0;            // |2 (w_ie x w_tb) x r| (analytic difference)
  double max_w_end_err_radps = 0, max_vlever_err_mps = 0;  // runner's end-of-cycle rate estimate
  double max_w_end_err_static_radps = 0;
  long points = 0;
};

Stage4 run_stage4(const Vec3& lo, const Vec3& li) {
  const emu::Scenario s = quiet_scenario(lo, li);
  const emu::TruthModel truth(s);
  const double lat0 = s.site.lat_deg * units::kDeg_rad, lon0 = s.site.lon_deg * units::kDeg_rad;
  const double h0 = s.site.height_m;
  calib::BaseSite site;
  site.lat_rad = lat0;
  site.lon_rad = lon0;
  site.h_m = h0;
  ImuParams p;
  p.lever_outer_m = lo;
  p.lever_inner_m = li;
  calib::CompensationMatrices m;
  calib::make_compensation_matrices(p, &m);
  const double RMh = nav::meridian_radius_m(lat0) + h0, RNh = nav::prime_vertical_radius_m(lat0) + h0;
  const double Ts = s.sample_period_s(), T = kN * Ts;
  Stage4 r;
  const Vec3 w_ie_n = truth.omega_ie_n();
  // Every 5 ms cycle over the path (the cycles the filter sees).
  for (long c = static_cast<long>(s.path_start_s() / T) + 1; c * T <= s.total_duration_s(); ++c) {
    const double t = static_cast<double>(c) * T;
    const emu::TruthState st = truth.state(t);
    // (a) base measurement at the exact state
    calib::MeasurementPoint mp;
    mp.C_b_n = st.C_b_n;
    mp.v_n_mps = st.imu_velocity_n_mps;
    mp.lat_rad = lat0 + st.imu_offset_n_m.y() / RMh;
    mp.lon_rad = lon0 + st.imu_offset_n_m.x() / (RNh * std::cos(lat0));
    mp.h_m = h0 + st.imu_offset_n_m.z();
    mp.w_ib_b_radps = st.omega_ib_b_radps;
    calib::MeasVec z;
    calib::MeasMat H;
    calib::base_measurement(mp, site, m, &z, &H);
    r.max_zv_mps = std::max(r.max_zv_mps, z.head<3>().norm());
    r.max_zp_m = std::max(r.max_zp_m, z.tail<3>().norm());
    // (b) regressor forces vs truth (exact wdot_ib by central differences away from rate kinks)
    const double h = 1e-4;
    const emu::TruthState sa = truth.state(t - h), sb = truth.state(t + h);
    if (sa.outer.accel_radps2 == sb.outer.accel_radps2 && sa.inner.accel_radps2 == sb.inner.accel_radps2) {
      const Vec3 wdot = (sb.omega_ib_b_radps - sa.omega_ib_b_radps) / (2 * h);
      Vec3 f_imu, f_acc;
      calib::stationary_base_forces(st.C_b_n, mp.lat_rad, mp.h_m, st.omega_ib_b_radps, wdot, m, &f_imu, &f_acc);
      r.max_df_acc_mps2 = std::max(r.max_df_acc_mps2, (f_acc - st.f_b_mps2).norm());
      const Vec3 wie_b = st.C_b_n.transpose() * w_ie_n;
      r.max_coriolis_pred_mps2 =
          std::max(r.max_coriolis_pred_mps2, (2.0 * wie_b.cross(st.omega_tb_b_radps)).cross(lo + li).norm());
    }
    // (c) the runner's rate at the measurement instant: mean of the cycle + half-cycle extrapolation
    // with wdot from the two half-cycle means.
    const emu::Increment full = truth.interval_len(t - T, T);
    const emu::Increment h1 = truth.interval_len(t - T, 0.5 * T), h2 = truth.interval_len(t - 0.5 * T, 0.5 * T);
    const Vec3 w = full.dtheta_rad / T;
    const Vec3 wd = (h2.dtheta_rad / (0.5 * T) - h1.dtheta_rad / (0.5 * T)) / (0.5 * T);
    const Vec3 w_end = w + 0.5 * T * wd;
    const Vec3 dw = w_end - st.omega_ib_b_radps;
    const bool moving = st.omega_tb_b_radps.norm() > 0 || truth.state(t - T).omega_tb_b_radps.norm() > 0;
    if (moving) {
      r.max_w_end_err_radps = std::max(r.max_w_end_err_radps, dw.norm());
      r.max_vlever_err_mps = std::max(r.max_vlever_err_mps, dw.cross(lo).norm());
    } else {
      r.max_w_end_err_static_radps = std::max(r.max_w_end_err_static_radps, dw.norm());
    }
    ++r.points;
  }
  return r;
}

TEST(CalibModel, Stage4LeverArmGravityTerms) {
  const Vec3 lo(0.030, -0.020, 0.040), li(0.004, -0.003, 0.0025);  // paper-table2.toml lever arms
  const Stage4 r = run_stage4(lo, li);
  std::printf("[stage4] points %ld: |z_v| max %.3e m/s, |z_p| max %.3e m\n", r.points, r.max_zv_mps, r.max_zp_m);
  std::printf("  regressor force (accel point) - truth: max %.4f ug (central-difference wdot); size of the "
              "Coriolis term 2|(w_ie x w_tb) x r| max %.4f ug (cancels exactly against w_ib vs w_tb)\n",
              r.max_df_acc_mps2 / kUg, r.max_coriolis_pred_mps2 / kUg);
  std::printf("  runner end-of-cycle rate error: moving max %.3e rad/s (lever velocity %.3e m/s), static %.3e rad/s\n",
              r.max_w_end_err_radps, r.max_vlever_err_mps, r.max_w_end_err_static_radps);
  // Measured: 2.9e-14 m/s, 8.6e-10 m, 0.016 ug (the numerical wdot), 5.6e-11 rad/s.
  EXPECT_EQ(r.points, 360000);
  EXPECT_LT(r.max_zv_mps, 1e-9);
  EXPECT_LT(r.max_zp_m, 1e-6);
  // The Coriolis term is present in the truth (0.3 ug) and must be matched by the model (the w_ib
  // formulation of the model reproduces it exactly); a sign slip would show 0.6 ug.
  EXPECT_GT(r.max_coriolis_pred_mps2, 0.2 * kUg);
  EXPECT_LT(r.max_df_acc_mps2, 0.05 * kUg);
  EXPECT_LT(r.max_w_end_err_radps, 1e-9);
  EXPECT_LT(r.max_vlever_err_mps, 1e-10);
}

}  // namespace
}  // namespace rins::itest
