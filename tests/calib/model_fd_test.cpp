// Issue 5 "must show" 1: every block of F (rows phi, dv, dp) and H agrees with central finite
// differences of the non-linear ENU mechanization (written here independently of the filter) and of
// the non-linear measurement, with the sensor compensation of firmware/calib in the loop (so the
// calibration blocks are the derivatives through the real compensation code).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "calib/compensation.h"
#include "calib/error_model.h"
#include "calib/states.h"
#include "common/units.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;
using namespace rins::calib;

namespace {

Vec3 vee(const Mat3& S) {
  const Mat3 A = 0.5 * (S - S.transpose());
  return Vec3(A(2, 1), A(0, 2), A(1, 0));
}

// Nominal truth of the FD point (deliberately generic: moving, rotating, accelerating).
struct Nominal {
  Mat3 C;
  Vec3 v = Vec3(0.3, -0.2, 0.05);
  double L = 28.2 * units::kDeg_rad, lam = 112.99 * units::kDeg_rad, h = 50.0;
  Vec3 w = Vec3(0.2, -0.3, 0.25);
  Vec3 wd = Vec3(0.5, -0.4, 0.3);
  Vec3 fO = Vec3(1.2, -0.7, 9.6);
  ImuParams p;  // true parameters
  // True offsets of accelerometer x, y, z from the triad centre, perpendicular to its own axis
  // (docs/calibration-model.md section 10); zero: all at the triad centre.
  Vec3 rho[3] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  Nominal() {
    C = nav::dcm_from_rotvec(Vec3(0.3, -1.1, 2.0));
    using namespace units;
    p.S_g << 637.6e-6, 0, 0, 219.2 * kArcsec_rad, 679e-6, 0, -165.6 * kArcsec_rad,
        669 * kArcsec_rad, 531.2e-6;
    p.b_g_radps = Vec3(-0.0176, 0.0309, 0.0843) * kDph_radps;
    p.S_a << 126e-6, 547 * kArcsec_rad, 448 * kArcsec_rad, 92.6 * kArcsec_rad, 158e-6,
        -308 * kArcsec_rad, 188.7 * kArcsec_rad, 407 * kArcsec_rad, 646.1e-6;
    p.b_a_mps2 = Vec3(423.71, -808.47, 687.36) * kUg_mps2;
    p.K2_mps2 = Vec3(20, -15, 30) * kUg_mps2;
    p.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112);
    p.lever_outer_m = Vec3(20, -15, 30) * kMm_m;
    p.lever_inner_m = Vec3(5, 8, -6) * kMm_m;
    p.accel_lag_s = 0.1 * kMs_s;
  }
};

// Truth sensor model (rate form): gyro forward model; accelerometer at r = lever_inner from the IMU
// centre, data lagged by dt (df_b/dt = -w x f_b), forward model of interfaces.md section 3.
// indep_rate: the Kw term of the truth responds to the rate at the accelerometers' time t - dt
// (w - dt wd), as the commanded-rate compensation assumes (kw_rate_independent / w_error_free).
void sensors(const Nominal& n, Vec3* w_m, Vec3* wd_m, Vec3* f_m, bool indep_rate = false) {
  const ImuParams& p = n.p;
  const Mat3 I = Mat3::Identity();
  *w_m = (I + p.S_g) * n.w + p.b_g_radps;
  *wd_m = (I + p.S_g) * n.wd;
  Vec3 fP;
  for (int i = 0; i < 3; ++i) {  // accelerometer i senses component i of the force at its own point
    const Vec3 r = p.lever_inner_m + n.rho[i];
    fP[i] = (n.fO + n.wd.cross(r) + n.w.cross(n.w.cross(r)))[i];
  }
  const Vec3 fl = fP + p.accel_lag_s * n.w.cross(fP);
  const double g02 = units::kG0_mps2 * units::kG0_mps2;
  *f_m = (I + p.S_a) * fl + p.b_a_mps2 + p.K2_mps2.cwiseProduct(fl.cwiseProduct(fl)) / g02 +
         p.Kw_mps2_per_radps.cwiseProduct(indep_rate ? Vec3(n.w - p.accel_lag_s * n.wd) : n.w);
}

