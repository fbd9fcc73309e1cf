// The filter algorithm against its own linear model: a Monte Carlo simulation of the error state
// (x_{k+1} = (I + F T) x_k + w, z = H x + v, with closed-loop feedback subtracted from the truth)
// over a rotating trajectory; the normalised estimation errors of the calibration states must have
// RMS ~ 1 (the covariance is honest when the model is right). Also: structured propagation ==
// dense propagation, and the scalar Joseph update == the textbook form.
#include <gtest/gtest.h>

#include <algorithm>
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

CovMat random_spd(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  CovMat A;
  for (int i = 0; i < kNumStates; ++i)
    for (int j = 0; j < kNumStates; ++j) A(i, j) = n(rng);
  CovMat P = A * A.transpose() / kNumStates;
  for (int i = 0; i < kNumStates; ++i) P(i, i) += 0.1;
  return P;
}

// The linear model's point and measurement matrix of one cycle on a still base whose gimbal turns the
// body at w_tb (body frame): C_mid / C_end the attitudes at the cycle's midpoint and end.
void cycle_model(const CalibrationFilter& f, const BaseSite& site, const nav::EarthState& es, const Mat3& C_mid,
                 const Mat3& C_end, const Vec3& w_tb, ErrorModelPoint* pt, MeasMat* H) {
  const Vec3 w = w_tb + C_mid.transpose() * es.omega_ie_n_radps;
  *pt = ErrorModelPoint();
  pt->C_b_n = C_mid;
  pt->lat_rad = site.lat_rad;
  pt->h_m = site.h_m;
  pt->w_ib_b_radps = w;
  stationary_base_forces(C_mid, site.lat_rad, site.h_m, w, Vec3::Zero(), f.matrices(), &pt->f_b_mps2,
                         &pt->f1_b_mps2);
  MeasurementPoint mp;
  mp.C_b_n = C_end;
  mp.lat_rad = site.lat_rad;
  mp.h_m = site.h_m;
  mp.w_ib_b_radps = w_tb + C_end.transpose() * es.omega_ie_n_radps;
  MeasVec z0;
  base_measurement(mp, site, f.matrices(), &z0, H);
}

// The truth's nav error after the filter's nav feedback (closed loop).
void apply_nav_feedback(const NavFeedback& fb, StateVec* x) {
  x->segment<3>(kPhiE) -= fb.phi_rad;
  x->segment<3>(kDvE) -= fb.dv_mps;
  (*x)(kDLat) -= fb.dlat_rad;
  (*x)(kDLon) -= fb.dlon_rad;
  (*x)(kDHgt) -= fb.dh_m;
}

}  // namespace

// The structured step (the nav rows of Phi only, their all-zero columns skipped, the nav block's
// upper half mirrored) equals the dense 43x43 Phi P Phi^T, with a dense Phi and with zero columns
// (the lever-arm columns of a real epoch's B); and it is its own column-block split.
TEST(CalibFilter, StructuredPropagationEqualsDense) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  const CovMat P0 = random_spd(rng);
  for (int zero_cols = 0; zero_cols < 2; ++zero_cols) {
    PhiA A;
    PhiB B;
    for (int i = 0; i < kNumNavStates; ++i) {
      for (int j = 0; j < kNumNavStates; ++j) A(i, j) = (i == j ? 1.0 : 0.0) + 0.05 * n(rng);
      for (int j = 0; j < kNumCalStates; ++j) B(i, j) = 0.1 * n(rng);
    }
    if (zero_cols == 1) {  // zero columns and a unit column (A's longitude column)
      B.middleCols<3>(kLox - kCalBase).setZero();
      B.col(kAkwy - kCalBase).setZero();
      A.col(kDHgt).setZero();
      A.col(kDLon).setZero();
      A(kDLon, kDLon) = 1.0;
    }
    CovMat Ps = P0, Pd = P0;
    CalibrationFilter::propagate_structured(A, B, &Ps);
    CalibrationFilter::propagate_dense(A, B, &Pd);
    EXPECT_LT((Ps - Pd).cwiseAbs().maxCoeff() / Pd.cwiseAbs().maxCoeff(), 1e-12) << zero_cols;
    // The nav rows and columns are written mirrored (P_cc, untouched, is P0's).
    EXPECT_TRUE(Ps.topRows<kNumNavStates>() == Ps.leftCols<kNumNavStates>().transpose()) << zero_cols;
    // The same pieces with other column blocks give the same bits (the sums run over k in order).
    PhiRows Phin;
    Phin << A, B;
    CalibrationFilter::PhiColumns cols;
    CalibrationFilter::phi_column_kinds(Phin, &cols);
    EXPECT_EQ(cols.kind[kLox], zero_cols == 0 ? CalibrationFilter::kColGeneral : CalibrationFilter::kColZero);
    EXPECT_EQ(cols.kind[kDLon], zero_cols == 0 ? CalibrationFilter::kColGeneral : static_cast<signed char>(kDLon));
    EXPECT_EQ(cols.n_general, zero_cols == 0 ? kNumStates : kNumStates - 6);
    EXPECT_EQ(cols.n_unit, zero_cols == 0 ? 0 : 1);
    PhiRows T;
    for (int c = 0; c < kNumStates; ++c) CalibrationFilter::phi_rows_times_cov(Phin, cols, P0, c, c + 1, &T);
    CovMat Pc = P0;
    CalibrationFilter::propagate_write_back(Phin, cols, T, &Pc);
    EXPECT_TRUE(Pc == Ps) << zero_cols;
  }
}

