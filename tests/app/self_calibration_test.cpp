// app::SelfCalibration (the 43-state filter inside the firmware) and its gimbal kinematics from the
// encoders (app::GimbalTracker): rates and angular accelerations against closed-form rotations,
// the encoder quantisation telescopes, stale / glitched / non-finite readings are bridged with the
// gyros and counted; the plugin's life cycle (inactive unless configured, calibrated-start rule,
// the lever-arm offset of the navigation point, end() storing the estimates only after a completed
// path). The whole self-calibration on the emulated board, statistically: ctest app_selfcal_consistency.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "app/self_calibration.h"
#include "nav/attitude.h"
#include "nav/earth.h"

using namespace rins;

namespace {
constexpr double kT = 0.005;  // s, one navigation cycle
constexpr double kPi = 3.14159265358979323846;

Mat3 gimbal(double outer, double inner) { return nav::rot_x(outer) * nav::rot_z(inner); }

// Trapezoidal angle profile: accelerate at a to rate w, cruise, decelerate; starts at t = 0.
double trapezoid(double t, double a, double w, double t_cruise_end) {
  const double ta = w / a;
  if (t <= 0.0) return 0.0;
  if (t <= ta) return 0.5 * a * t * t;
  if (t <= t_cruise_end) return 0.5 * a * ta * ta + w * (t - ta);
  const double u = std::min(t - t_cruise_end, ta);
  return 0.5 * a * ta * ta + w * (t_cruise_end - ta) + w * u - 0.5 * a * u * u;
}
}  // namespace

TEST(GimbalTracker, ConstantRateAboutEitherAxisGivesTheRateExactly) {
  const double w = 20.0 * kPi / 180.0;  // rad/s, the path rate
  for (int axis = 0; axis < 2; ++axis) {
    app::GimbalTracker g;
    const double inner0 = 0.3;  // the outer axis seen from the body depends on the inner angle
    for (int k = 0; k <= 400; ++k) {
      const double a = w * k * kT;
      const double outer = axis == 0 ? a : 0.0, inner = axis == 0 ? inner0 : inner0 + a;
      g.update(outer, inner, true, Vec3::Zero(), kT);
      if (k < 2) continue;
      // Body-frame relative rate: about the outer axis x_t expressed in body = R_z(inner)^T e_x, or
      // about the body z axis.
      const Vec3 expect = axis == 0 ? Vec3(nav::rot_z(inner0).transpose() * Vec3(w, 0.0, 0.0)) : Vec3(0.0, 0.0, w);
      ASSERT_LT((g.rate_radps() - expect).norm(), 1e-10) << k;
      ASSERT_LT(g.accel_radps2().norm(), 1e-7) << k;
      ASSERT_LT((g.C_b_t_end() - gimbal(outer, inner)).norm(), 1e-12);
      const double am = w * (k - 0.5) * kT;
      ASSERT_LT((g.C_b_t_mid() - gimbal(axis == 0 ? am : 0.0, axis == 0 ? inner0 : inner0 + am)).norm(), 1e-12);
    }
    EXPECT_EQ(g.fallbacks(), 0u);
  }
}