struct Computed {
  Mat3 C;
  Vec3 v;
  double L, lam, h;
  Vec3 w, wd, f1, f;
  CompensationMatrices m;
};

// The six size-effect parameters of the truth offsets (kSizeXy .. kSizeZy order).
SizeVec true_size(const Nominal& n) {
  SizeVec s;
  s << n.rho[0].y(), n.rho[0].z(), n.rho[1].x(), n.rho[1].z(), n.rho[2].x(), n.rho[2].y();
  return s;
}

// ds: residuals (true - estimate) of the size-effect parameters.
Computed computed_from_error(const Nominal& n, const VecN<kNumStates>& e, bool indep_rate = false,
                             const SizeVec& ds = SizeVec::Zero()) {
  Computed c;
  c.C = nav::dcm_from_rotvec(-Vec3(e.segment<3>(kPhiE))) * n.C;
  c.v = n.v + e.segment<3>(kDvE);
  c.L = n.L + e(kDLat);
  c.lam = n.lam + e(kDLon);
  c.h = n.h + e(kDHgt);
  ImuParams est = n.p;
  for (int i = 0; i < kNumImuParams; ++i)
    imu_param_si(est, i) -= e(state_of_imu_param(i));  // residual = true - estimate
  make_compensation_matrices(est, &c.m);
  set_size_effect(true_size(n) - ds - e.segment<kNumSizeParams>(kSizeBase), &c.m);
  Vec3 w_m, wd_m, f_m;
  sensors(n, &w_m, &wd_m, &f_m, indep_rate);
  c.w = compensate_gyro_rate(c.m, w_m);
  c.wd = c.m.Gg * wd_m;
  // Independent (commanded) rate for the Kw term, evaluated at t - dt_hat.
  c.f1 = compensate_accel_point(c.m, f_m, indep_rate ? Vec3(n.w - est.accel_lag_s * n.wd) : c.w);
  c.f = compensate_accel_lag_size(c.m, c.f1, c.w, c.wd);
  return c;
}

struct Rates {
  Mat3 Cdot;
  Vec3 vdot, pdot;
};

Rates mech(const Mat3& C, const Vec3& v, double L, double h, const Vec3& w, const Vec3& f) {
  const nav::EarthState es = nav::earth_state(L, h, v);
  Rates r;
  r.Cdot = C * skew(w) - skew(es.omega_in_n_radps) * C;
  r.vdot = C * f - (2.0 * es.omega_ie_n_radps + es.omega_en_n_radps).cross(v) + es.g_n_mps2;
  r.pdot = nav::position_rate(L, h, v);
  return r;
}

VecN<kNumNavStates> error_rate(const Nominal& n, const VecN<kNumStates>& e, bool indep_rate = false,
                               const SizeVec& ds = SizeVec::Zero()) {
  const Computed c = computed_from_error(n, e, indep_rate, ds);
  const Rates rc = mech(c.C, c.v, c.L, c.h, c.w, c.f);
  const Rates rt = mech(n.C, n.v, n.L, n.h, n.w, n.fO);
  const Mat3 E = c.C * n.C.transpose();
  const Mat3 Edot = rc.Cdot * n.C.transpose() + c.C * rt.Cdot.transpose();
  VecN<kNumNavStates> d;
  d.segment<3>(kPhiE) = -vee(Edot * E.transpose());
  d.segment<3>(kDvE) = rc.vdot - rt.vdot;
  d.segment<3>(kDLat) = rc.pdot - rt.pdot;
  return d;
}

