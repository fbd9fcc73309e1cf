// One compensation: app::Compensation (the firmware's 200 Hz loop) and calib::SensorCompensation (the
// calibration chain) give bit-identical increments, so what was calibrated is what the navigation
// applies. Table-2-size parameters, an IMU rotating at up to 20 deg/s with 20 deg/s^2 angular
// acceleration, a few thousand samples with random variation; a feedback (new set) mid-stream;
// refused sets keep the previous one in both the state and the output.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "app/compensation.h"
#include "calib/compensation.h"
#include "common/units.h"

using namespace rins;

namespace {

constexpr double kTs = 250e-6;  // 4 kHz sample, s

// Table 2 magnitudes: scale ~600 ppm, misalignment ~10 arcmin, biases ~800 ug / 0.08 deg/h,
// K2 ~20 ug/g^2, Kw ~3 (m/s^2)/(rad/s), lever arms tens of mm, lag 0.3 ms. `k` scales all of them.
ImuParams table2_params(double k) {
  ImuParams p;
  const double am = units::kArcmin_rad;
  p.S_g << 637.6e-6, 0, 0, 3.654 * am, 679.0e-6, 0, -2.76 * am, 11.149 * am, 531.2e-6;
  p.b_g_radps = Vec3(-0.0176, 0.0309, 0.0843) * units::kDph_radps;
  p.S_a << 126e-6, 9.122 * am, 7.476 * am, 1.543 * am, 158e-6, -5.134 * am, 3.145 * am, 6.79 * am, 646.1e-6;
  p.b_a_mps2 = Vec3(423.71, -808.47, 687.36) * units::kUg_mps2;
  p.K2_mps2 = Vec3(20.0, 15.0, 25.0) * units::kUg_mps2;
  p.Kw_mps2_per_radps = Vec3(-0.981, -3.301, 3.112);
  p.lever_outer_m = Vec3(30.0, -20.0, 40.0) * units::kMm_m;
  p.lever_inner_m = Vec3(40.0, -30.0, 25.0) * units::kMm_m;
  p.accel_lag_s = 0.3e-3;
  for (int i = 0; i < kNumImuParams; ++i) imu_param_si(p, i) *= k;
  return p;
}

bool bit_equal(const Vec3& a, const Vec3& b) { return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0; }

// Raw (measured) increments of sample n: rotation about a tilted axis, rate ramping at 20 deg/s^2 to
// 20 deg/s (reached at n = 4000, 1 s) and then constant, plus a random rate and force variation
// (vibration-like, 0.5 deg/s and 0.05 m/s^2 rms) and gravity in the body; forward sensor model of
// interfaces.md section 3 with the parameters `p` (lever and lag not modelled: this test is about
// identity of two implementations, the inversion accuracy is asserted on the gyro only).
struct RawSample {
  Vec3 dth, dv, w_true;
};
RawSample raw_sample(int n, const ImuParams& p, std::mt19937_64& rng) {
  std::normal_distribution<double> nd(0.0, 1.0);
  const Vec3 axis = Vec3(1.0, 0.3, 0.5).normalized();
  const double t = n * kTs;
  const double rate = std::min(20.0 * units::kDeg_rad, 20.0 * units::kDeg_rad * t);
  RawSample s;
  s.w_true = axis * rate + Vec3(nd(rng), nd(rng), nd(rng)) * (0.5 * units::kDeg_rad);
  const Vec3 f = Vec3(0.3 * std::sin(t), -0.2, 9.79) + Vec3(nd(rng), nd(rng), nd(rng)) * 0.05;
  const Vec3 wm = (Mat3::Identity() + p.S_g) * s.w_true + p.b_g_radps;
  const Vec3 q = (f / units::kG0_mps2).cwiseProduct(f / units::kG0_mps2);
  const Vec3 fm = (Mat3::Identity() + p.S_a) * f + p.b_a_mps2 + p.K2_mps2.cwiseProduct(q) +
                  p.Kw_mps2_per_radps.cwiseProduct(s.w_true);
  s.dth = wm * kTs;
  s.dv = fm * kTs;
  return s;
}

}  // namespace

