// Linear error model of the 43-state self-calibration filter (derivation: docs/calibration-model.md):
// the 9 non-zero rows of the continuous system matrix F (paper eq. (20)-(22), rows of phi, dv, dp;
// every calibration state is a random constant, so its rows of F are zero) and the measurement
// (paper eq. (23)-(24)): velocity and position of the IMU centre on the stationary base, predicted
// from the turntable rotation centre with the outer lever arm, so it is valid while rotating.
// Firmware code: C++14, no heap, fixed-size Eigen.
#pragma once

#include "calib/compensation.h"
#include "calib/states.h"
#include "common/types.h"

namespace rins {
namespace calib {

using NavRows = MatRC<kNumNavStates, kNumStates>;  // rows 0..8 of F
using MeasVec = VecN<6>;
using MeasMat = MatRC<6, kNumStates>;

// Representative kinematics of one navigation cycle (or one instant), all compensated with the
// current estimates: the point at which F is evaluated.
struct ErrorModelPoint {
  Mat3 C_b_n = Mat3::Identity();   // attitude (cycle midpoint)
  Vec3 v_n_mps = Vec3::Zero();     // ENU velocity
  double lat_rad = 0.0;
  double h_m = 0.0;
  Vec3 w_ib_b_radps = Vec3::Zero();    // compensated body rate
  Vec3 wdot_ib_b_radps2 = Vec3::Zero();// compensated body angular acceleration
  Vec3 f1_b_mps2 = Vec3::Zero();       // compensation step-2 force (accel point, before lag/size)
  Vec3 f_b_mps2 = Vec3::Zero();        // compensated IMU-centre specific force
  // The Kw term of the compensation used an independent rate (encoders + earth rate) = w_kw:
  // then the Kw regressor is w_kw and the Kw x gyro-error coupling is absent from F24.
  bool kw_rate_independent = false;
  Vec3 w_kw_b_radps = Vec3::Zero();
  // Its time derivative (rad/s^2). With an independent rate the compensation evaluates it at the
  // accelerometers' own time t - dt_a (compensation.h), so an error of the lag estimate leaves
  // Kw .* wdot_kw * (dt_a error) in the force: part of F28.
  Vec3 wdot_kw_b_radps2 = Vec3::Zero();
};

// Gyro error Jacobian M_g(w) (3x9): compensated rate error = Gg * M_g(w) * X_g. With
// include_bias = false the bias columns are zero (used for the angular-acceleration error).
MatRC<3, 9> gyro_error_matrix(const Vec3& w_radps, bool include_bias);
// Accel error Jacobian M_a(f1, w) (3x18): (I + S_a + 2 diag(K2 f1/g0^2)) d(f1) = M_a X_a.
MatRC<3, 18> accel_error_matrix(const Vec3& f1_mps2, const Vec3& w_radps);

// Rows phi, dv, dp of F (1/s and matching units) at point `pt` with the current estimates.
void nav_error_rows(const ErrorModelPoint& pt, const CompensationMatrices& m, NavRows* F);

// The size-effect columns of F (docs/calibration-model.md section 10): rows phi, dv, dp (only dv is
// non-zero, C_b_n size_effect_matrix(w, wdot)) for the residuals "true - estimate" of the six
// size-effect parameters. The measurement does not depend on them (their columns of H are zero).
// With m.has_size, nav_error_rows adds the gyro-error coupling of the estimated size effect.
using SizeRows = MatRC<kNumNavStates, kNumSizeParams>;
void size_effect_rows(const ErrorModelPoint& pt, SizeRows* F);

// Noise-free specific forces of the stationary base at the computed attitude, for the regressors of F
// (the measured force would put accelerometer noise into F: on a horizontal axis the measured force
// is pure noise, and regressing velocity errors on integrated noise gives spurious estimates):
//   f_b  = C_n_b (0, 0, g) + wdot x l + w x (w x l)          (IMU centre, l = lever.outer estimate)
//   f1_b = f_b + wdot x r + w x (w x r) + dt_a (w x f_b)      (accel point, lagged, r = lever.inner)
void stationary_base_forces(const Mat3& C_b_n, double lat_rad, double h_m, const Vec3& w_ib_b_radps,
                            const Vec3& wdot_ib_b_radps2, const CompensationMatrices& m,
                            Vec3* f_b_mps2, Vec3* f1_b_mps2);

// Known position of the turntable rotation centre (the observation reference).
struct BaseSite {
  double lat_rad = 0.0;
  double lon_rad = 0.0;
  double h_m = 0.0;
};

// Navigation output at the measurement instant.
struct MeasurementPoint {
  Mat3 C_b_n = Mat3::Identity();
  Vec3 v_n_mps = Vec3::Zero();
  double lat_rad = 0.0, lon_rad = 0.0, h_m = 0.0;
  Vec3 w_ib_b_radps = Vec3::Zero();  // body rate at that instant (rad/s)
  // true: w_ib_b_radps comes from an error-free source (the commanded gimbal profile plus the earth
  // rate), so the lever-arm velocity C (w_eb x l) carries no gyro error and H has no gyro columns;
  // false: it is the compensated gyro rate, whose residual errors enter through l.
  bool w_error_free = false;
  // With w_error_free: the body angular acceleration (rad/s^2) of the same source. The velocity and
  // position the strapdown integrates from accelerometer data that lag the gyros by dt_a refer to
  // t - dt_a for their kinematic part (the lag correction of compensation.h only rotates gravity):
  // the predicted lever-arm velocity is taken at t - dt_a, v - dt_a * a_lever (and the position
  // likewise), and the lag state gets the columns -a_lever, -v_lever.
  Vec3 wdot_ib_b_radps2 = Vec3::Zero();
  // true: H is evaluated at C_b_n_lin instead of C_b_n (z always uses C_b_n, the strapdown attitude
  // the predicted lever-arm position refers to): a reference attitude for the Jacobians.
  bool have_C_lin = false;
  Mat3 C_b_n_lin = Mat3::Identity();
};

// z = [v - C (w_eb x l) (m/s, E N U); position of the IMU centre minus (site + lever arm) in metres,
// rows (north, east, up) = (L, lambda, h) order], which is zero for a perfect system; H = dz/dX.
void base_measurement(const MeasurementPoint& mp, const BaseSite& site,
                      const CompensationMatrices& m, MeasVec* z, MeasMat* H);
// The two halves: z with the compensation the strapdown applied, H at a linearisation point.
void measurement_residual(const MeasurementPoint& mp, const BaseSite& site,
                          const CompensationMatrices& m, MeasVec* z);
void measurement_matrix(const MeasurementPoint& mp, const CompensationMatrices& m, MeasMat* H);

}  // namespace calib
}  // namespace rins
