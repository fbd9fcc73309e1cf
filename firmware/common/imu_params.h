// The calibration parameters of docs/interfaces.md section 3, in SI, in the forward (error)
// sense the emulator applies to true quantities:
//     w_meas = (I + S_g) w_true + b_g + noise                       S_g lower triangular
//     f_meas = (I + S_a) f_true + b_a + K2 .* (f_true/g0)^2 + Kw .* w_true + noise
// Estimates are reported in the same sense (error = estimate - truth). The name table converts each
// scalar between SI and its reporting unit; its order is the order of the filter's calibration states
// (paper eq. 19 order differs per block; the filter maps names to its own indices).
#pragma once

#include "common/types.h"

namespace rins {

struct ImuParams {
  Mat3 S_g = Mat3::Zero();          // gyro scale (diag, dimensionless) and misalignment (rad), lower tri
  Vec3 b_g_radps = Vec3::Zero();    // gyro bias
  Mat3 S_a = Mat3::Zero();          // accel scale (diag) and misalignment (off-diag, rad)
  Vec3 b_a_mps2 = Vec3::Zero();     // accel bias
  Vec3 K2_mps2 = Vec3::Zero();      // quadratic: error = K2_mps2 .* (f/g0)^2, i.e. m/s^2 at 1 g
  Vec3 Kw_mps2_per_radps = Vec3::Zero();  // angular-rate coupling of each accel to its own-axis rate
  Vec3 lever_outer_m = Vec3::Zero();      // body-frame vector, turntable rotation centre -> IMU centre
  Vec3 lever_inner_m = Vec3::Zero();      // body-frame vector, IMU (gyro) centre -> accel-triad centre
  double accel_lag_s = 0.0;               // accel data lag behind gyro data (after FOG-delay comp.)
};

constexpr int kNumImuParams = 34;

struct ImuParamInfo {
  const char* name;     // interfaces.md name, e.g. "gyro.bias.x"
  const char* unit;     // reporting unit, e.g. "deg/h"
  double si_per_unit;   // SI value of one reporting unit (value_si = value_unit * si_per_unit)
};

// Table of all 34 parameters, in this order:
//  0..2   gyro.bias.x/y/z            3..5   gyro.scale.x/y/z          6..8  gyro.misalign.yx/zx/zy
//  9..11  accel.bias.x/y/z           12..14 accel.scale.x/y/z
//  15..20 accel.misalign.xy/xz/yx/yz/zx/zy                             21..23 accel.quad.x/y/z
//  24..26 accel.kw.x/y/z             27..29 lever.outer.x/y/z          30..32 lever.inner.x/y/z
//  33     timing.accel_lag
const ImuParamInfo& imu_param_info(int index);
// Index of a name, or -1 when unknown (exact, case-sensitive match).
int imu_param_index(const char* name);
// SI value of parameter `index` (a reference into the struct, so it can be read and written).
double& imu_param_si(ImuParams& p, int index);
double imu_param_si(const ImuParams& p, int index);
// True when every parameter is zero: the nominal sensor model (no compensation, an uncalibrated IMU).
bool imu_params_nominal(const ImuParams& p);

// The warning every tool attaches to a result whose self-calibration began from nominal parameters
// (a board's first calibration, one pass) and was not relinearised on its path: its estimates and
// sigmas are not trustworthy (docs/calibration-results.md); calibrating again from the stored set
// gives consistent ones.
constexpr const char kNominalStartWarning[] =
    "self-calibration from nominal (uncalibrated) parameters without relinearisation: the linearisation "
    "about the uncalibrated start leaves some estimates several sigma off; calibrate again from the stored "
    "set (a second pass or boot), or relinearise this one ([filter] relinearise_fraction = 0.5), before "
    "using these sigmas";

// Accepted range of each parameter for a set written from outside (the link's PARAM_WRITE), in its
// reporting unit, both ends included (docs/interfaces.md section 3): physical bounds of the sensors
// and the mounting, far outside any real calibration and inside what the compensation handles.
struct ImuParamRange {
  double min, max;  // reporting unit
};
const ImuParamRange& imu_param_range(int index);
// Largest 1-norm condition number of I + S_g and I + S_a a checked set may have.
constexpr double kMaxCompensationCondition = 1e3;

enum class ParamFault : std::uint8_t { kNone, kOutOfRange, kSingular };
struct ParamCheck {
  ParamFault fault = ParamFault::kNone;
  int index = -1;  // kOutOfRange: the parameter; kSingular: 0 = gyro (I + S_g), 1 = accel (I + S_a)
};
// A set is accepted when every value is finite and normal or zero (no subnormal), I + S_g and I + S_a
// are invertible with a condition number <= kMaxCompensationCondition, and every value lies in its
// range; checked in this order, the first fault is returned. Bounded, no heap.
ParamCheck check_imu_params(const ImuParams& p);
// The value test of check_imu_params (finite, and normal or zero); also for a value before its unit
// conversion (a subnormal in reporting units may underflow to 0 in SI).
bool imu_param_value_ok(double v);

}  // namespace rins
