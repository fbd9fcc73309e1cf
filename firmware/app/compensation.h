// Per-sample sensor compensation with the current parameter estimates (ImuParams, forward sense of
// interfaces.md section 3), the first-order inverse of the forward model (docs/firmware.md):
//   gyro:  w  = (I + S_g)^-1 (w_m - b_g)
//   accel: f1 = (I + S_a)^-1 (f_m - b_a - K2 .* (f1/g0)^2 - Kw .* w), solved by two passes (the
//          quadratic term first at the measured force, then at the first-pass force: residual
//          ~ (2 K2 f / g0^2)^2 |f_m - f|, below 1e-10 m/s^2 for the paper's magnitudes)
//   lag:   f2 = f1 - dt_a (w x f1)            (accel data refer to t - dt_a)
//   size:  f  = f2 - wdot x r - w x (w x r),  r = lever.inner (accel-triad centre -> IMU centre)
// applied in increment form (w_m = dtheta/T, f_m = dv/T), wdot from consecutive samples. The
// inverses are computed once per parameter set (set()), so a sample costs four 3x3 products.
// Firmware code: C++14, no heap.
#pragma once

#include "common/imu_params.h"
#include "common/types.h"

namespace rins {
namespace app {

class Compensation {
 public:
  Compensation() { set(ImuParams()); }
  // Returns false (and keeps the previous set) if I + S_g or I + S_a is not invertible or a value is
  // not finite.
  bool set(const ImuParams& p);
  const ImuParams& params() const { return p_; }
  void reset_history() { have_prev_ = false; }
  // In place, one sample of length dt_s.
  void apply(Vec3* dtheta_rad, Vec3* dv_mps, double dt_s);

 private:
  ImuParams p_;
  Mat3 Gg_ = Mat3::Identity();
  Mat3 Ainv_ = Mat3::Identity();
  Vec3 w_prev_ = Vec3::Zero();
  bool have_prev_ = false;
  bool identity_ = true;  // all parameters zero: apply() is a no-op (exact pass-through)
};

}  // namespace app
}  // namespace rins