// error_free_rate: the lever-arm velocity uses the true (commanded) rate and angular acceleration,
// and the lag terms of base_measurement are active.
MeasVec measurement(const Nominal& n, const VecN<kNumStates>& e, const BaseSite& site,
                    bool error_free_rate = false, const SizeVec& ds = SizeVec::Zero()) {
  const Computed c = computed_from_error(n, e, error_free_rate, ds);
  MeasurementPoint mp;
  mp.C_b_n = c.C;
  mp.v_n_mps = c.v;
  mp.lat_rad = c.L;
  mp.lon_rad = c.lam;
  mp.h_m = c.h;
  mp.w_ib_b_radps = error_free_rate ? n.w : c.w;
  mp.w_error_free = error_free_rate;
  mp.wdot_ib_b_radps2 = n.wd;
  MeasVec z;
  MeasMat H;
  base_measurement(mp, site, c.m, &z, &H);
  return z;
}

double step_of(int s) {
  if (s >= kSizeBase) return 1e-3;
  if (s <= kPhiU) return 1e-5;
  if (s <= kDvU) return 1e-3;
  if (s <= kDLon) return 1e-7;
  if (s == kDHgt) return 1.0;
  if (s <= kGk33) return 1e-5;
  if (s <= kGbz) return 1e-7;
  if (s <= kAk33) return 1e-5;
  if (s <= kAq2z) return 1e-4;
  if (s <= kAkwz) return 1e-3;
  if (s <= kRiz) return 1e-3;
  return 1e-5;
}

// Column groups of the state vector (the paper's blocks).
struct Group {
  const char* name;
  int first, count;
};
const Group kCols[] = {{"phi", kPhiE, 3},   {"dv", kDvE, 3},     {"dp", kDLat, 3},
                       {"X_g", kGk11, 9},   {"X_a", kAk11, 18},  {"dl_outer", kLox, 3},
                       {"dr_inner", kRix, 3}, {"dt_a", kDta, 1}, {"size", kSizeBase, kNumSizeParams}};

template <int R>
void compare_blocks(const MatRC<R, kNumStates>& An, const MatRC<R, kNumStates>& Fd,
                    const Group* rows, int nrows, int* nonzero_blocks) {
  for (int gi = 0; gi < nrows; ++gi)
    for (const Group& gc : kCols) {
      const Eigen::MatrixXd a = An.block(rows[gi].first, gc.first, rows[gi].count, gc.count);
      const Eigen::MatrixXd d = Fd.block(rows[gi].first, gc.first, rows[gi].count, gc.count);
      const double dn = d.cwiseAbs().maxCoeff();
      const double an = a.cwiseAbs().maxCoeff();
      const double err = (a - d).cwiseAbs().maxCoeff();
      if (dn == 0.0 && an == 0.0) continue;
      ++*nonzero_blocks;
      const double rel = err / std::max(dn, an);
      std::printf("block %-4s x %-8s  max|FD| %.3e  rel.err %.2e\n", rows[gi].name, gc.name, dn, rel);
      EXPECT_LT(rel, 1e-4) << rows[gi].name << " x " << gc.name;
    }
}

// F of nav_error_rows at the nominal point vs central differences of error_rate (all 43 columns).
// commanded: the configuration of the emulated board (Kw rate from the commanded profile at t - dt_a).
ErrorModelPoint point_of(const Nominal& n, bool commanded, const Computed& c0) {
  ErrorModelPoint pt;
  pt.C_b_n = n.C;
  pt.v_n_mps = n.v;
  pt.lat_rad = n.L;
  pt.h_m = n.h;
  pt.w_ib_b_radps = commanded ? n.w : c0.w;
  pt.wdot_ib_b_radps2 = commanded ? n.wd : c0.wd;
  pt.f1_b_mps2 = c0.f1;
  pt.f_b_mps2 = c0.f;
  if (commanded) {
    pt.kw_rate_independent = true;
    pt.w_kw_b_radps = n.w - n.p.accel_lag_s * n.wd;
    pt.wdot_kw_b_radps2 = n.wd;
  }
  return pt;
}