TEST(GimbalTracker, RampGivesTheAngularAcceleration) {
  const double a = 20.0 * kPi / 180.0, w = a;  // 20 deg/s^2 to 20 deg/s: 1 s ramps
  app::GimbalTracker g;
  int checked = 0;
  for (int k = 0; k <= 1400; ++k) {
    const double t = k * kT;
    g.update(0.0, trapezoid(t, a, w, 5.0), true, Vec3::Zero(), kT);
    if (k < 2) continue;
    // Mean rate over the cycle = rate at its midpoint (linear in a ramp); the difference of two
    // consecutive means is the acceleration at the cycle start.
    const double tm = t - 0.5 * kT;
    const double expect_w = tm <= 1.0 ? a * tm : (tm <= 5.0 ? w : std::max(0.0, w - a * (tm - 5.0)));
    if (std::fabs(tm - 1.0) > kT && std::fabs(tm - 5.0) > kT && std::fabs(tm - 6.0) > kT) {
      ASSERT_NEAR(g.rate_radps().z(), expect_w, 1e-9) << t;
      const double ts = t - kT;
      const double expect_a = ts < 1.0 ? a : (ts < 5.0 ? 0.0 : (ts < 6.0 ? -a : 0.0));
      ASSERT_NEAR(g.accel_radps2().z(), expect_a, 1e-6) << t;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1300);
}

TEST(GimbalTracker, EncoderQuantisationTelescopes) {
  const double q = 2.0 * kPi / 8388608.0;  // 23-bit encoder LSB, rad
  const double w = 20.0 * kPi / 180.0;
  app::GimbalTracker g;
  Vec3 sum = Vec3::Zero();
  const double inner_end = std::floor(w * 600 * kT / q) * q;
  for (int k = 0; k <= 600; ++k) {
    const double inner = std::floor(w * k * kT / q) * q;
    g.update(0.0, inner, true, Vec3::Zero(), kT);
    if (k > 0) {
      sum += g.rotation_rad();
      // Each cycle's rate is within one LSB per cycle of the true one.
      ASSERT_LT(std::fabs(g.rate_radps().z() - w), q / kT + 1e-12);
    }
  }
  EXPECT_NEAR(sum.z(), inner_end, 1e-12);  // the errors do not accumulate
  EXPECT_LT(std::fabs(sum.x()) + std::fabs(sum.y()), 1e-15);
}

TEST(GimbalTracker, StaleGlitchedAndNonFiniteReadingsAreBridgedWithTheGyrosAndCounted) {
  const double w = 0.2;  // rad/s about the body z axis
  const Vec3 gyro_d(0.0, 0.0, w * kT);  // what the gyros say about the relative rotation per cycle
  app::GimbalTracker g;
  g.update(0.0, 0.0, true, gyro_d, kT);
  g.update(0.0, w * kT, true, gyro_d, kT);
  EXPECT_EQ(g.fallbacks(), 0u);
  g.update(0.0, 123.0, false, gyro_d, kT);  // stale flag: the reading is ignored
  EXPECT_EQ(g.fallbacks(), 1u);
  EXPECT_NEAR(g.rate_radps().z(), w, 1e-12);
  EXPECT_LT((g.C_b_t_end() - gimbal(0.0, 2 * w * kT)).norm(), 1e-12);
  g.update(0.0, 1.5, true, gyro_d, kT);  // a glitch: 1.5 rad in 5 ms is beyond kMaxRate_radps
  EXPECT_EQ(g.fallbacks(), 2u);
  EXPECT_NEAR(g.rate_radps().z(), w, 1e-12);
  g.update(std::numeric_limits<double>::quiet_NaN(), 0.0, true, gyro_d, kT);
  EXPECT_EQ(g.fallbacks(), 3u);
  EXPECT_TRUE(std::isfinite(g.C_b_t_end().sum()));
  // The next good reading re-anchors to the encoders.
  g.update(0.0, 5 * w * kT, true, gyro_d, kT);
  EXPECT_EQ(g.fallbacks(), 3u);
  EXPECT_LT((g.C_b_t_end() - gimbal(0.0, 5 * w * kT)).norm(), 1e-12);
  EXPECT_NEAR(g.rate_radps().z(), w, 1e-9);
}

namespace {
app::SelfCalConfig test_config() {
  app::SelfCalConfig c;
  c.filter = calib::default_calib_config(2.908882086657216e-8, 1.96133e-5, 0.0, 0.0);
  c.lat_rad = 28.2 * kPi / 180.0;
  c.lon_rad = 113.0 * kPi / 180.0;
  c.h_m = 50.0;
  return c;
}
nav::NavState base_state(const app::SelfCalConfig& c) {
  nav::NavState s;
  s.q_b_n = nav::quat_from_rotvec(Vec3(0.01, -0.02, 0.3));
  s.lat_rad = c.lat_rad;
  s.lon_rad = c.lon_rad;
  s.h_m = c.h_m;
  return s;
}
}  // namespace

TEST(SelfCalibration, InactiveUntilConfigured) {
  static app::SelfCalibration sc;  // ~60 kB: not on the stack
  EXPECT_FALSE(sc.begin(nav::NavState(), 0.0, ImuParams()));
  EXPECT_FALSE(sc.active());
  app::NavCorrection corr;
  ImuParams p;
  EXPECT_FALSE(sc.take_nav_correction(&corr));
  EXPECT_FALSE(sc.take_params(&p));
  EXPECT_FALSE(sc.background_slice(1000));
  EXPECT_FALSE(sc.end(true, &p));
  EXPECT_EQ(sc.counters().runs, 0u);
}

TEST(SelfCalibration, CalibratedStartRuleAndTheLeverArmOffsetOfTheNavigationPoint) {
  static app::SelfCalibration sc;
  const app::SelfCalConfig cfg = test_config();
  sc.configure(cfg);
  const nav::NavState s = base_state(cfg);
  EXPECT_TRUE(sc.begin(s, 300.0, ImuParams()));
  EXPECT_TRUE(sc.active());
  EXPECT_FALSE(sc.calibrated_start());
  EXPECT_FALSE(sc.reference_attitude());
  app::NavCorrection corr;
  EXPECT_FALSE(sc.take_nav_correction(&corr));  // no lever arm: the strapdown is where it should be

  ImuParams stored;
  stored.S_g(0, 0) = 600e-6;
  stored.lever_outer_m = Vec3(0.03, -0.02, 0.04);
  sc.begin(s, 300.0, stored);
  EXPECT_TRUE(sc.calibrated_start());
  EXPECT_TRUE(sc.reference_attitude());
  ASSERT_TRUE(sc.take_nav_correction(&corr));
  // Correcting the strapdown (L -= dL ...) moves it from the rotation centre to centre + C l.
  const Vec3 l_n = nav::dcm_from_quat(s.q_b_n) * stored.lever_outer_m;
  const double RMh = nav::meridian_radius_m(s.lat_rad) + s.h_m;
  const double RNh = nav::prime_vertical_radius_m(s.lat_rad) + s.h_m;
  EXPECT_NEAR(-corr.dlat_rad * RMh, l_n.y(), 1e-12);
  EXPECT_NEAR(-corr.dlon_rad * RNh * std::cos(s.lat_rad), l_n.x(), 1e-12);
  EXPECT_NEAR(-corr.dh_m, l_n.z(), 1e-15);
  EXPECT_EQ(corr.phi_n_rad.norm(), 0.0);
  EXPECT_FALSE(sc.take_nav_correction(&corr));  // taken once

  // With reference_attitude_tau_s = 0 a calibrated start keeps the strapdown attitude.
  app::SelfCalConfig c0 = cfg;
  c0.filter.reference_attitude_tau_s = 0.0;
  sc.configure(c0);
  sc.begin(s, 300.0, stored);
  EXPECT_TRUE(sc.calibrated_start());
  EXPECT_FALSE(sc.reference_attitude());
}

TEST(SelfCalibration, StaticCyclesFeedBackAndTheResultIsStoredOnlyAfterACompletedPath) {
  static app::SelfCalibration sc;
  const app::SelfCalConfig cfg = test_config();
  sc.configure(cfg);
  nav::NavState s = base_state(cfg);
  ImuParams start;
  start.b_g_radps = Vec3(1e-7, -2e-7, 3e-7);
  sc.begin(s, 0.0, start);
  nav::CycleData cd;
  cd.T_s = kT;
  cd.C_b_n_mid = nav::dcm_from_quat(s.q_b_n);
  app::CalCycle c;
  c.T_s = kT;
  c.nav = &cd;
  c.state = &s;
  int feedbacks = 0;
  for (int k = 1; k <= 400; ++k) {  // 2 s static: 20 epochs
    c.t_s = k * kT;
    sc.on_cycle(c);
    app::NavCorrection corr;
    if (sc.take_nav_correction(&corr)) ++feedbacks;
    while (sc.background_slice(2000)) {
    }
  }
  EXPECT_GE(feedbacks, 19);
  EXPECT_EQ(sc.counters().cycles, 400u);
  EXPECT_EQ(sc.counters().skipped_cycles, 0u);
  EXPECT_EQ(sc.gimbal().fallbacks(), 0u);
  // A cycle without nav data is skipped and counted.
  app::CalCycle bad = c;
  bad.nav = nullptr;
  sc.on_cycle(bad);
  EXPECT_EQ(sc.counters().skipped_cycles, 1u);
  // An aborted path stores nothing; a completed one hands over the filter's total estimates.
  ImuParams out = start;
  EXPECT_FALSE(sc.end(false, &out));
  EXPECT_FALSE(sc.finished());
  sc.begin(s, 0.0, start);
  for (int k = 1; k <= 40; ++k) {
    c.t_s = k * kT;
    sc.on_cycle(c);
    while (sc.background_slice(2000)) {
    }
  }
  ASSERT_TRUE(sc.end(true, &out));
  EXPECT_TRUE(sc.finished());
  const ImuParams tot = sc.filter().estimate_total();
  for (int i = 0; i < kNumImuParams; ++i) EXPECT_EQ(imu_param_si(out, i), imu_param_si(tot, i)) << i;
  EXPECT_FALSE(sc.active());
  EXPECT_FALSE(sc.end(true, &out));  // once
}
