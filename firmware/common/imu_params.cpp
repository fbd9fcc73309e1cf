#include "common/imu_params.h"

#include "common/units.h"

namespace rins {
namespace {

using namespace units;
constexpr ImuParamInfo kInfo[kNumImuParams] = {
    {"gyro.bias.x", "deg/h", kDph_radps},
    {"gyro.bias.y", "deg/h", kDph_radps},
    {"gyro.bias.z", "deg/h", kDph_radps},
    {"gyro.scale.x", "ppm", kPpm},
    {"gyro.scale.y", "ppm", kPpm},
    {"gyro.scale.z", "ppm", kPpm},
    {"gyro.misalign.yx", "arcsec", kArcsec_rad},
    {"gyro.misalign.zx", "arcsec", kArcsec_rad},
    {"gyro.misalign.zy", "arcsec", kArcsec_rad},
    {"accel.bias.x", "ug", kUg_mps2},
    {"accel.bias.y", "ug", kUg_mps2},
    {"accel.bias.z", "ug", kUg_mps2},
    {"accel.scale.x", "ppm", kPpm},
    {"accel.scale.y", "ppm", kPpm},
    {"accel.scale.z", "ppm", kPpm},
    {"accel.misalign.xy", "arcsec", kArcsec_rad},
    {"accel.misalign.xz", "arcsec", kArcsec_rad},
    {"accel.misalign.yx", "arcsec", kArcsec_rad},
    {"accel.misalign.yz", "arcsec", kArcsec_rad},
    {"accel.misalign.zx", "arcsec", kArcsec_rad},
    {"accel.misalign.zy", "arcsec", kArcsec_rad},
    {"accel.quad.x", "ug/g^2", kUg_mps2},
    {"accel.quad.y", "ug/g^2", kUg_mps2},
    {"accel.quad.z", "ug/g^2", kUg_mps2},
    {"accel.kw.x", "(m/s^2)/(rad/s)", 1.0},
    {"accel.kw.y", "(m/s^2)/(rad/s)", 1.0},
    {"accel.kw.z", "(m/s^2)/(rad/s)", 1.0},
    {"lever.outer.x", "mm", kMm_m},
    {"lever.outer.y", "mm", kMm_m},
    {"lever.outer.z", "mm", kMm_m},
    {"lever.inner.x", "mm", kMm_m},
    {"lever.inner.y", "mm", kMm_m},
    {"lever.inner.z", "mm", kMm_m},
    {"timing.accel_lag", "ms", kMs_s},
};

bool str_eq(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}

// (row, col) of the accel misalignment entries 15..20: xy xz yx yz zx zy.
constexpr int kAccMisRow[6] = {0, 0, 1, 1, 2, 2};
constexpr int kAccMisCol[6] = {1, 2, 0, 2, 0, 1};
// gyro misalignment 6..8: yx zx zy.
constexpr int kGyrMisRow[3] = {1, 2, 2};
constexpr int kGyrMisCol[3] = {0, 0, 1};

}  // namespace

const ImuParamInfo& imu_param_info(int index) {
  if (index < 0 || index >= kNumImuParams) index = 0;
  return kInfo[index];
}

int imu_param_index(const char* name) {
  if (name == nullptr) return -1;
  for (int i = 0; i < kNumImuParams; ++i)
    if (str_eq(kInfo[i].name, name)) return i;
  return -1;
}

double& imu_param_si(ImuParams& p, int i) {
  if (i < 3) return p.b_g_radps[i < 0 ? 0 : i];
  if (i < 6) return p.S_g(i - 3, i - 3);
  if (i < 9) return p.S_g(kGyrMisRow[i - 6], kGyrMisCol[i - 6]);
  if (i < 12) return p.b_a_mps2[i - 9];
  if (i < 15) return p.S_a(i - 12, i - 12);
  if (i < 21) return p.S_a(kAccMisRow[i - 15], kAccMisCol[i - 15]);
  if (i < 24) return p.K2_mps2[i - 21];
  if (i < 27) return p.Kw_mps2_per_radps[i - 24];
  if (i < 30) return p.lever_outer_m[i - 27];
  if (i < 33) return p.lever_inner_m[i - 30];
  return p.accel_lag_s;
}

double imu_param_si(const ImuParams& p, int i) { return imu_param_si(const_cast<ImuParams&>(p), i); }

bool imu_params_nominal(const ImuParams& p) {
  for (int i = 0; i < kNumImuParams; ++i)
    if (imu_param_si(p, i) != 0.0) return false;
  return true;
}

}  // namespace rins
