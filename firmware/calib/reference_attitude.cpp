#include "calib/reference_attitude.h"

#include "nav/attitude.h"

namespace rins {
namespace calib {

void ReferenceAttitude::update(const Mat3& C_b_n, const Mat3& C_b_t, double T_s, double tau_s) {
  const Mat3 C_t_n = C_b_n * C_b_t.transpose();  // the strapdown's base attitude
  if (!have_ || !C_t_n_.allFinite()) {
    C_t_n_ = nav::orthonormalized(C_t_n);
    have_ = C_t_n_.allFinite();
    return;
  }
  if (!C_t_n.allFinite() || !(T_s > 0.0)) return;  // a bad cycle leaves the reference as it is
  // First-order low pass on SO(3): step a fraction T / tau along the geodesic to the new value.
  const double a = (tau_s > T_s) ? T_s / tau_s : 1.0;
  const Vec3 d = nav::rotvec_from_dcm(C_t_n_.transpose() * C_t_n);
  C_t_n_ = nav::orthonormalized(C_t_n_ * nav::dcm_from_rotvec(a * d));
}

}  // namespace calib
}  // namespace rins
