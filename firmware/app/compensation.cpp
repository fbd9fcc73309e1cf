#include "app/compensation.h"

#include <cmath>

#include "common/units.h"

namespace rins {
namespace app {

bool Compensation::set(const ImuParams& p) {
  bool zero = true;
  for (int i = 0; i < kNumImuParams; ++i) {
    const double v = imu_param_si(p, i);
    if (!std::isfinite(v)) return false;
    if (v != 0.0) zero = false;
  }
  const Mat3 Ig = Mat3::Identity() + p.S_g;
  const Mat3 Ia = Mat3::Identity() + p.S_a;
  const double dg = Ig.determinant(), da = Ia.determinant();
  if (!(std::fabs(dg) > 1e-6) || !(std::fabs(da) > 1e-6)) return false;
  p_ = p;
  Gg_ = Ig.inverse();
  Ainv_ = Ia.inverse();
  identity_ = zero;
  return true;
}

void Compensation::apply(Vec3* dtheta_rad, Vec3* dv_mps, double dt_s) {
  if (identity_) return;
  const double inv_T = 1.0 / dt_s;
  const Vec3 w_m = *dtheta_rad * inv_T;
  const Vec3 f_m = *dv_mps * inv_T;
  const Vec3 w = Gg_ * (w_m - p_.b_g_radps);
  const Vec3 lin = f_m - p_.b_a_mps2 - p_.Kw_mps2_per_radps.cwiseProduct(w);
  // Quadratic term: first pass at the measured force, second pass at the first-pass force.
  const Vec3 q0 = (f_m / units::kG0_mps2).cwiseProduct(f_m / units::kG0_mps2);
  const Vec3 f0 = Ainv_ * (lin - p_.K2_mps2.cwiseProduct(q0));
  const Vec3 q1 = (f0 / units::kG0_mps2).cwiseProduct(f0 / units::kG0_mps2);
  const Vec3 f1 = Ainv_ * (lin - p_.K2_mps2.cwiseProduct(q1));
  const Vec3 f2 = f1 - p_.accel_lag_s * w.cross(f1);
  const Vec3 wdot = have_prev_ ? Vec3((w - w_prev_) * inv_T) : Vec3::Zero();
  const Vec3& r = p_.lever_inner_m;
  const Vec3 f = f2 - wdot.cross(r) - w.cross(w.cross(r));
  w_prev_ = w;
  have_prev_ = true;
  *dtheta_rad = w * dt_s;
  *dv_mps = f * dt_s;
}

}  // namespace app
}  // namespace rins
