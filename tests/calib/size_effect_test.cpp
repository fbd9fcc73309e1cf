// Which size-effect parameters a rotation path determines (docs/calibration-model.md section 10): the
// information the position measurement gathers about the 43 states plus the six size-effect states
// (their columns of F: size_effect_rows): a Kalman covariance analysis of the linear error model (nav_error_rows,
// measurement_matrix) along the emulator's path kinematics, with the filter's default prior sigmas,
// white sensor noise and position sigma (no bias instability: a determinability check, not the
// filter's accuracy). States are scaled by their prior sigmas, so the result is the ratio posterior /
// prior sigma (1: nothing learnt).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "calib/error_model.h"
#include "calib/filter.h"
#include "common/units.h"
#include "emu/truth.h"

using namespace rins;
using namespace rins::calib;

namespace {

constexpr int kN = kNumStates;  // the 43 states and the six size-effect states
constexpr double kSizePriorSigma_m = 0.05;

Eigen::VectorXd sigma_ratio(const emu::Scenario& s) {
  const emu::TruthModel t(s);
  const CalibConfig cfg = default_calib_config(2.9e-8, 1.96e-5, 0.0, 0.0);
  ImuParams lin;  // linearisation point: perfect sensors, the scenario's lever arms
  lin.lever_outer_m = s.truth.lever_outer_m;
  lin.lever_inner_m = s.truth.lever_inner_m;
  CompensationMatrices m;
  make_compensation_matrices(lin, &m);
  Eigen::VectorXd sig(kN);
  sig.head<3>().setConstant(cfg.init_tilt_sigma_rad);
  sig(kPhiU) = cfg.init_heading_sigma_rad;
  sig.segment<3>(kDvE).setConstant(cfg.init_vel_sigma_mps);
  const double lat = s.site.lat_deg * units::kDeg_rad, lon = s.site.lon_deg * units::kDeg_rad;
  const double R = 6.4e6;
  sig(kDLat) = cfg.init_pos_sigma_m / R;
  sig(kDLon) = cfg.init_pos_sigma_m / (R * std::cos(lat));
  sig(kDHgt) = cfg.init_pos_sigma_m;
  for (int i = 0; i < kNumImuParams; ++i)
    sig(state_of_imu_param(i)) = imu_param_si(cfg.prior_sigma, i);
  sig.segment<kNumSizeParams>(kSizeBase).setConstant(kSizePriorSigma_m);

  // Kalman covariance at 10 Hz epochs (F at the epoch midpoint, Phi = I + F dt), white accelerometer
  // and gyro noise as process noise, the three position rows as measurements.
  const double dt = 0.1, t0 = s.path_start_s(), t1 = s.total_duration_s();
  const int steps = static_cast<int>((t1 - t0) / dt);
  Eigen::MatrixXd P = Eigen::MatrixXd::Identity(kN, kN);  // of the scaled states
  Eigen::MatrixXd Phi = Eigen::MatrixXd::Identity(kN, kN);
  Eigen::MatrixXd Fn(kNumNavStates, kN), Hn(3, kN);
  auto wdot = [&](double tc) { return Vec3((t.omega_ib_b(tc + 1e-4) - t.omega_ib_b(tc - 1e-4)) / 2e-4); };
  for (int k = 0; k < steps; ++k) {
    const double tc = t0 + (k + 0.5) * dt;
    ErrorModelPoint pt;
    pt.C_b_n = t.C_b_n(tc);
    pt.lat_rad = lat;
    pt.h_m = s.site.height_m;
    pt.w_ib_b_radps = t.omega_ib_b(tc);
    pt.wdot_ib_b_radps2 = wdot(tc);
    stationary_base_forces(pt.C_b_n, lat, pt.h_m, pt.w_ib_b_radps, pt.wdot_ib_b_radps2, m, &pt.f_b_mps2,
                           &pt.f1_b_mps2);
    NavRows F;
    nav_error_rows(pt, m, &F);
    SizeRows Fs;
    size_effect_rows(pt, &Fs);
    F.block<kNumNavStates, kNumSizeParams>(0, kSizeBase) = Fs;
    Fn = F;
    for (int r = 0; r < kNumNavStates; ++r) Fn.row(r) *= 1.0 / sig(r);
    Fn = Fn * sig.asDiagonal();
    Phi.setIdentity();
    Phi.topRows(kNumNavStates) += dt * Fn;
    P = (Phi * P * Phi.transpose()).eval();
    for (int a = 0; a < 3; ++a) {
      P(kPhiE + a, kPhiE + a) += cfg.gyro_arw_rad_per_sqrt_s * cfg.gyro_arw_rad_per_sqrt_s * dt / (sig(kPhiE + a) * sig(kPhiE + a));
      P(kDvE + a, kDvE + a) += cfg.accel_vrw_mps_per_sqrt_s * cfg.accel_vrw_mps_per_sqrt_s * dt / (sig(kDvE + a) * sig(kDvE + a));
    }
    const double te = t0 + (k + 1) * dt;
    MeasurementPoint mp;
    mp.C_b_n = t.C_b_n(te);
    mp.lat_rad = lat;
    mp.lon_rad = lon;
    mp.h_m = s.site.height_m;
    mp.w_ib_b_radps = t.omega_ib_b(te);
    mp.w_error_free = true;
    mp.wdot_ib_b_radps2 = wdot(te);
    MeasMat H;
    measurement_matrix(mp, m, &H);
    Hn = H.bottomRows<3>();
    Hn = Hn * sig.asDiagonal();
    for (int row = 0; row < 3; ++row) {  // sequential scalar updates
      const Eigen::RowVectorXd h = Hn.row(row);
      const Eigen::VectorXd Ph = P * h.transpose();
      const double S = h.dot(Ph) + cfg.pos_meas_sigma_m * cfg.pos_meas_sigma_m;
      P -= Ph * Ph.transpose() / S;
      P = (0.5 * (P + P.transpose())).eval();
    }
  }
  return P.diagonal().cwiseMax(0.0).cwiseSqrt();
}

const char* const kSizeNames[kNumSizeParams] = {"xy", "xz", "yx", "yz", "zx", "zy"};

}  // namespace