NavRows check_system_fd(const Nominal& n, bool commanded, int min_nonzero_blocks) {
  const VecN<kNumStates> e0 = VecN<kNumStates>::Zero();
  const Computed c0 = computed_from_error(n, e0, commanded);
  const ErrorModelPoint pt = point_of(n, commanded, c0);
  NavRows F;
  nav_error_rows(pt, c0.m, &F);
  SizeRows Fs;  // the size-effect columns (CalibModel::kPaperSize)
  size_effect_rows(pt, &Fs);
  F.block<kNumNavStates, kNumSizeParams>(0, kSizeBase) = Fs;
  NavRows Fd;
  for (int s = 0; s < kNumStates; ++s) {
    VecN<kNumStates> ep = e0, em = e0;
    const double hs = step_of(s);
    ep(s) += hs;
    em(s) -= hs;
    Fd.col(s) = (error_rate(n, ep, commanded) - error_rate(n, em, commanded)) / (2.0 * hs);
  }
  const Group rows[] = {{"phi", kPhiE, 3}, {"dv", kDvE, 3}, {"dp", kDLat, 3}};
  int nonzero = 0;
  compare_blocks<kNumNavStates>(F, Fd, rows, 3, &nonzero);
  EXPECT_GE(nonzero, min_nonzero_blocks);
  // No error dynamics depend on longitude: the column is exactly zero (the filter's Phi
  // accumulation skips it), and so is its finite difference.
  EXPECT_EQ(F.col(kDLon).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT(Fd.col(kDLon).cwiseAbs().maxCoeff(), 1e-12);
  return F;
}

// H of base_measurement at the nominal point vs central differences of measurement().
MeasMat check_measurement_fd(const Nominal& n, bool error_free_rate, int min_nonzero_blocks) {
  BaseSite site;
  site.lat_rad = n.L - 1e-7;
  site.lon_rad = n.lam + 2e-7;
  site.h_m = n.h - 0.3;
  const VecN<kNumStates> e0 = VecN<kNumStates>::Zero();
  const Computed c0 = computed_from_error(n, e0, error_free_rate);
  MeasurementPoint mp;
  mp.C_b_n = n.C;
  mp.v_n_mps = n.v;
  mp.lat_rad = n.L;
  mp.lon_rad = n.lam;
  mp.h_m = n.h;
  mp.w_ib_b_radps = error_free_rate ? n.w : c0.w;
  mp.w_error_free = error_free_rate;
  mp.wdot_ib_b_radps2 = n.wd;
  MeasVec z;
  MeasMat H;
  base_measurement(mp, site, c0.m, &z, &H);
  MeasMat Hd;
  for (int s = 0; s < kNumStates; ++s) {
    VecN<kNumStates> ep = e0, em = e0;
    const double hs = step_of(s);
    ep(s) += hs;
    em(s) -= hs;
    Hd.col(s) = (measurement(n, ep, site, error_free_rate) - measurement(n, em, site, error_free_rate)) /
                (2.0 * hs);
  }
  const Group rows[] = {{"vel", 0, 3}, {"pos", 3, 3}};
  int nonzero = 0;
  compare_blocks<6>(H, Hd, rows, 2, &nonzero);
  EXPECT_GE(nonzero, min_nonzero_blocks);
  return H;
}

}  // namespace

TEST(CalibModelFD, SystemMatrixMatchesFiniteDifferences) {
  check_system_fd(Nominal(), false, 14);  // F11 F12 F13 F14 F21 F22 F23 F24 F25 F27 F28 F32 F33, size
}

TEST(CalibModelFD, MeasurementMatrixMatchesFiniteDifferences) {
  check_measurement_fd(Nominal(), false, 8);  // H11 I H13 H14 H16 | H21 H23 H26
}

