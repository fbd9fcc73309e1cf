#include "calib/compensation.h"

#include <Eigen/LU>
#include <cmath>

#include "common/units.h"

namespace rins {
namespace calib {

namespace {
bool invert3(const Mat3& M, Mat3* inv) {
  const double det = M.determinant();
  if (!(std::fabs(det) > 1e-6) || !std::isfinite(det)) return false;
  *inv = M.inverse();
  return inv->allFinite();
}
}  // namespace

Vec3 size_offset_m(const SizeVec& s, int i) {
  if (i == 0) return Vec3(0.0, s(kSizeXy), s(kSizeXz));
  if (i == 1) return Vec3(s(kSizeYx), 0.0, s(kSizeYz));
  return Vec3(s(kSizeZx), s(kSizeZy), 0.0);
}

void size_effect_from_offsets(const Vec3 d[3], Vec3* c, SizeVec* s) {
  *c = Vec3(d[0].x(), d[1].y(), d[2].z());
  (*s)(kSizeXy) = d[0].y() - c->y();
  (*s)(kSizeXz) = d[0].z() - c->z();
  (*s)(kSizeYx) = d[1].x() - c->x();
  (*s)(kSizeYz) = d[1].z() - c->z();
  (*s)(kSizeZx) = d[2].x() - c->x();
  (*s)(kSizeZy) = d[2].y() - c->y();
}

MatRC<3, kNumSizeParams> size_effect_matrix(const Vec3& w, const Vec3& wd) {
  // e_i . (wd x rho + w x (w x rho)) = e_i . (wd x rho) + w_i (w . rho) - |w|^2 rho_i, rho_i = 0.
  MatRC<3, kNumSizeParams> M;
  M << -wd.z() + w.x() * w.y(), wd.y() + w.x() * w.z(), 0.0, 0.0, 0.0, 0.0,
       0.0, 0.0, wd.z() + w.x() * w.y(), -wd.x() + w.y() * w.z(), 0.0, 0.0,
       0.0, 0.0, 0.0, 0.0, -wd.y() + w.x() * w.z(), wd.x() + w.y() * w.z();
  return M;
}

void set_size_effect(const SizeVec& s_m, CompensationMatrices* m) {
  m->size_m = s_m;
  m->has_size = !s_m.isZero(0.0);
}

void make_compensation_matrices(const ImuParams& p, CompensationMatrices* m) {
  m->p = p;
  m->valid = true;
  Mat3 Mg = Mat3::Identity() + p.S_g;
  if (!invert3(Mg, &m->Gg)) {
    m->Gg = Mat3::Identity();
    m->valid = false;
  }
  m->A = Mat3::Identity() + p.S_a;
  if (!invert3(m->A, &m->Ainv)) {
    m->A = Mat3::Identity();
    m->Ainv = Mat3::Identity();
    m->valid = false;
  }
  const double g02 = units::kG0_mps2 * units::kG0_mps2;
  m->K2_over_g02 = p.K2_mps2 / g02;
}

Vec3 compensate_gyro_rate(const CompensationMatrices& m, const Vec3& w_meas_radps) {
  return m.Gg * (w_meas_radps - m.p.b_g_radps);
}

Vec3 compensate_accel_point(const CompensationMatrices& m, const Vec3& f_meas_mps2,
                            const Vec3& w_comp_radps) {
  const Vec3 rhs = f_meas_mps2 - m.p.b_a_mps2 - m.p.Kw_mps2_per_radps.cwiseProduct(w_comp_radps);
  Vec3 f1 = m.Ainv * rhs;
  // Fixed point for the quadratic term (contraction factor 2 K2 f / g0^2 ~ 1e-4).
  for (int it = 0; it < 2; ++it)
    f1 = m.Ainv * (rhs - m.K2_over_g02.cwiseProduct(f1.cwiseProduct(f1)));
  return f1;
}

Vec3 compensate_accel_lag_size(const CompensationMatrices& m, const Vec3& f1_mps2,
                               const Vec3& w_comp_radps, const Vec3& wdot_comp_radps2) {
  const Vec3& r = m.p.lever_inner_m;
  const Vec3 f2 = f1_mps2 - m.p.accel_lag_s * w_comp_radps.cross(f1_mps2);
  const Vec3 f = f2 - wdot_comp_radps2.cross(r) - w_comp_radps.cross(w_comp_radps.cross(r));
  if (!m.has_size) return f;
  return f - size_effect_matrix(w_comp_radps, wdot_comp_radps2) * m.size_m;
}

void SensorCompensation::set_params(const ImuParams& p) { make_compensation_matrices(p, &m_); }

void SensorCompensation::compensate(const Vec3& dtheta_raw_rad, const Vec3& dv_raw_mps,
                                    double dt_s, Vec3* dtheta_rad, Vec3* dv_mps,
                                    const Vec3* dtheta_kw_rad) {
  if (!(dt_s > 0.0)) {  // invalid interval: pass through, no history update
    *dtheta_rad = dtheta_raw_rad;
    *dv_mps = dv_raw_mps;
    return;
  }
  const double inv_T = 1.0 / dt_s;
  const Vec3 w = compensate_gyro_rate(m_, dtheta_raw_rad * inv_T);
  const Vec3 wdot = have_prev_ ? Vec3((w - w_prev_radps_) * inv_T) : Vec3::Zero();
  const Vec3 f1 = compensate_accel_point(
      m_, dv_raw_mps * inv_T, dtheta_kw_rad != nullptr ? Vec3(*dtheta_kw_rad * inv_T) : w);
  const Vec3 f = compensate_accel_lag_size(m_, f1, w, wdot);
  w_prev_radps_ = w;
  last_f1_mps2_ = f1;
  have_prev_ = true;
  *dtheta_rad = w * dt_s;
  *dv_mps = f * dt_s;
}

void SensorCompensation::compensate_cycle(const Vec3* dtheta_raw_rad, const Vec3* dv_raw_mps,
                                          int n, double dt_s, Vec3* dtheta_rad, Vec3* dv_mps,
                                          CycleSums* sums, const Vec3* dtheta_kw_rad) {
  CycleSums s;
  if (n > 64) n = 64;
  for (int k = 0; k < n; ++k) {
    compensate(dtheta_raw_rad[k], dv_raw_mps[k], dt_s, &dtheta_rad[k], &dv_mps[k],
               dtheta_kw_rad != nullptr ? &dtheta_kw_rad[k] : nullptr);
    s.dtheta_rad += dtheta_rad[k];
    s.dv_mps += dv_mps[k];
    s.dv_point_mps += last_f1_mps2_ * dt_s;
    if (2 * k < n)
      s.dtheta_first_half_rad += dtheta_rad[k];
    else
      s.dtheta_second_half_rad += dtheta_rad[k];
  }
  s.T_s = n > 0 ? n * dt_s : 0.0;
  s.n = n < 0 ? 0 : n;
  if (sums != nullptr) *sums = s;
}

}  // namespace calib
}  // namespace rins
