// Sensor compensation: the inverse of the forward error model of interfaces.md section 3 with the
// current parameter estimates, applied per high-rate sample (the 200 Hz ISR calls it for each of the
// 20 aligned samples of a cycle). Steps, in rate form (increments / T):
//   1. gyro:   w = (I + S_g)^-1 (w_m - b_g)
//   2. accel:  f1 solves (I + S_a) f1 + K2 .* (f1/g0)^2 = f_m - b_a - Kw .* w   (accel-point force)
//              (one linear solve + two fixed-point passes for the quadratic term: error ~ (K2/g0)^3)
//   3. lag:    f2 = f1 - dt_a (w x f1)        (accel data refer to t - dt_a; df_b/dt = -w x f_b)
//   4. size:   f  = f2 - wdot x r - w x (w x r)   (accel-triad centre -> IMU centre, r = lever.inner)
//      and, with size-effect parameters set (set_size_effect), f -= size_effect_matrix(w, wdot) s:
//      accelerometer i at r + rho_i (docs/calibration-model.md section 10)
// In increments: w_m = dtheta/T, f_m = dv/T, wdot over sample k = (w_k - w_(k-1))/T (telescopes, so
// the velocity effect of wdot x r is exact over any whole rotation).
// Cost per sample: three 3x3 matrix-vector products and a few cross products (no division in the
// hot path except the precomputed 1/T).
// Firmware code: C++14, no heap.
#pragma once

#include "common/imu_params.h"
#include "common/types.h"

namespace rins {
namespace calib {

// Size effect of the individual accelerometers (docs/calibration-model.md section 10): accelerometer
// i sits at r + rho_i (r = lever.inner, the reference point), rho_i perpendicular to its own axis
// (rho_i . e_i = 0). The six components (m, body):
enum SizeParam : int {
  kSizeXy = 0, kSizeXz = 1,  // rho_x = (0, xy, xz)
  kSizeYx = 2, kSizeYz = 3,  // rho_y = (yx, 0, yz)
  kSizeZx = 4, kSizeZy = 5,  // rho_z = (zx, zy, 0)
  kNumSizeParams = 6
};
using SizeVec = VecN<kNumSizeParams>;
// rho_i (m, body) of accelerometer i (0..2) from the six parameters.
Vec3 size_offset_m(const SizeVec& s, int i);
// The six parameters and the reference point shift c (m, body) of accelerometer offsets d_i from any
// common point: c = (d_x.x, d_y.y, d_z.z), rho_i = d_i - c (component i zero).
void size_effect_from_offsets(const Vec3 d_m[3], Vec3* c_m, SizeVec* s);
// Force (m/s^2) of the six parameters, row i at accelerometer i's axis:
// (M s)_i = e_i . (wdot x rho_i + w x (w x rho_i)).
MatRC<3, kNumSizeParams> size_effect_matrix(const Vec3& w_radps, const Vec3& wdot_radps2);

// Matrices precomputed from a parameter set (the expensive part, done once per feedback).
struct CompensationMatrices {
  ImuParams p;                 // the estimates (forward sense, SI)
  Mat3 Gg = Mat3::Identity();  // (I + S_g)^-1
  Mat3 A = Mat3::Identity();   // I + S_a
  Mat3 Ainv = Mat3::Identity();// (I + S_a)^-1
  Vec3 K2_over_g02 = Vec3::Zero();  // K2 / g0^2 (1/(m/s^2))
  bool valid = true;           // false when (I + S) was not invertible (then identity is used)
  SizeVec size_m = SizeVec::Zero();  // size-effect estimates (m); only used with has_size
  bool has_size = false;             // false: step 4 is the common lever arm only (no extra cost)
};
void make_compensation_matrices(const ImuParams& p, CompensationMatrices* m);
// Size-effect estimates for step 4 (kept by make_compensation_matrices; all zero clears has_size).
void set_size_effect(const SizeVec& s_m, CompensationMatrices* m);

// Rate-form steps (also used by the filter's Jacobians and the tests).
Vec3 compensate_gyro_rate(const CompensationMatrices& m, const Vec3& w_meas_radps);
// Step 2: the error-compensated specific force at the accelerometer point (before lag/size).
Vec3 compensate_accel_point(const CompensationMatrices& m, const Vec3& f_meas_mps2,
                            const Vec3& w_comp_radps);
// Steps 3-4: lag and size effect, from the step-2 force to the IMU-centre specific force.
Vec3 compensate_accel_lag_size(const CompensationMatrices& m, const Vec3& f1_mps2,
                               const Vec3& w_comp_radps, const Vec3& wdot_comp_radps2);

// Per-cycle sums the filter needs (mid-cycle representative values).
struct CycleSums {
  Vec3 dtheta_rad = Vec3::Zero();        // sum of compensated angle increments
  Vec3 dv_mps = Vec3::Zero();            // sum of compensated (IMU-centre) velocity increments
  Vec3 dv_point_mps = Vec3::Zero();      // sum of step-2 increments (accel point, lag not removed)
  Vec3 dtheta_first_half_rad = Vec3::Zero();
  Vec3 dtheta_second_half_rad = Vec3::Zero();
  double T_s = 0.0;
  int n = 0;
};

// Per-sample compensation with state (previous rate for wdot) and the cycle accumulator.
class SensorCompensation {
 public:
  void set_params(const ImuParams& p);
  void set_size_effect(const SizeVec& s_m) { calib::set_size_effect(s_m, &m_); }
  // The same from matrices already made with make_compensation_matrices() (app::Compensation checks
  // m.valid first and so needs them only once per parameter set).
  void set_matrices(const CompensationMatrices& m) { m_ = m; }
  const ImuParams& params() const { return m_.p; }
  const CompensationMatrices& matrices() const { return m_; }
  // Forget the previous sample (wdot = 0 for the next one), e.g. after a gap in the data.
  void reset_history() { have_prev_ = false; }
  // One aligned raw sample over dt_s (> 0) -> compensated increments (either output may alias input).
  // dtheta_kw_rad (optional): the body rotation over the sample from an independent source (gimbal
  // encoders + earth rate) used for the Kw term instead of the compensated gyro (removes the
  // Kw x gyro-error coupling while the gyro parameters are still unknown).
  void compensate(const Vec3& dtheta_raw_rad, const Vec3& dv_raw_mps, double dt_s,
                  Vec3* dtheta_rad, Vec3* dv_mps, const Vec3* dtheta_kw_rad = nullptr);
  // A whole cycle of n samples (n <= 64); fills out arrays and the cycle sums.
  void compensate_cycle(const Vec3* dtheta_raw_rad, const Vec3* dv_raw_mps, int n, double dt_s,
                        Vec3* dtheta_rad, Vec3* dv_mps, CycleSums* sums,
                        const Vec3* dtheta_kw_rad = nullptr);

 private:
  CompensationMatrices m_;
  Vec3 w_prev_radps_ = Vec3::Zero();
  Vec3 last_f1_mps2_ = Vec3::Zero();
  bool have_prev_ = false;
};

}  // namespace calib
}  // namespace rins