// Table 1 (rotations about body x, y and z): all six are determined, as the other calibration
// parameters are. Only inner-axis (body z) rotations: xy and yx (tangential term of wdot_z) are
// determined; xz and yz, which need rotations about body y or x, stay at their prior; zx and zy
// learn a little through w_x w_z and w_y w_z with the earth rate's body components (~0.1 ug).
TEST(CalibSizeEffect, Table1PathDeterminesAllSixInnerAxisOnlyTwo) {
  emu::Scenario s = emu::default_scenario();
  s.truth.lever_outer_m = Vec3(0.030, -0.020, 0.040);
  s.truth.lever_inner_m = Vec3(0.004, -0.003, 0.0025);
  const Eigen::VectorXd r = sigma_ratio(s);
  double worst_cal = 0.0;
  for (int st = kCalBase; st < kSizeBase; ++st)
    if (st < kLox || st > kRiz) worst_cal = std::max(worst_cal, r(st));
  std::printf("Table 1: worst posterior/prior sigma of the 34 parameters except the lever arms %.2e\n",
              worst_cal);
  for (int k = 0; k < kNumSizeParams; ++k) {
    std::printf("Table 1: size %s posterior sigma %.3g mm (ratio %.2e)\n", kSizeNames[k],
                r(kSizeBase + k) * kSizePriorSigma_m * 1e3, r(kSizeBase + k));
    EXPECT_LT(r(kSizeBase + k), 0.01) << kSizeNames[k];
  }
  emu::Scenario z = s;
  for (emu::Stage& st : z.path.stages) st.axis = emu::GimbalAxis::kInner;
  const Eigen::VectorXd rz = sigma_ratio(z);
  for (int k = 0; k < kNumSizeParams; ++k) {
    std::printf("inner axis only: size %s ratio %.2e\n", kSizeNames[k], rz(kSizeBase + k));
    if (k == kSizeXy || k == kSizeYx)
      EXPECT_LT(rz(kSizeBase + k), 0.01) << kSizeNames[k];
    else if (k == kSizeXz || k == kSizeYz)
      EXPECT_GT(rz(kSizeBase + k), 0.9) << kSizeNames[k];
    else  // zx, zy: only the earth rate's body x/y components times the inner rate (~0.1 ug)
      EXPECT_GT(rz(kSizeBase + k), 0.5) << kSizeNames[k];
  }
}

