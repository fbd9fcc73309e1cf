// State vector of the self-calibration filter (43 states of the paper + 6 size-effect states) (paper eq. (18)-(19)), in the paper's order,
// with named indices, and the map between calibration states and common/imu_params.h.
//
// Error sense (docs/calibration-model.md):
//  - navigation states are "computed - true": phi (phi-angle model of docs/conventions.md, rad, n),
//    dv (m/s, ENU), dp = [dL dlambda dh] (rad, rad, m);
//  - calibration states are residuals "true - current estimate" of the forward-sense parameters of
//    interfaces.md section 3, in SI (so feedback is estimate += state, and compensated outputs are
//    true + (effect of the residual)).
// Firmware code: C++14, no heap.
#pragma once

namespace rins {
namespace calib {

enum StateIndex : int {
  // navigation errors
  kPhiE = 0, kPhiN = 1, kPhiU = 2,
  kDvE = 3, kDvN = 4, kDvU = 5,
  kDLat = 6, kDLon = 7, kDHgt = 8,
  // X_g: lower-triangular gyro scale/misalignment, column by column, then gyro biases
  kGk11 = 9, kGk21 = 10, kGk31 = 11, kGk22 = 12, kGk32 = 13, kGk33 = 14,
  kGbx = 15, kGby = 16, kGbz = 17,
  // X_a: full accel scale/misalignment, column by column
  kAk11 = 18, kAk21 = 19, kAk31 = 20, kAk12 = 21, kAk22 = 22, kAk32 = 23, kAk13 = 24, kAk23 = 25,
  kAk33 = 26,
  kAbx = 27, kAby = 28, kAbz = 29,      // accel biases (nabla)
  kAq2x = 30, kAq2y = 31, kAq2z = 32,   // quadratic K2
  kAkwx = 33, kAkwy = 34, kAkwz = 35,   // angular-rate coupling Kw
  kLox = 36, kLoy = 37, kLoz = 38,      // outer lever arm dl^b
  kRix = 39, kRiy = 40, kRiz = 41,      // inner lever arm dr^b (accel-triad offset, size effect)
  kDta = 42,                            // accel/gyro time asynchrony dt_a
  // size effect of each accelerometer beyond the common point (calib::SizeParam order,
  // docs/calibration-model.md section 10); active only in CalibModel::kPaperSize
  kSxy = 43, kSxz = 44, kSyx = 45, kSyz = 46, kSzx = 47, kSzy = 48,
  kNumStates = 49
};

constexpr int kNumNavStates = 9;                          // phi, dv, dp
constexpr int kNumCalStates = kNumStates - kNumNavStates;  // 40
constexpr int kCalBase = kNumNavStates;
constexpr int kSizeBase = kSxy;  // first size-effect state (kSizeBase + calib::SizeParam)

// ImuParams index (common/imu_params.h order) of calibration state s (kCalBase <= s < kNumStates),
// -1 for the size-effect states (not in ImuParams).
int imu_param_of_state(int s);
// Calibration state of ImuParams index i (0..33).
int state_of_imu_param(int i);
// Short name of a state (e.g. "phi.E", "gyro.k21", "accel.kw.x").
const char* state_name(int s);

}  // namespace calib
}  // namespace rins
