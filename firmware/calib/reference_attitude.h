// Reference attitude for the Jacobians of the self-calibration filter (docs/calibration-model.md
// section 5): the gimbal attitude (body -> turntable base, from the encoders or the commanded
// profile) carried by an estimate of the base attitude, C_ref = C_t_n_hat C_b_t. The base attitude
// estimate is the strapdown's, C_b_n C_b_t^T, low-passed on SO(3) with a time constant tau_s, so
// that the noise-driven attitude corrections of every epoch do not move F and H, while the real
// convergence of the attitude is followed (why: docs/calibration-model.md section 5). The base is
// stationary, so its true attitude is constant.
// Firmware code: C++14, no heap, bounded.
#pragma once

#include "common/types.h"

namespace rins {
namespace calib {

class ReferenceAttitude {
 public:
  void reset() { have_ = false; }
  // One cycle: the strapdown attitude and the gimbal attitude at the same instant, the cycle length
  // and the time constant (s; <= T_s follows the strapdown). The first call after reset() takes
  // the strapdown's base attitude as it is.
  void update(const Mat3& C_b_n_strapdown, const Mat3& C_b_t_gimbal, double T_s, double tau_s);
  // The reference attitude (body -> ENU) for a gimbal attitude (at any instant near the last update).
  Mat3 at(const Mat3& C_b_t_gimbal) const { return C_t_n_ * C_b_t_gimbal; }
  const Mat3& base_attitude() const { return C_t_n_; }  // turntable base -> ENU estimate
  bool valid() const { return have_; }

 private:
  Mat3 C_t_n_ = Mat3::Identity();
  bool have_ = false;
};

}  // namespace calib
}  // namespace rins