TEST(CalibFilter, ScalarJosephUpdateEqualsTextbook) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  CovMat P = random_spd(rng);
  const CovMat P0 = P;
  MatRC<1, kNumStates> h = MatRC<1, kNumStates>::Zero();
  int cols[5] = {0, 4, 9, 20, 42};
  for (int c : cols) h(0, c) = n(rng);
  StateVec x = StateVec::Zero();
  const double r = 0.3, z = 0.7;
  double nis = 0.0;
  ASSERT_TRUE(CalibrationFilter::joseph_scalar_update(&P, &x, h, cols, 5, z, r, 1e9, &nis));
  const double s = (h * P0 * h.transpose())(0, 0) + r;
  const StateVec k = P0 * h.transpose() / s;
  const CovMat IKH = CovMat::Identity() - k * h;
  const CovMat Pj = IKH * P0 * IKH.transpose() + r * k * k.transpose();
  EXPECT_LT((P - Pj).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((x - k * z).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(nis, z * z / s, 1e-12);
}


// The two lever arms enter the data only through their sum: with the real F and H on a profile
// rotating about body z at 20 deg/s, the filter must determine l + r in x and y, keep each individual
// arm at the conditional prior sigma sqrt(var_l var_r / (var_l + var_r)) with correlation -> -1, and
// (no information) not feed back calibration states whose sigma is still above 20 % of the prior.
TEST(CalibFilter, LeverArmSplitStaysAtItsPriorAndOnlyTheSumIsDetermined) {
  const double L = 28.2 * units::kDeg_rad, h = 50.0, T = 0.005;
  CalibConfig cfg = default_calib_config(2.9e-8, 9.8e-6, 0.0, 0.0);
  cfg.time_sliced = false;
  cfg.use_velocity_measurement = true;  // the split projection with both rows (1.7 mm sum in 60 s)
  BaseSite site;
  site.lat_rad = L;
  site.h_m = h;
  auto f = std::make_unique<CalibrationFilter>();
  ImuParams est;
  f->init(cfg, est, site);
  const nav::EarthState es = nav::earth_state(L, h, Vec3::Zero());
  const double rate = 20.0 * units::kDeg_rad;
  double psi = 0.0;
  Vec3 w_prev = Vec3::Zero();
  bool first = true;
  for (int k = 0; k < static_cast<int>(60.0 / T); ++k) {
    psi += rate * T;
    const Mat3 C = nav::rot_z(psi).transpose();  // body rotating about the (vertical) z axis
    const Vec3 w = Vec3(0, 0, rate) + C.transpose() * es.omega_ie_n_radps;
    ErrorModelPoint pt;
    pt.C_b_n = C;
    pt.lat_rad = L;
    pt.h_m = h;
    pt.w_ib_b_radps = w;
    pt.wdot_ib_b_radps2 = first ? Vec3::Zero() : Vec3((w - w_prev) / T);
    first = false;
    w_prev = w;
    stationary_base_forces(C, L, h, w, pt.wdot_ib_b_radps2, f->matrices(), &pt.f_b_mps2, &pt.f1_b_mps2);
    MeasurementPoint mp;
    mp.C_b_n = C;
    mp.lat_rad = L;
    mp.h_m = h;
    mp.w_ib_b_radps = w;
    MeasVec z;
    MeasMat H;
    base_measurement(mp, site, f->matrices(), &z, &H);
    f->on_cycle_isr_z(pt, MeasVec::Zero(), H, T);
  }
  const CovMat& P = f->covariance();
  const double s_cond = std::sqrt(0.5) * 30.0 * units::kMm_m;  // 30 mm priors on both arms
  for (int i = 0; i < 2; ++i) {  // x, y: excited by the rotation about z
    const int a = kLox + i, b = kRix + i;
    const double sa = std::sqrt(P(a, a)), sb = std::sqrt(P(b, b));
    const double sum = std::sqrt(P(a, a) + P(b, b) + 2 * P(a, b));
    EXPECT_NEAR(sa, s_cond, 0.02 * s_cond) << i;
    EXPECT_NEAR(sb, s_cond, 0.02 * s_cond) << i;
    EXPECT_LT(P(a, b) / (sa * sb), -0.99) << i;
    EXPECT_LT(sum, 3e-3) << i;  // the sum is determined (prior 42 mm; 1.7 mm after 60 s)
  }
  // z arm: not excited by a rotation about z: sum sigma still near its prior (42 mm)
  EXPECT_GT(std::sqrt(P(kLoz, kLoz) + P(kRiz, kRiz) + 2 * P(kLoz, kRiz)), 0.02);
  // nothing learnt about gyro scale y (not excited): not fed back, estimate unchanged
  EXPECT_GT(std::sqrt(P(kGk22, kGk22)), 0.2 * 1500e-6);
}

// Gating policy: a velocity error jump of 20 mm/s (a divergence: far beyond the converged P) is
// gated epoch after epoch; after gated_epochs_divergence such epochs the nav block is re-opened
// once, the jump is then accepted and corrected, and no scalar is gated afterwards.
TEST(CalibFilter, RunOfGatedEpochsIsTreatedAsDivergence) {
  const double L = 28.2 * units::kDeg_rad, h = 50.0, T = 0.005;
  CalibConfig cfg = default_calib_config(2.9e-8, 9.8e-6, 0.0, 0.0);
  cfg.use_velocity_measurement = true;  // a velocity jump is seen at once by the velocity rows
  BaseSite site;
  site.lat_rad = L;
  site.h_m = h;
  auto f = std::make_unique<CalibrationFilter>();
  f->init(cfg, ImuParams(), site);
  const nav::EarthState es = nav::earth_state(L, h, Vec3::Zero());
  StateVec x = StateVec::Zero();
  uint32_t gated_at_end_of_jump = 0;
  for (int k = 0; k < static_cast<int>(60.0 / T); ++k) {
    if (k == static_cast<int>(30.0 / T)) x(kDvE) += 0.02;  // the jump
    ErrorModelPoint pt;
    MeasMat H;
    cycle_model(*f, site, es, Mat3::Identity(), Mat3::Identity(), Vec3::Zero(), &pt, &H);
    NavRows F;
    nav_error_rows(pt, f->matrices(), &F);
    x.head<kNumNavStates>() += T * F * x;
    if (f->on_cycle_isr_z(pt, H * x, H, T)) apply_nav_feedback(f->feedback(), &x);
    f->background_slice();
    if (k == static_cast<int>(40.0 / T)) gated_at_end_of_jump = f->diagnostics().gated;
  }
  const CalibDiagnostics& d = f->diagnostics();
  std::printf("gated %u (after 40 s %u), divergence_inflations %u, final dvE %.3g m/s\n", d.gated,
              gated_at_end_of_jump, d.divergence_inflations, x(kDvE));
  EXPECT_EQ(d.divergence_inflations, 1u);
  EXPECT_GE(d.gated, static_cast<uint32_t>(cfg.gated_epochs_divergence));
  EXPECT_EQ(d.gated, gated_at_end_of_jump);  // nothing gated in the last 20 s
  EXPECT_LT(std::fabs(x(kDvE)), 1e-4);       // the jump was absorbed
}

// The bias-instability model (FlickerModel): white noise + random walk, each term alone on the
// flicker floor (0.664 B)^2 at its own averaging time; their Allan variance N^2 / tau + q tau / 3 is
// smallest at sqrt(white_crossing_s rw_crossing_s) with 2 sqrt(white_crossing_s / rw_crossing_s)
// of the floor; with B = 0 the noise is the sensor's own ARW / VRW.
TEST(CalibFilter, BiasInstabilityModelMeetsTheFlickerAllanFloorAtItsCrossings) {
  const double arw = 2.9e-8, vrw = 1.96e-5, bg = 1.5e-9, ba = 5e-6;  // SI
  const CalibConfig c0 = default_calib_config(arw, vrw, 0.0, 0.0);
  EXPECT_DOUBLE_EQ(c0.gyro_arw_rad_per_sqrt_s, arw);
  EXPECT_DOUBLE_EQ(c0.accel_vrw_mps_per_sqrt_s, vrw);
  EXPECT_EQ(c0.gyro_bias_rw_radps_per_sqrt_s, 0.0);
  EXPECT_EQ(c0.accel_bias_rw_mps2_per_sqrt_s, 0.0);
  const FlickerModel models[] = {kGyroFlickerModel, kAccelFlickerModel, {20.0, 80.0}, {100.0, 100.0}};
  for (const FlickerModel& m : models) {
    const CalibConfig c = default_calib_config(arw, vrw, bg, ba, m, m);
    struct Axis {
      double white2, base2, rw, floor2;
    } axes[2] = {{c.gyro_arw_rad_per_sqrt_s * c.gyro_arw_rad_per_sqrt_s, arw * arw,
                  c.gyro_bias_rw_radps_per_sqrt_s, std::pow(0.664 * bg, 2)},
                 {c.accel_vrw_mps_per_sqrt_s * c.accel_vrw_mps_per_sqrt_s, vrw * vrw,
                  c.accel_bias_rw_mps2_per_sqrt_s, std::pow(0.664 * ba, 2)}};
    for (const Axis& a : axes) {
      auto white2 = [&](double tau_s) { return (a.white2 - a.base2) / tau_s; };
      auto rw2 = [&](double tau_s) { return a.rw * a.rw * tau_s / 3.0; };
      EXPECT_NEAR(white2(m.white_crossing_s) / a.floor2, 1.0, 1e-9);
      EXPECT_NEAR(rw2(m.rw_crossing_s) / a.floor2, 1.0, 1e-9);
      double min_ratio = 1e300, tau_min_s = 0.0;
      for (double tau_s = 0.1; tau_s < 1e5; tau_s *= 1.001) {
        const double r = (white2(tau_s) + rw2(tau_s)) / a.floor2;
        if (r < min_ratio) {
          min_ratio = r;
          tau_min_s = tau_s;
        }
      }
      const double expect_min = 2.0 * std::sqrt(m.white_crossing_s / m.rw_crossing_s);
      EXPECT_NEAR(min_ratio, expect_min, 1e-6 * expect_min);
      EXPECT_NEAR(tau_min_s, std::sqrt(m.white_crossing_s * m.rw_crossing_s),
                  2e-3 * tau_min_s);  // the grid's step
    }
  }
}

// Relinearisation (request_relinearisation, docs/calibration-model.md section 8) on a base turning the
// body 90 deg about x, z and y in turn (20 deg/s), a vertical accelerometer bias and a gyro bias in
// the truth (the linear model's own error state, closed loop): at the epoch after the request the
// residuals whose feedback is due go into the estimates, the others are dropped, and the covariance
// is exactly a freshly initialised filter's (prior and initial nav sigmas, no correlations); the
// filter then estimates the bias again from the data after it.
TEST(CalibFilter, RelinearisationRestartsFromThePriorAroundTheEstimates) {
  const double L = 28.2 * units::kDeg_rad, h = 50.0, T = 0.005;
  CalibConfig cfg = default_calib_config(2.9e-8, 9.8e-6, 0.0, 0.0);
  BaseSite site;
  site.lat_rad = L;
  site.h_m = h;
  auto f = std::make_unique<CalibrationFilter>();
  auto fresh = std::make_unique<CalibrationFilter>();
  f->init(cfg, ImuParams(), site);
  const nav::EarthState es = nav::earth_state(L, h, Vec3::Zero());
  StateVec x = StateVec::Zero();  // the truth's error state, closed loop
  x(kAbz) = 300e-6 * 9.80665;     // 300 ug
  x(kGbz) = 0.05 * units::kDph_radps;
  const int kBaz = imu_param_index("accel.bias.z");
  ImuParams applied_before, applied_pre, total_before;
  bool done = false;
  int after = 0;
  Mat3 C = Mat3::Identity();
  for (int k = 0; k < static_cast<int>(160.0 / T); ++k) {
    if (k == static_cast<int>(70.0 / T)) f->request_relinearisation();
    const double t = k * T;
    Vec3 w_tb = Vec3::Zero();  // turns of 4.5 s at 10 s, 30 s, 50 s
    for (int a = 0; a < 3; ++a)
      if (t >= 10.0 + 20.0 * a && t < 14.5 + 20.0 * a) w_tb[a == 0 ? 0 : (a == 1 ? 2 : 1)] = 20.0 * units::kDeg_rad;
    const Mat3 C_mid = C * nav::dcm_from_rotvec(0.5 * T * w_tb);
    C = C * nav::dcm_from_rotvec(T * w_tb);
    ErrorModelPoint pt;
    MeasMat H;
    cycle_model(*f, site, es, C_mid, C, w_tb, &pt, &H);
    NavRows F;
    nav_error_rows(pt, f->matrices(), &F);
    x.head<kNumNavStates>() += T * F * x;
    const uint32_t relin_before = f->diagnostics().relinearisations;
    if (relin_before == 0u) {
      applied_pre = f->estimate();
      total_before = f->estimate_total();
    }
    if (f->on_cycle_isr_z(pt, H * x, H, T)) {
      const NavFeedback& fb = f->feedback();
      apply_nav_feedback(fb, &x);
      if (fb.params_changed) {  // the estimate moved: the truth's residual error shrinks by as much
        for (int i = 0; i < kNumImuParams; ++i) {
          const int s = state_of_imu_param(i);
          if (s >= 0) x(s) -= imu_param_si(f->estimate(), i) - imu_param_si(applied_before, i);
        }
        applied_before = f->estimate();
      }
      if (done && after == 0) {
        after = k;
        // Nothing pending; some residuals were fed back (the estimate moved), the unobserved ones
        // dropped (a residual was pending, estimate_total() != estimate(), and the estimate stayed).
        int fed = 0, dropped = 0;
        for (int i = 0; i < kNumImuParams; ++i) {
          const double e = imu_param_si(f->estimate(), i);
          EXPECT_EQ(e, imu_param_si(f->estimate_total(), i)) << i;
          const double tb = imu_param_si(total_before, i), ab = imu_param_si(applied_pre, i);
          if (e != ab) ++fed;
          if (tb != ab && e == ab) ++dropped;
        }
        EXPECT_GT(fed, 0);
        EXPECT_GT(dropped, 0);
      }
    }
    f->background_slice();
    if (relin_before == 0u && f->diagnostics().relinearisations == 1u) {
      done = true;
      fresh->init(cfg, ImuParams(), site);
      EXPECT_TRUE(f->covariance() == fresh->covariance());  // bit for bit
    }
  }
  ASSERT_TRUE(done);
  ASSERT_GT(after, 0);
  EXPECT_EQ(f->diagnostics().relinearisations, 1u);
  // 90 s of noise-free data after it: every estimate within 3 sigma of the truth, and the data
  // determine gyro.bias.x again (sigma below half the prior; y and z need more than this path).
  for (int i = 0; i < kNumImuParams; ++i) {
    const double truth =
        i == kBaz ? 300e-6 * 9.80665 : (i == imu_param_index("gyro.bias.z") ? 0.05 * units::kDph_radps : 0.0);
    EXPECT_LT(std::fabs(imu_param_si(f->estimate_total(), i) - truth), 3.0 * f->param_sigma(i)) << i;
  }
  EXPECT_LT(f->param_sigma(0), 0.5 * imu_param_si(cfg.prior_sigma, 0));
}
