#include "common/imu_params.h"

#include <cmath>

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

// Ranges in reporting units (docs/interfaces.md section 3, "Accepted ranges").
constexpr ImuParamRange kBiasG = {-1000.0, 1000.0};        // deg/h (0.28 deg/s)
constexpr ImuParamRange kScale = {-10000.0, 10000.0};      // ppm (1 %)
constexpr ImuParamRange kMisalign = {-3600.0, 3600.0};     // arcsec (1 deg)
constexpr ImuParamRange kBiasA = {-100000.0, 100000.0};    // ug (0.1 g)
constexpr ImuParamRange kQuad = {-10000.0, 10000.0};       // ug/g^2
constexpr ImuParamRange kKw = {-100.0, 100.0};             // (m/s^2)/(rad/s)
constexpr ImuParamRange kLeverOuter = {-500.0, 500.0};     // mm
constexpr ImuParamRange kLeverInner = {-200.0, 200.0};     // mm
constexpr ImuParamRange kLag = {-20.0, 20.0};               // ms (an estimate of a zero lag may be negative)
constexpr ImuParamRange kRange[kNumImuParams] = {
    kBiasG, kBiasG, kBiasG, kScale, kScale, kScale, kMisalign, kMisalign, kMisalign,
    kBiasA, kBiasA, kBiasA, kScale, kScale, kScale,
    kMisalign, kMisalign, kMisalign, kMisalign, kMisalign, kMisalign,
    kQuad, kQuad, kQuad, kKw, kKw, kKw,
    kLeverOuter, kLeverOuter, kLeverOuter, kLeverInner, kLeverInner, kLeverInner, kLag};

// 1-norm condition number of M (infinity when M is singular or not finite).
double condition_1(const Mat3& M) {
  const double det = M.determinant();
  if (!std::isfinite(det) || det == 0.0) return HUGE_VAL;
  const Mat3 inv = M.inverse();
  const double c = M.cwiseAbs().colwise().sum().maxCoeff() * inv.cwiseAbs().colwise().sum().maxCoeff();
  return std::isfinite(c) ? c : HUGE_VAL;
}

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

const ImuParamRange& imu_param_range(int index) {
  if (index < 0 || index >= kNumImuParams) index = 0;
  return kRange[index];
}

bool imu_param_value_ok(double v) { return std::isfinite(v) && (v == 0.0 || std::isnormal(v)); }

ParamCheck check_imu_params(const ImuParams& p) {
  ParamCheck r;
  for (int i = 0; i < kNumImuParams; ++i) {
    if (!imu_param_value_ok(imu_param_si(p, i))) {
      r.fault = ParamFault::kOutOfRange;
      r.index = i;
      return r;
    }
  }
  const Mat3 mats[2] = {Mat3::Identity() + p.S_g, Mat3::Identity() + p.S_a};
  for (int m = 0; m < 2; ++m) {
    if (!(condition_1(mats[m]) <= kMaxCompensationCondition)) {
      r.fault = ParamFault::kSingular;
      r.index = m;
      return r;
    }
  }
  for (int i = 0; i < kNumImuParams; ++i) {
    const double v = imu_param_si(p, i) / kInfo[i].si_per_unit;
    if (!(v >= kRange[i].min && v <= kRange[i].max)) {
      r.fault = ParamFault::kOutOfRange;
      r.index = i;
      return r;
    }
  }
  return r;
}

bool imu_params_nominal(const ImuParams& p) {
  for (int i = 0; i < kNumImuParams; ++i)
    if (imu_param_si(p, i) != 0.0) return false;
  return true;
}

}  // namespace rins
