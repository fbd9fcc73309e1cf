#include "common/imu_params.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "common/units.h"

namespace {

TEST(ImuParams, NamesAreTheContractAndUnique) {
  std::set<std::string> names;
  for (int i = 0; i < rins::kNumImuParams; ++i) {
    const auto& info = rins::imu_param_info(i);
    EXPECT_TRUE(names.insert(info.name).second) << info.name;
    EXPECT_EQ(rins::imu_param_index(info.name), i);
    EXPECT_GT(info.si_per_unit, 0.0);
  }
  EXPECT_EQ(names.size(), 34u);
  EXPECT_EQ(rins::imu_param_index("gyro.bias.q"), -1);
  EXPECT_EQ(rins::imu_param_index("gyro.bias.x "), -1);
  EXPECT_EQ(rins::imu_param_index(nullptr), -1);
}

TEST(ImuParams, EverySlotIsDistinctAndMapsToTheDocumentedMatrixEntry) {
  rins::ImuParams p;
  for (int i = 0; i < rins::kNumImuParams; ++i) rins::imu_param_si(p, i) = 1000.0 + i;
  // Upper triangle of S_g stays zero: the gyro model is lower triangular.
  EXPECT_EQ(p.S_g(0, 1), 0.0);
  EXPECT_EQ(p.S_g(0, 2), 0.0);
  EXPECT_EQ(p.S_g(1, 2), 0.0);
  EXPECT_EQ(p.S_g(1, 0), 1000.0 + rins::imu_param_index("gyro.misalign.yx"));
  EXPECT_EQ(p.S_g(2, 1), 1000.0 + rins::imu_param_index("gyro.misalign.zy"));
  EXPECT_EQ(p.S_a(0, 2), 1000.0 + rins::imu_param_index("accel.misalign.xz"));
  EXPECT_EQ(p.S_a(2, 0), 1000.0 + rins::imu_param_index("accel.misalign.zx"));
  EXPECT_EQ(p.S_a(1, 1), 1000.0 + rins::imu_param_index("accel.scale.y"));
  EXPECT_EQ(p.Kw_mps2_per_radps.z(), 1000.0 + rins::imu_param_index("accel.kw.z"));
  EXPECT_EQ(p.accel_lag_s, 1000.0 + 33);
  for (int i = 0; i < rins::kNumImuParams; ++i) EXPECT_EQ(rins::imu_param_si(p, i), 1000.0 + i);
}

TEST(ImuParams, UnitConversions) {
  using namespace rins::units;
  EXPECT_NEAR(rins::imu_param_info(0).si_per_unit, 4.84813681109536e-06, 1e-18);
  EXPECT_NEAR(kDph_radps, 4.84813681109536e-06, 1e-18);  // 1 deg/h = 1 arcsec/s
  EXPECT_NEAR(kUg_mps2, 9.80665e-6, 1e-18);
  EXPECT_NEAR(rins::imu_param_info(rins::imu_param_index("accel.misalign.zy")).si_per_unit,
              4.84813681109536e-06, 1e-18);
}

}  // namespace
