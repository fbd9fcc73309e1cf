#include "calib/states.h"

#include "common/imu_params.h"

namespace rins {
namespace calib {
namespace {

// State of each ImuParams index 0..33 (common/imu_params.h order).
constexpr int kStateOfParam[kNumImuParams] = {
    kGbx,  kGby,  kGbz,                       // gyro.bias.x/y/z
    kGk11, kGk22, kGk33,                      // gyro.scale.x/y/z
    kGk21, kGk31, kGk32,                      // gyro.misalign.yx/zx/zy
    kAbx,  kAby,  kAbz,                       // accel.bias.x/y/z
    kAk11, kAk22, kAk33,                      // accel.scale.x/y/z
    kAk12, kAk13, kAk21, kAk23, kAk31, kAk32, // accel.misalign.xy/xz/yx/yz/zx/zy
    kAq2x, kAq2y, kAq2z,                      // accel.quad
    kAkwx, kAkwy, kAkwz,                      // accel.kw
    kLox,  kLoy,  kLoz,                       // lever.outer
    kRix,  kRiy,  kRiz,                       // lever.inner
    kDta,                                     // timing.accel_lag
};

constexpr const char* kNames[kNumStates] = {
    "phi.E", "phi.N", "phi.U", "dv.E", "dv.N", "dv.U", "dp.lat", "dp.lon", "dp.h",
    "gyro.k11", "gyro.k21", "gyro.k31", "gyro.k22", "gyro.k32", "gyro.k33",
    "gyro.bias.x", "gyro.bias.y", "gyro.bias.z",
    "accel.k11", "accel.k21", "accel.k31", "accel.k12", "accel.k22", "accel.k32", "accel.k13",
    "accel.k23", "accel.k33", "accel.bias.x", "accel.bias.y", "accel.bias.z",
    "accel.quad.x", "accel.quad.y", "accel.quad.z", "accel.kw.x", "accel.kw.y", "accel.kw.z",
    "lever.outer.x", "lever.outer.y", "lever.outer.z", "lever.inner.x", "lever.inner.y",
    "lever.inner.z", "timing.accel_lag", "size.xy", "size.xz", "size.yx", "size.yz", "size.zx",
    "size.zy"};

}  // namespace

int state_of_imu_param(int i) {
  if (i < 0 || i >= kNumImuParams) return -1;
  return kStateOfParam[i];
}

int imu_param_of_state(int s) {
  for (int i = 0; i < kNumImuParams; ++i)
    if (kStateOfParam[i] == s) return i;
  return -1;
}

const char* state_name(int s) {
  if (s < 0 || s >= kNumStates) return "?";
  return kNames[s];
}

}  // namespace calib
}  // namespace rins
