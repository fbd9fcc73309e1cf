// Per-sample sensor compensation for the 200 Hz loop (app::Firmware), with the current parameter
// estimates (ImuParams, forward sense of interfaces.md section 3). The formulas live in ONE place,
// firmware/calib/compensation.{h,cpp} (calib::SensorCompensation, the chain the calibration filter
// was run with), so what was calibrated is exactly what the navigation applies (bit-identical
// increments, tests/app/compensation_equivalence_test.cpp). In rate form (w_m = dtheta/T, f_m = dv/T):
//   gyro:  w  = (I + S_g)^-1 (w_m - b_g)
//   accel: f1 solves (I + S_a) f1 + K2 .* (f1/g0)^2 = f_m - b_a - Kw .* w  (one linear solve + two
//          fixed-point passes for the quadratic term: residual ~ (2 K2 f / g0^2)^3 |f_m - f|)
//   lag:   f2 = f1 - dt_a (w x f1)            (accel data refer to t - dt_a)
//   size:  f  = f2 - wdot x r - w x (w x r),  r = lever.inner (accel-triad centre -> IMU centre)
// wdot from consecutive samples. The inverses are computed once per parameter set (set()).
// What this class adds to calib::SensorCompensation: set() validation (a bad set is refused and the
// previous one kept) and the identity fast path (all-zero parameters: exact pass-through, no
// rounding). The Kw term always uses the compensated gyro rate here (no independent rate source).
// Firmware code: C++14, no heap.
#pragma once

#include "calib/compensation.h"
#include "common/imu_params.h"
#include "common/types.h"

namespace rins {
namespace app {

class Compensation {
 public:
  Compensation() { set(ImuParams()); }
  // Returns false (and keeps the previous set) if I + S_g or I + S_a is not invertible
  // (|det| <= 1e-6) or a value is not finite.
  bool set(const ImuParams& p);
  // Size-effect estimates (m) on top of the current set (set() clears them).
  void set_size_effect(const calib::SizeVec& s_m) {
    sc_.set_size_effect(s_m);
    if (!s_m.isZero(0.0)) identity_ = false;
  }
  const ImuParams& params() const { return sc_.params(); }
  void reset_history() { sc_.reset_history(); }
  // In place, one sample of length dt_s (> 0; otherwise the sample passes through unchanged).
  void apply(Vec3* dtheta_rad, Vec3* dv_mps, double dt_s) {
    if (identity_) return;
    sc_.compensate(*dtheta_rad, *dv_mps, dt_s, dtheta_rad, dv_mps);
  }

 private:
  calib::SensorCompensation sc_;
  bool identity_ = true;  // all parameters zero: apply() is a no-op (exact pass-through)
};

}  // namespace app
}  // namespace rins