namespace {
// The base site at the nominal point and the nominal compensation.
void nominal_site(const Nominal& n, BaseSite* site, CompensationMatrices* m) {
  site->lat_rad = n.L;
  site->lon_rad = n.lam;
  site->h_m = n.h;
  make_compensation_matrices(n.p, m);
}
}  // namespace

TEST(CalibModel, MeasurementIsZeroForAPerfectSystemWhileRotating) {
  // IMU centre on the rotating gimbal: v = C (w_eb x l), position = site + C l (ENU offset).
  const Nominal n;
  BaseSite site;
  CompensationMatrices m;
  nominal_site(n, &site, &m);
  const nav::EarthState es = nav::earth_state(n.L, n.h, Vec3::Zero());
  const Vec3 w_eb = n.w - n.C.transpose() * es.omega_ie_n_radps;
  const Vec3 l_n = n.C * n.p.lever_outer_m;
  MeasurementPoint mp;
  mp.C_b_n = n.C;
  mp.v_n_mps = n.C * w_eb.cross(n.p.lever_outer_m);
  mp.lat_rad = n.L + l_n.y() / (nav::meridian_radius_m(n.L) + n.h);
  mp.lon_rad = n.lam + l_n.x() / ((nav::prime_vertical_radius_m(n.L) + n.h) * std::cos(n.L));
  mp.h_m = n.h + l_n.z();
  mp.w_ib_b_radps = n.w;
  MeasVec z;
  MeasMat H;
  base_measurement(mp, site, m, &z, &H);
  EXPECT_LT(z.head<3>().cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT(z.tail<3>().cwiseAbs().maxCoeff(), 1e-9);  // metres (radius variation over 3 cm)
}

// MeasurementPoint::C_b_n_lin (the reference attitude of the Jacobians): H is the matrix at that
// attitude, z still the residual at the strapdown attitude C_b_n.
TEST(CalibModel, ReferenceAttitudeMovesHOnlyNotTheResidual) {
  const Nominal n;
  BaseSite site;
  CompensationMatrices m;
  nominal_site(n, &site, &m);
  MeasurementPoint mp;
  mp.C_b_n = n.C;
  mp.lat_rad = n.L + 1e-7;
  mp.lon_rad = n.lam - 2e-7;
  mp.h_m = n.h + 0.01;
  mp.v_n_mps = Vec3(1e-3, -2e-3, 5e-4);
  mp.w_ib_b_radps = n.w;
  MeasurementPoint ref = mp;
  ref.have_C_lin = true;
  ref.C_b_n_lin = nav::dcm_from_rotvec(Vec3(2e-3, -1e-3, 5e-3)) * n.C;
  MeasurementPoint at_ref = mp;
  at_ref.C_b_n = ref.C_b_n_lin;
  MeasVec z_mp, z_ref, z_at;
  MeasMat H_mp, H_ref, H_at;
  base_measurement(mp, site, m, &z_mp, &H_mp);
  base_measurement(ref, site, m, &z_ref, &H_ref);
  base_measurement(at_ref, site, m, &z_at, &H_at);
  EXPECT_TRUE(z_ref == z_mp);
  EXPECT_TRUE(H_ref == H_at);
  EXPECT_GT((H_ref - H_mp).cwiseAbs().maxCoeff(), 1e-5);  // the attitude does move H
  EXPECT_GT((z_at - z_mp).cwiseAbs().maxCoeff(), 1e-6);   // and would move z
}

// The same two checks for the configuration the calibration runs with on the emulated board: the
// Kw term and the lever-arm velocity use the commanded gimbal rate (no gyro error in them), the Kw
// rate is taken at the accelerometers' time t - dt_a, and the measurement predicts the lever-arm
// motion at t - dt_a (F28 gains -Ga Kw .* wdot, H gains the lag columns).
TEST(CalibModelFD, CommandedRateSystemMatrixMatchesFiniteDifferences) {
  Nominal n;
  n.p.accel_lag_s = 0.3 * units::kMs_s;
  const NavRows F = check_system_fd(n, true, 14);
  // The Kw .* wdot part of F28 is what the commanded-rate model adds: it must be there.
  const Computed c0 = computed_from_error(n, VecN<kNumStates>::Zero(), true);
  EXPECT_GT(std::fabs(F(kDvE + 1, kDta) - (n.C * n.w.cross(c0.f1))(1)), 1e-3);
}

TEST(CalibModelFD, CommandedRateMeasurementMatrixMatchesFiniteDifferences) {
  Nominal n;
  n.p.accel_lag_s = 0.3 * units::kMs_s;
  // H11 I H13 H16 H17(lag) | H21 H23 H26 H27(lag); no gyro columns
  const MeasMat H = check_measurement_fd(n, true, 9);
  EXPECT_EQ((H.block<3, 9>(0, kGk11).cwiseAbs().maxCoeff()), 0.0);
  EXPECT_NE(H(0, kDta), 0.0);
}

// The size effect of each accelerometer (docs/calibration-model.md section 10): accelerometers at
// 1-6 cm from the triad centre, perpendicular to their axes. (1) With the size effect in the
// truth and in the compensation, every block of F and H still matches the finite differences (F24
// carries the gyro-error coupling of the estimated size effect); (2) the six size-effect columns
// of F (size_effect_rows) match finite differences of the error dynamics in the size-effect
// residuals; (3) the measurement does not depend on them (zero columns of H).
TEST(CalibModelFD, SizeEffectColumnsMatchFiniteDifferences) {
  for (bool commanded : {false, true}) {
    Nominal n;
    n.p.accel_lag_s = 0.3 * units::kMs_s;
    n.rho[0] = Vec3(0.0, 0.03, -0.01);
    n.rho[1] = Vec3(-0.04, 0.0, 0.05);
    n.rho[2] = Vec3(0.06, -0.025, 0.0);
    const NavRows F = check_system_fd(n, commanded, 14);
    Nominal n0 = n;
    for (Vec3& r : n0.rho) r.setZero();
    const NavRows F0 = check_system_fd(n0, commanded, 14);
    // the coupling the estimated size effect adds to F24 is there (and is what the FD saw)
    const double coupling = (F - F0).block<3, 9>(kDvE, kGk11).cwiseAbs().maxCoeff();
    EXPECT_GT(coupling, 1e-4);

    const VecN<kNumStates> e0 = VecN<kNumStates>::Zero();
    const Computed c0 = computed_from_error(n, e0, commanded);
    SizeRows Fs;
    size_effect_rows(point_of(n, commanded, c0), &Fs);
    BaseSite site;
    site.lat_rad = n.L;
    site.lon_rad = n.lam;
    site.h_m = n.h;
    const double hs = 1e-3;  // m
    for (int k = 0; k < kNumSizeParams; ++k) {
      SizeVec dp = SizeVec::Zero(), dm = SizeVec::Zero();
      dp(k) = hs;
      dm(k) = -hs;
      const VecN<kNumNavStates> fd =
          (error_rate(n, e0, commanded, dp) - error_rate(n, e0, commanded, dm)) / (2.0 * hs);
      const double scale = fd.cwiseAbs().maxCoeff();
      std::printf("size column %d  max|FD| %.3e  rel.err %.2e\n", k, scale,
                  (Fs.col(k) - fd).cwiseAbs().maxCoeff() / scale);
      EXPECT_GT(scale, 1e-2) << k;  // each parameter moves the force at this point
      EXPECT_LT((Fs.col(k) - fd).cwiseAbs().maxCoeff(), 1e-4 * scale) << k;
      const MeasVec hd = (measurement(n, e0, site, commanded, dp) -
                          measurement(n, e0, site, commanded, dm)) / (2.0 * hs);
      EXPECT_EQ(hd.cwiseAbs().maxCoeff(), 0.0) << k;
    }
  }
}
