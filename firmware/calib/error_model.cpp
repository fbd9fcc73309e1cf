#include "calib/error_model.h"

#include <cmath>

#include "common/units.h"
#include "nav/earth.h"

namespace rins {
namespace calib {

MatRC<3, 9> gyro_error_matrix(const Vec3& w, bool include_bias) {
  MatRC<3, 9> M = MatRC<3, 9>::Zero();
  M(0, 0) = w.x();  // k11
  M(1, 1) = w.x();  // k21
  M(2, 2) = w.x();  // k31
  M(1, 3) = w.y();  // k22
  M(2, 4) = w.y();  // k32
  M(2, 5) = w.z();  // k33
  if (include_bias) {
    M(0, 6) = 1.0;
    M(1, 7) = 1.0;
    M(2, 8) = 1.0;
  }
  return M;
}

MatRC<3, 18> accel_error_matrix(const Vec3& f1, const Vec3& w) {
  MatRC<3, 18> M = MatRC<3, 18>::Zero();
  for (int j = 0; j < 3; ++j)        // column j of dS_a, column-major (k1j k2j k3j)
    for (int i = 0; i < 3; ++i) M(i, 3 * j + i) = f1[j];
  const double inv_g02 = 1.0 / (units::kG0_mps2 * units::kG0_mps2);
  for (int i = 0; i < 3; ++i) {
    M(i, 9 + i) = 1.0;                       // bias
    M(i, 12 + i) = f1[i] * f1[i] * inv_g02;  // K2
    M(i, 15 + i) = w[i];                     // Kw
  }
  return M;
}

namespace {

struct EarthTerms {
  double RMh, RNh, cL, sL, tL, dRM_dL, dRN_dL;
  Vec3 w_ie, w_en, dwie_dL, dwen_dL, dwen_dh;
  Mat3 dwen_dv;
};

EarthTerms earth_terms(double L, double h, const Vec3& v) {
  EarthTerms e;
  const double RM = nav::meridian_radius_m(L);
  const double RN = nav::prime_vertical_radius_m(L);
  e.sL = std::sin(L);
  e.cL = std::cos(L);
  e.tL = e.sL / e.cL;
  const double e2 = nav::wgs84::kE2;
  const double den = 1.0 - e2 * e.sL * e.sL;
  e.dRM_dL = 3.0 * RM * e2 * e.sL * e.cL / den;
  e.dRN_dL = RN * e2 * e.sL * e.cL / den;
  e.RMh = RM + h;
  e.RNh = RN + h;
  const double W = nav::wgs84::kOmegaIe_radps;
  const double vE = v.x(), vN = v.y();
  e.w_ie = Vec3(0.0, W * e.cL, W * e.sL);
  e.w_en = Vec3(-vN / e.RMh, vE / e.RNh, vE * e.tL / e.RNh);
  e.dwie_dL = Vec3(0.0, -W * e.sL, W * e.cL);
  const double RMh2 = e.RMh * e.RMh, RNh2 = e.RNh * e.RNh;
  e.dwen_dL = Vec3(vN * e.dRM_dL / RMh2, -vE * e.dRN_dL / RNh2,
                   vE / (e.cL * e.cL * e.RNh) - vE * e.tL * e.dRN_dL / RNh2);
  e.dwen_dh = Vec3(vN / RMh2, -vE / RNh2, -vE * e.tL / RNh2);
  e.dwen_dv << 0.0, -1.0 / e.RMh, 0.0,
               1.0 / e.RNh, 0.0, 0.0,
               e.tL / e.RNh, 0.0, 0.0;
  return e;
}

}  // namespace

void nav_error_rows(const ErrorModelPoint& pt, const CompensationMatrices& m, NavRows* Fp) {
  NavRows& F = *Fp;
  F.setZero();
  const Mat3& C = pt.C_b_n;
  const Vec3& v = pt.v_n_mps;
  const Vec3& w = pt.w_ib_b_radps;
  const Vec3& wd = pt.wdot_ib_b_radps2;
  const Vec3& f1 = pt.f1_b_mps2;
  const EarthTerms e = earth_terms(pt.lat_rad, pt.h_m, v);
  const Vec3 w_in = e.w_ie + e.w_en;

  // ---- phi rows: phi_dot = -w_in x phi + d(w_in) - C_b_n d(w_ib)
  F.block<3, 3>(kPhiE, kPhiE) = -skew(w_in);
  F.block<3, 3>(kPhiE, kDvE) = e.dwen_dv;                       // F12
  F.block<3, 1>(kPhiE, kDLat) = e.dwie_dL + e.dwen_dL;          // F13
  F.block<3, 1>(kPhiE, kDHgt) = e.dwen_dh;
  const Mat3 CGg = C * m.Gg;
  const MatRC<3, 9> Mg = gyro_error_matrix(w, true);
  F.block<3, 9>(kPhiE, kGk11) = -CGg * Mg;                      // F14

  // ---- dv rows: v_dot = C f - (2 w_ie + w_en) x v + g_n
  const Vec3 f_n = C * pt.f_b_mps2;
  F.block<3, 3>(kDvE, kPhiE) = skew(f_n);                       // F21
  F.block<3, 3>(kDvE, kDvE) = -skew(2.0 * e.w_ie + e.w_en) + skew(v) * e.dwen_dv;  // F22
  // F23: Coriolis/transport terms and the normal-gravity gradient (central differences of the
  // closed-form gravity; step sizes give ~1e-9 relative accuracy).
  const double dL = 1e-5, dh = 10.0;
  const double dg_dL = (nav::normal_gravity_mps2(pt.lat_rad + dL, pt.h_m) -
                        nav::normal_gravity_mps2(pt.lat_rad - dL, pt.h_m)) / (2.0 * dL);
  const double dg_dh = (nav::normal_gravity_mps2(pt.lat_rad, pt.h_m + dh) -
                        nav::normal_gravity_mps2(pt.lat_rad, pt.h_m - dh)) / (2.0 * dh);
  Vec3 colL = skew(v) * (2.0 * e.dwie_dL + e.dwen_dL);
  colL.z() -= dg_dL;
  Vec3 colh = skew(v) * e.dwen_dh;
  colh.z() -= dg_dh;
  F.block<3, 1>(kDvE, kDLat) = colL;
  F.block<3, 1>(kDvE, kDHgt) = colh;

  // Accel compensation Jacobians (compensation.h steps 2-4).
  const Vec3& Kw = m.p.Kw_mps2_per_radps;
  const Vec3& r = m.p.lever_inner_m;
  const double dt = m.p.accel_lag_s;
  Mat3 AD = m.A;
  for (int i = 0; i < 3; ++i) AD(i, i) += 2.0 * m.K2_over_g02[i] * f1[i];
  const Mat3 Ga = AD.inverse();
  const Mat3 Lg = Mat3::Identity() - dt * skew(w);
  Mat3 J_fw = pt.kw_rate_independent ? Mat3::Zero() : Mat3(-Lg * Ga * Kw.asDiagonal());
  J_fw += dt * skew(f1) + skew(w.cross(r)) + skew(w) * skew(r);
  Mat3 J_fwd = skew(r);
  if (m.has_size)  // row i: the same terms for accelerometer i's rho_i
    for (int i = 0; i < 3; ++i) {
      const Vec3 rho = size_offset_m(m.size_m, i);
      J_fw.row(i) += (skew(w.cross(rho)) + skew(w) * skew(rho)).row(i);
      J_fwd.row(i) += skew(rho).row(i);
    }
  F.block<3, 9>(kDvE, kGk11) =
      C * (J_fw * m.Gg * Mg + J_fwd * m.Gg * gyro_error_matrix(wd, false));  // F24
  F.block<3, 18>(kDvE, kAk11) =
      C * Lg * Ga * accel_error_matrix(f1, pt.kw_rate_independent ? pt.w_kw_b_radps : w);  // F25
  F.block<3, 3>(kDvE, kRix) = C * (skew(wd) + skew(w) * skew(w));              // F27
  Vec3 f_lag = w.cross(f1);
  if (pt.kw_rate_independent) f_lag -= Lg * Ga * Kw.cwiseProduct(pt.wdot_kw_b_radps2);
  F.block<3, 1>(kDvE, kDta) = C * f_lag;                                       // F28

  // ---- dp rows: L_dot = vN/(RM+h), lambda_dot = vE/((RN+h) cos L), h_dot = vU
  F(kDLat, kDvN) = 1.0 / e.RMh;
  F(kDLon, kDvE) = 1.0 / (e.RNh * e.cL);
  F(kDHgt, kDvU) = 1.0;                                                       // F32
  const double vE = v.x(), vN = v.y();
  F(kDLat, kDLat) = -vN * e.dRM_dL / (e.RMh * e.RMh);
  F(kDLat, kDHgt) = -vN / (e.RMh * e.RMh);
  F(kDLon, kDLat) = vE * (e.sL / (e.RNh * e.cL * e.cL) - e.dRN_dL / (e.RNh * e.RNh * e.cL));
  F(kDLon, kDHgt) = -vE / (e.RNh * e.RNh * e.cL);                             // F33
}

void size_effect_rows(const ErrorModelPoint& pt, SizeRows* F) {
  F->setZero();
  F->block<3, kNumSizeParams>(kDvE, 0) =
      pt.C_b_n * size_effect_matrix(pt.w_ib_b_radps, pt.wdot_ib_b_radps2);
}

void stationary_base_forces(const Mat3& C_b_n, double lat_rad, double h_m, const Vec3& w,
                            const Vec3& wd, const CompensationMatrices& m, Vec3* f_b, Vec3* f1_b) {
  const double g = nav::normal_gravity_mps2(lat_rad, h_m);
  const Vec3& l = m.p.lever_outer_m;
  const Vec3& r = m.p.lever_inner_m;
  const Vec3 f = C_b_n.transpose() * Vec3(0.0, 0.0, g) + wd.cross(l) + w.cross(w.cross(l));
  *f_b = f;
  *f1_b = f + wd.cross(r) + w.cross(w.cross(r)) + m.p.accel_lag_s * w.cross(f);
}

namespace {

// The kinematics both the residual and the Jacobian of the measurement need, for lever arm l.
struct LeverKinematics {
  Mat3 C;
  Vec3 l, w_ie, dwie_dL, w_eb, vl_n, l_n, al_n;
  double RMh, RNh, cL;
};

LeverKinematics lever_kinematics(const MeasurementPoint& mp, const CompensationMatrices& m,
                                 const Mat3& C_b_n) {
  LeverKinematics k;
  k.C = C_b_n;
  k.l = m.p.lever_outer_m;
  const double W = nav::wgs84::kOmegaIe_radps;
  const double sL = std::sin(mp.lat_rad);
  k.cL = std::cos(mp.lat_rad);
  k.w_ie = Vec3(0.0, W * k.cL, W * sL);
  k.dwie_dL = Vec3(0.0, -W * sL, W * k.cL);
  k.w_eb = mp.w_ib_b_radps - k.C.transpose() * k.w_ie;
  k.vl_n = k.C * k.w_eb.cross(k.l);
  k.RMh = nav::meridian_radius_m(mp.lat_rad) + mp.h_m;
  k.RNh = nav::prime_vertical_radius_m(mp.lat_rad) + mp.h_m;
  k.l_n = k.C * k.l;
  // kinematic acceleration of the IMU centre (n frame), used with the accelerometer lag
  k.al_n = mp.w_error_free ? Vec3(k.C * (mp.wdot_ib_b_radps2.cross(k.l) + k.w_eb.cross(k.w_eb.cross(k.l))))
                           : Vec3::Zero();
  return k;
}

}  // namespace

void measurement_residual(const MeasurementPoint& mp, const BaseSite& site,
                          const CompensationMatrices& m, MeasVec* z) {
  const LeverKinematics k = lever_kinematics(mp, m, mp.C_b_n);
  z->segment<3>(0) = mp.v_n_mps - k.vl_n;
  (*z)(3) = k.RMh * (mp.lat_rad - site.lat_rad) - k.l_n.y();
  (*z)(4) = k.RNh * k.cL * (mp.lon_rad - site.lon_rad) - k.l_n.x();
  (*z)(5) = (mp.h_m - site.h_m) - k.l_n.z();
  if (mp.w_error_free) {
    const double dt = m.p.accel_lag_s;
    z->segment<3>(0) += dt * k.al_n;
    (*z)(3) += dt * k.vl_n.y();
    (*z)(4) += dt * k.vl_n.x();
    (*z)(5) += dt * k.vl_n.z();
  }
}

void measurement_matrix(const MeasurementPoint& mp, const CompensationMatrices& m, MeasMat* Hp) {
  const LeverKinematics k = lever_kinematics(mp, m, mp.have_C_lin ? mp.C_b_n_lin : mp.C_b_n);
  MeasMat& H = *Hp;
  H.setZero();
  const Mat3& C = k.C;
  const Mat3 ClC = C * skew(k.l) * C.transpose();
  H.block<3, 3>(0, kPhiE) = -skew(k.vl_n) + ClC * skew(k.w_ie);
  H.block<3, 3>(0, kDvE).setIdentity();
  H.block<3, 1>(0, kDLat) = -ClC * k.dwie_dL;
  if (!mp.w_error_free)
    H.block<3, 9>(0, kGk11) = C * skew(k.l) * m.Gg * gyro_error_matrix(mp.w_ib_b_radps, true);
  H.block<3, 3>(0, kLox) = C * skew(k.w_eb);

  Mat3 Pen;  // ENU -> (N, E, U)
  Pen << 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0;
  H.block<3, 3>(3, kPhiE) = -Pen * skew(k.l_n);
  H(3, kDLat) = k.RMh;
  H(4, kDLon) = k.RNh * k.cL;
  H(5, kDHgt) = 1.0;
  H.block<3, 3>(3, kLox) = Pen * C;
  if (mp.w_error_free) {
    // The lag terms dt (a_lever, v_lever) depend on dt, l and the attitude (phi: C -> (I - [phi x]) C).
    const double dt = m.p.accel_lag_s;
    const Mat3 Wd = skew(mp.wdot_ib_b_radps2) + skew(k.w_eb) * skew(k.w_eb);
    H.block<3, 1>(0, kDta) = -k.al_n;
    H.block<3, 1>(3, kDta) = -Pen * k.vl_n;
    H.block<3, 3>(0, kPhiE) += dt * skew(k.al_n);
    H.block<3, 3>(3, kPhiE) += dt * Pen * skew(k.vl_n);
    H.block<3, 3>(0, kLox) -= dt * C * Wd;
    H.block<3, 3>(3, kLox) -= dt * Pen * C * skew(k.w_eb);
  }
}

void base_measurement(const MeasurementPoint& mp, const BaseSite& site,
                      const CompensationMatrices& m, MeasVec* z, MeasMat* H) {
  measurement_residual(mp, site, m, z);
  measurement_matrix(mp, m, H);
}

}  // namespace calib
}  // namespace rins