TEST(CompensationEquivalence, AppAndCalibGiveBitIdenticalIncrementsWhileRotating) {
  const ImuParams p1 = table2_params(1.0), p2 = table2_params(0.97);  // p2: a feedback mid-stream
  app::Compensation app_c;
  calib::SensorCompensation cal_c;
  ASSERT_TRUE(app_c.set(p1));
  cal_c.set_params(p1);
  std::mt19937_64 rng(20261212);
  constexpr int kN = 6000;  // 1.5 s: 1 s of angular acceleration, 0.5 s at 20 deg/s
  int differing = 0;
  double max_gyro_err_radps = 0.0, min_dv_change_mps = 1e9;
  for (int n = 0; n < kN; ++n) {
    if (n == 3000) {  // closed-loop feedback of new estimates, history kept in both
      ASSERT_TRUE(app_c.set(p2));
      cal_c.set_params(p2);
    }
    const ImuParams& p = n < 3000 ? p1 : p2;
    const RawSample s = raw_sample(n, p, rng);
    Vec3 a_th = s.dth, a_dv = s.dv;
    app_c.apply(&a_th, &a_dv, kTs);
    Vec3 c_th, c_dv;
    cal_c.compensate(s.dth, s.dv, kTs, &c_th, &c_dv);
    if (!bit_equal(a_th, c_th) || !bit_equal(a_dv, c_dv)) ++differing;
    max_gyro_err_radps = std::max(max_gyro_err_radps, (a_th / kTs - s.w_true).norm());
    min_dv_change_mps = std::min(min_dv_change_mps, (a_dv - s.dv).norm());
  }
  EXPECT_EQ(differing, 0) << "of " << kN << " samples";
  // Not a pass-through: the gyro model is inverted (1e-12 rad/s = 2e-7 deg/h; the rate is 0.35
  // rad/s, rounding ~1e-16 relative) and every velocity increment is corrected at least by the
  // accelerometer bias (~1100 ug * 250 us = 2.7e-6 m/s) plus the other terms (1e-7 m/s: no sample
  // where bias, scale, Kw and K2 corrections all cancel).
  EXPECT_LT(max_gyro_err_radps, 1e-12);
  EXPECT_GT(min_dv_change_mps, 1e-7);
  EXPECT_EQ(std::memcmp(&app_c.params(), &cal_c.params(), sizeof(ImuParams)), 0);
}

TEST(CompensationEquivalence, RefusedSetKeepsThePreviousOneAndTheHistory) {
  const ImuParams p = table2_params(1.0);
  app::Compensation app_c;
  calib::SensorCompensation cal_c;
  ASSERT_TRUE(app_c.set(p));
  cal_c.set_params(p);
  ImuParams singular = p;
  singular.S_a.row(1) = Vec3(0.0, -1.0, 0.0).transpose();  // I + S_a has a zero row
  ImuParams nan_set = p;
  nan_set.accel_lag_s = std::nan("");
  ImuParams inf_set = p;
  inf_set.Kw_mps2_per_radps.y() = INFINITY;
  std::mt19937_64 rng(7);
  int differing = 0;
  for (int n = 0; n < 2000; ++n) {
    if (n == 500) { EXPECT_FALSE(app_c.set(singular)); }
    if (n == 1000) { EXPECT_FALSE(app_c.set(nan_set)); }
    if (n == 1500) { EXPECT_FALSE(app_c.set(inf_set)); }
    const RawSample s = raw_sample(n, p, rng);
    Vec3 a_th = s.dth, a_dv = s.dv, c_th, c_dv;
    app_c.apply(&a_th, &a_dv, kTs);
    cal_c.compensate(s.dth, s.dv, kTs, &c_th, &c_dv);
    if (!bit_equal(a_th, c_th) || !bit_equal(a_dv, c_dv)) ++differing;
  }
  EXPECT_EQ(differing, 0);
  EXPECT_EQ(app_c.params().S_a(1, 1), p.S_a(1, 1));
  EXPECT_EQ(app_c.params().accel_lag_s, p.accel_lag_s);
}

TEST(CompensationEquivalence, ZeroParametersAreAnExactPassThroughAndLeaveNoHistory) {
  app::Compensation c;  // default: all zero
  std::mt19937_64 rng(3);
  const ImuParams zero;
  for (int n = 0; n < 100; ++n) {
    const RawSample s = raw_sample(n, zero, rng);
    Vec3 th = s.dth, dv = s.dv;
    c.apply(&th, &dv, kTs);
    ASSERT_TRUE(bit_equal(th, s.dth));
    ASSERT_TRUE(bit_equal(dv, s.dv));
  }
  // Switching to a real set: the first sample has no previous rate (wdot = 0), exactly as a fresh
  // calib::SensorCompensation.
  const ImuParams p = table2_params(1.0);
  ASSERT_TRUE(c.set(p));
  calib::SensorCompensation cal;
  cal.set_params(p);
  for (int n = 100; n < 200; ++n) {
    const RawSample s = raw_sample(n, p, rng);
    Vec3 th = s.dth, dv = s.dv, c_th, c_dv;
    c.apply(&th, &dv, kTs);
    cal.compensate(s.dth, s.dv, kTs, &c_th, &c_dv);
    ASSERT_TRUE(bit_equal(th, c_th) && bit_equal(dv, c_dv)) << "sample " << n;
  }
}