// The emulator's accelerometers at their own points ([imu] accel_offsets_m) and the firmware's
// six-parameter compensation agree: the per-accelerometer force, compensated with the six
// parameters of size_effect_from_offsets, is the force of one triad at the common point
// r + c (both axes moving, accelerating and cruising), to the accuracy of the sample midpoint.
TEST(CalibSizeEffect, CompensationWithTheSixParametersMovesEveryAccelerometerToTheCommonPoint) {
  emu::Scenario s = emu::default_scenario();
  s.truth.lever_outer_m = Vec3(0.030, -0.020, 0.040);
  s.truth.lever_inner_m = Vec3(0.004, -0.003, 0.0025);
  s.imu.accel_offset_m[0] = Vec3(0.020, 0.030, -0.010);
  s.imu.accel_offset_m[1] = Vec3(-0.040, 0.015, 0.050);
  s.imu.accel_offset_m[2] = Vec3(0.060, -0.025, 0.035);
  Vec3 c;
  SizeVec sz;
  size_effect_from_offsets(s.imu.accel_offset_m, &c, &sz);
  emu::Scenario sc = s;  // one triad at the common point
  sc.imu = emu::ImuLayout{};
  sc.truth.lever_inner_m += c;
  auto moving = [](const emu::Scenario& x) {
    auto t = std::make_unique<emu::TruthModel>(x, emu::MotionSource::kCommands);
    t->command_move(emu::GimbalAxis::kOuter, 100.0 * units::kDeg_rad, 20.0 * units::kDeg_rad, 10.0);
    t->command_move(emu::GimbalAxis::kInner, -250.0 * units::kDeg_rad, 30.0 * units::kDeg_rad, 10.4);
    return t;
  };
  const auto t = moving(s), tc = moving(sc);
  CompensationMatrices m;
  make_compensation_matrices(ImuParams{}, &m);
  set_size_effect(sz, &m);
  const double Ts = 1e-4;
  double largest = 0.0;
  for (double a : {10.3, 10.6, 10.95, 12.0, 14.9, 15.3, 19.7}) {
    const double mid = a + 0.5 * Ts;
    const Vec3 w = t->omega_ib_b(mid);
    const Vec3 wd = (t->omega_ib_b(mid + 1e-5) - t->omega_ib_b(mid - 1e-5)) / 2e-5;
    const Vec3 f_acc = t->interval_len(a, Ts).dv_mps / Ts;
    const Vec3 f_common = tc->interval_len(a, Ts).dv_mps / Ts;
    const Vec3 f = compensate_accel_lag_size(m, f_acc, w, wd);
    std::printf("t %.2f s: size effect %.2e, after compensation %.2e m/s^2\n", a,
                (f_acc - f_common).cwiseAbs().maxCoeff(), (f - f_common).cwiseAbs().maxCoeff());
    EXPECT_LT((f - f_common).cwiseAbs().maxCoeff(), 1e-8) << a;  // m/s^2
    largest = std::max(largest, (f_acc - f_common).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(largest, 1e-3);  // the size effect itself
}
