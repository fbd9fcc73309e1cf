// Truth model: Table 1 attitudes, increments against closed forms, lever-arm physics by finite
// differences, quadrature across acceleration switches, hardware-in-the-loop commands.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <memory>

#include "common/units.h"
#include "emu/truth.h"

using namespace rins;
using namespace rins::emu;
using units::kDeg_rad;

namespace {

Vec3 dir(char c) {
  switch (c) {
    case 'E': return Vec3(1, 0, 0);
    case 'W': return Vec3(-1, 0, 0);
    case 'N': return Vec3(0, 1, 0);
    case 'S': return Vec3(0, -1, 0);
    case 'U': return Vec3(0, 0, 1);
    default: return Vec3(0, 0, -1);  // 'D'
  }
}

Scenario lever_scenario() {
  Scenario s = default_scenario();
  s.truth.lever_outer_m = Vec3(0.030, -0.020, 0.040);
  s.truth.lever_inner_m = Vec3(0.004, -0.003, 0.0025);
  return s;
}

Mat3 Rx(double a) {
  Mat3 m;
  m << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
  return m;
}
Mat3 Rz(double a) {
  Mat3 m;
  m << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
  return m;
}

// Integrals of cos and sin of theta(t) = theta_a + r (t - a) over a length-L interval.
void trig_integrals(double th_a, double r, double L, double* Sc, double* Ss) {
  const double h = 0.5 * r * L, m = th_a + h;
  *Sc = 2.0 * std::cos(m) * std::sin(h) / r;
  *Ss = 2.0 * std::sin(m) * std::sin(h) / r;
}

}  // namespace

TEST(Truth, NormalGravityAndEarthRate) {
  // WGS-84 normal gravity (NIMA TR8350.2): 9.7803253359 at the equator, 9.8321849378 at the pole,
  // 9.8061977694 at 45 deg.
  EXPECT_NEAR(TruthModel::normal_gravity(0.0, 0.0), 9.7803253359, 1e-10);
  EXPECT_NEAR(TruthModel::normal_gravity(90.0 * kDeg_rad, 0.0), 9.8321849379, 1e-9);
  EXPECT_NEAR(TruthModel::normal_gravity(45.0 * kDeg_rad, 0.0), 9.8061977694, 1e-9);
  // Free-air gradient ~ -3.086e-6 /s^2 per m.
  const double dg = TruthModel::normal_gravity(0.5, 1000.0) - TruthModel::normal_gravity(0.5, 0.0);
  EXPECT_NEAR(dg, -3.086e-3, 0.01e-3);
  const TruthModel t(default_scenario());
  EXPECT_NEAR(t.omega_ie_n().norm(), 7.292115e-5, 1e-18);
  EXPECT_NEAR(t.omega_ie_n().z() / t.omega_ie_n().norm(), std::sin(28.2 * kDeg_rad), 1e-15);
}

TEST(Truth, Table1PathAttitudesAfterEveryStage) {
  // Table 1 (540 s corrected): body X/Y/Z after the stage starting at the given path time.
  const char* att[19] = {"ENU", "EUS", "EDN", "EUS", "UWS", "DES", "UWS", "SWD", "NWU", "SWD",
                         "DWN", "NWU", "UWS", "WDS", "DES", "EUS", "ESD", "EDN", "ENU"};
  const Scenario s = default_scenario();
  const TruthModel t(s);
  for (int k = 0; k <= 18; ++k) {
    // Parked at the end of stage k-1 (k = 0: the initial static phase).
    const double tp = s.path_start_s() + s.path.initial_static_s + 90.0 * k - 1e-3;
    const Mat3 C = t.C_b_n(tp);
    for (int ax = 0; ax < 3; ++ax) {
      const Vec3 e = dir(att[k][ax]);
      EXPECT_LT((C.col(ax) - e).norm(), 1e-9) << "stage " << k << " axis " << ax << " at t = " << tp;
    }
    // Also parked (zero gimbal rate) there.
    EXPECT_EQ(t.state(tp).omega_tb_b_radps.norm(), 0.0);
  }
  // The rotation itself: 90 deg at 20 deg/s with 20 deg/s^2 takes 1 + 3.5 + 1 s.
  const double t0 = s.path_start_s() + s.path.initial_static_s;
  double o, i;
  t.gimbal_angles(t0 + 5.5, &o, &i);
  EXPECT_NEAR(o, 90.0 * kDeg_rad, 1e-12);
  t.gimbal_angles(t0 + 1.0, &o, &i);
  EXPECT_NEAR(o, 10.0 * kDeg_rad, 1e-12);
  EXPECT_NEAR(t.state(t0 + 0.5).outer.rate_radps, 10.0 * kDeg_rad, 1e-12);
  EXPECT_NEAR(t.state(t0 + 2.0).outer.rate_radps, 20.0 * kDeg_rad, 1e-12);
  EXPECT_NEAR(t.state(t0 + 5.0).outer.accel_radps2, -20.0 * kDeg_rad, 1e-12);
}

TEST(Truth, StaticIncrementsEqualClosedForm) {
  const Scenario s = lever_scenario();
  const TruthModel t(s);
  const double Ts = s.sample_period_s();
  const double g = TruthModel::normal_gravity(28.2 * kDeg_rad, 50.0);
  const double W = 7.292115e-5, L = 28.2 * kDeg_rad;
  const Vec3 wie_n(0, W * std::cos(L), W * std::sin(L));
  // Static at zero (t < path start), and parked after the first stage (X E, Y U, Z S).
  for (double ta : {-3.0, 17.25, 299.9, 490.0}) {
    const Mat3 C = t.C_b_n(ta);
    const Increment inc = t.interval_len(ta, Ts);
    const Vec3 dth = C.transpose() * wie_n * Ts;
    const Vec3 dv = C.transpose() * Vec3(0, 0, g) * Ts;
    EXPECT_LT((inc.dtheta_rad - dth).norm(), 1e-12) << ta;
    EXPECT_LT((inc.dv_mps - dv).norm(), 1e-12) << ta;
    EXPECT_LT((inc.f2_m2ps3 - dv.cwiseProduct(dv) / Ts).norm(), 1e-12);
  }
  EXPECT_LT((t.C_b_n(490.0).col(1) - Vec3(0, 0, 1)).norm(), 1e-12);
}

TEST(Truth, ConstantRateInnerRotationEqualsClosedForm) {
  const Scenario s = lever_scenario();
  const TruthModel t(s);
  const double Ts = s.sample_period_s(), g = t.gravity_mps2(), r = 20.0 * kDeg_rad;
  const Vec3 rb = s.truth.lever_outer_m + s.truth.lever_inner_m;
  // Stage 4 (I+90) starts at 300 + 180 + 270 = 750 s with the outer angle at 450 deg; cruise 751..754.5 s.
  const double th_o = 450.0 * kDeg_rad;
  const Vec3 uw = Rx(-th_o) * t.omega_ie_n();
  const Vec3 ug = Rx(-th_o) * Vec3(0, 0, g);
  double max_dth = 0, max_dv = 0;
  for (long n = 751 * 4000 + 1; n < 7545 * 400 - 1; n += 7) {
    const double a = n * Ts;
    const double th_a = 10.0 * kDeg_rad + r * (a - 751.0);
    double Sc, Ss;
    trig_integrals(th_a, r, Ts, &Sc, &Ss);
    const Vec3 Iw(uw.x() * Sc + uw.y() * Ss, -uw.x() * Ss + uw.y() * Sc, uw.z() * Ts);
    const Vec3 Ig(ug.x() * Sc + ug.y() * Ss, -ug.x() * Ss + ug.y() * Sc, ug.z() * Ts);
    const Vec3 w(0, 0, r), vrel = w.cross(rb);
    const Vec3 dth = Iw + Vec3(0, 0, r * Ts);
    const Vec3 dv = Ig + w.cross(vrel) * Ts + 2.0 * Iw.cross(vrel);
    const Increment inc = t.interval_len(a, Ts);
    max_dth = std::max(max_dth, (inc.dtheta_rad - dth).cwiseAbs().maxCoeff());
    max_dv = std::max(max_dv, (inc.dv_mps - dv).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_dth, 1e-12);
  EXPECT_LT(max_dv, 1e-12);
  // A meaningful comparison: the rotation term alone is 8.7e-5 rad, the lever terms ~1e-6 m/s.
  EXPECT_GT(std::abs(t.interval_len(752.0, Ts).dtheta_rad.z()), 8e-5);
}

TEST(Truth, ConstantRateOuterRotationEqualsClosedForm) {
  const Scenario s = lever_scenario();
  const TruthModel t(s);
  const double Ts = s.sample_period_s(), g = t.gravity_mps2(), r = 20.0 * kDeg_rad;
  const Vec3 rb = s.truth.lever_outer_m + s.truth.lever_inner_m;
  // Stage 7 (O+90) starts at 300 + 180 + 540 = 1020 s; inner angle 450 deg, outer 450 -> 540 deg.
  const double th_i = 450.0 * kDeg_rad;
  const Mat3 Ci = Rz(-th_i);
  double max_dth = 0, max_dv = 0;
  for (long n = 1021 * 4000 + 1; n < 10245 * 400 - 1; n += 7) {
    const double a = n * Ts;
    const double th_a = 460.0 * kDeg_rad + r * (a - 1021.0);
    double Sc, Ss;
    trig_integrals(th_a, r, Ts, &Sc, &Ss);
    auto integ = [&](const Vec3& u) {  // integral of Rz(-th_i) Rx(-th_o(t)) u
      return Vec3(Ci * Vec3(u.x() * Ts, u.y() * Sc + u.z() * Ss, -u.y() * Ss + u.z() * Sc));
    };
    const Vec3 Iw = integ(t.omega_ie_n()), Ig = integ(Vec3(0, 0, g));
    const Vec3 w = Ci * Vec3(r, 0, 0), vrel = w.cross(rb);
    const Vec3 dth = Iw + w * Ts;
    const Vec3 dv = Ig + w.cross(vrel) * Ts + 2.0 * Iw.cross(vrel);
    const Increment inc = t.interval_len(a, Ts);
    max_dth = std::max(max_dth, (inc.dtheta_rad - dth).cwiseAbs().maxCoeff());
    max_dv = std::max(max_dv, (inc.dv_mps - dv).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(max_dth, 1e-12);
  EXPECT_LT(max_dv, 1e-12);
}

// Specific force and rate against finite differences of the attitude and of the accelerometer
// position p_n = C_b_n r_b: f_n = p'' + 2 w_ie x p' + (0,0,g), f_b = C_n_b f_n. Checks the lever-arm,
// tangential, centripetal and Coriolis terms independently of the model's formulas.
TEST(Truth, SpecificForceAndRateMatchFiniteDifferencesDuringAcceleration) {
  Scenario s = lever_scenario();
  TruthModel t(s, MotionSource::kCommands);
  t.command_move(GimbalAxis::kOuter, 100.0 * kDeg_rad, 20.0 * kDeg_rad, 10.0);
  t.command_move(GimbalAxis::kInner, -250.0 * kDeg_rad, 30.0 * kDeg_rad, 10.4);  // both axes at once
  const Vec3 rb = t.lever_total_b_m();
  const double h = 1e-4;
  int checked = 0;
  for (double tc : {10.3, 10.6, 10.95, 12.0, 14.9, 15.3, 19.7}) {
    const TruthState st = t.state(tc);
    const Vec3 pm = t.C_b_n(tc - h) * rb, p0 = t.C_b_n(tc) * rb, pp = t.C_b_n(tc + h) * rb;
    const Vec3 v = (pp - pm) / (2 * h), acc = (pp - 2 * p0 + pm) / (h * h);
    const Vec3 f_n = acc + 2.0 * t.omega_ie_n().cross(v) + Vec3(0, 0, t.gravity_mps2());
    const Vec3 f_b = st.C_b_n.transpose() * f_n;
    EXPECT_LT((st.f_b_mps2 - f_b).norm(), 2e-7) << tc;
    const Mat3 Cd = (t.C_b_n(tc + h) - t.C_b_n(tc - h)) / (2 * h);
    const Mat3 W = st.C_b_n.transpose() * Cd;  // [w_nb_b x]
    const Vec3 w_nb(W(2, 1), W(0, 2), W(1, 0));
    const Vec3 w_ib = w_nb + st.C_b_n.transpose() * t.omega_ie_n();
    EXPECT_LT((st.omega_ib_b_radps - w_ib).norm(), 1e-8) << tc;
    // The lever terms are large enough to matter here (> 1e-3 m/s^2 away from gravity-only).
    if ((st.f_b_mps2 - st.C_b_n.transpose() * Vec3(0, 0, t.gravity_mps2())).norm() > 1e-3) ++checked;
  }
  EXPECT_GE(checked, 5);
}

// Quadrature across switching instants (angular acceleration jumps) against composite Simpson on the
// analytic integrand with the known breakpoints.
TEST(Truth, IncrementsAcrossRateProfileSwitchesMatchFineQuadrature) {
  const Scenario s = lever_scenario();
  const TruthModel t(s);
  const double Ts = s.sample_period_s();
  // Breakpoints of stage 1 (O+90 at 480 s): 480, 481, 484.5, 485.5 s.
  for (double bp : {480.0, 481.0, 484.5, 485.5}) {
    for (double frac : {0.1, 0.5, 0.93}) {
      const double a = bp - frac * Ts, b = a + Ts;
      Vec3 w_int = Vec3::Zero(), f_int = Vec3::Zero();
      for (auto [lo, hi] : {std::pair<double, double>{a, bp}, {bp, b}}) {
        const int N = 400;
        const double hh = (hi - lo) / N;
        for (int k = 0; k <= N; ++k) {
          const double wk = (k == 0 || k == N) ? 1.0 : (k % 2 ? 4.0 : 2.0);
          const double tk = k == N ? std::nextafter(hi, lo) : lo + k * hh;  // stay on the left piece at hi
          const TruthState st = t.state(tk);
          w_int += wk * hh / 3.0 * st.omega_ib_b_radps;
          f_int += wk * hh / 3.0 * st.f_b_mps2;
        }
      }
      const Increment inc = t.interval(a, b);
      EXPECT_LT((inc.dtheta_rad - w_int).norm(), 1e-12) << bp << " " << frac;
      EXPECT_LT((inc.dv_mps - f_int).norm(), 1e-12) << bp << " " << frac;
    }
  }
}

TEST(Truth, CommandsDriveTheGimbalAndRespectThePast) {
  Scenario s = default_scenario();
  TruthModel t(s, MotionSource::kCommands);
  // Static at zero without commands, even during the scenario's path time.
  EXPECT_LT((t.C_b_n(1000.0) - Mat3::Identity()).norm(), 1e-15);
  const double end = t.command_move(GimbalAxis::kOuter, 90.0 * kDeg_rad, 20.0 * kDeg_rad, 5.0);
  EXPECT_NEAR(end, 10.5, 1e-12);
  EXPECT_TRUE(t.axis_busy(GimbalAxis::kOuter, 7.0));
  // A second command on the same axis is queued after the first.
  const double end2 = t.command_move(GimbalAxis::kOuter, 180.0 * kDeg_rad, 20.0 * kDeg_rad, 6.0);
  EXPECT_NEAR(end2, 10.5 + 10.0, 1e-12);
  const Mat3 C = t.C_b_n(30.0);  // O+270: X E, Y D, Z N
  EXPECT_LT((C.col(0) - dir('E')).norm(), 1e-12);
  EXPECT_LT((C.col(1) - dir('D')).norm(), 1e-12);
  EXPECT_LT((C.col(2) - dir('N')).norm(), 1e-12);
  // Short move: triangular profile, peak rate sqrt(angle * accel).
  const double end3 = t.command_move(GimbalAxis::kInner, 5.0 * kDeg_rad, 20.0 * kDeg_rad, 40.0);
  EXPECT_NEAR(end3, 40.0 + 2.0 * std::sqrt(5.0 / 20.0), 1e-12);
  EXPECT_NEAR(t.state(40.0 + std::sqrt(5.0 / 20.0)).inner.rate_radps, std::sqrt(5.0 * 20.0) * kDeg_rad, 1e-12);
  t.commit_until(50.0);
  EXPECT_THROW(t.command_move(GimbalAxis::kInner, 1.0, 0.1, 49.0), std::logic_error);
  EXPECT_THROW(t.command_move(GimbalAxis::kInner, 1.0, 0.0, 60.0), std::invalid_argument);
  EXPECT_THROW(t.command_move(GimbalAxis::kInner, NAN, 0.1, 60.0), std::invalid_argument);
}

TEST(Truth, ImuCentreVelocityFromOuterLever) {
  const Scenario s = lever_scenario();
  const TruthModel t(s);
  const double tc = 482.0;  // cruising about the outer axis
  const double h = 1e-4;
  const Vec3 v_fd = (t.state(tc + h).imu_offset_n_m - t.state(tc - h).imu_offset_n_m) / (2 * h);
  EXPECT_LT((t.state(tc).imu_velocity_n_mps - v_fd).norm(), 1e-9);
  EXPECT_GT(v_fd.norm(), 1e-3);
}

TEST(Truth, BaseOrientationFollowsTheEulerConvention) {
  Scenario s = default_scenario();
  s.board.base_heading_deg = 90.0;  // base y points East, base x South
  {
    const TruthModel t(s);
    const Mat3 C = t.C_b_n(0.0);
    EXPECT_LT((C.col(0) - dir('S')).norm(), 1e-15);
    EXPECT_LT((C.col(1) - dir('E')).norm(), 1e-15);
    EXPECT_LT((C.col(2) - dir('U')).norm(), 1e-15);
    // After the first stage (O+90 about base x = South): X S, Y U, Z W.
    const Mat3 C1 = t.C_b_n(500.0);
    EXPECT_LT((C1.col(1) - dir('U')).norm(), 1e-12);
    EXPECT_LT((C1.col(2) - dir('W')).norm(), 1e-12);
  }
  s.board.base_heading_deg = 30.0;
  s.board.base_pitch_deg = 0.5;
  s.board.base_roll_deg = -0.3;
  const TruthModel t(s);
  const Mat3 C = t.C_b_n(0.0);
  EXPECT_NEAR(std::atan2(C(0, 1), C(1, 1)), 30.0 * kDeg_rad, 1e-14);   // heading: North -> body y, clockwise
  EXPECT_NEAR(std::asin(C(2, 1)), 0.5 * kDeg_rad, 1e-14);              // pitch: body y above horizontal
  EXPECT_NEAR(std::atan2(-C(2, 0), C(2, 2)), -0.3 * kDeg_rad, 1e-14);  // roll: body x down positive
  // Static increments follow: earth rate and gravity seen through the tilted, rotated base.
  const double Ts = s.sample_period_s();
  const Increment inc = t.interval_len(10.0, Ts);
  EXPECT_LT((inc.dtheta_rad - C.transpose() * t.omega_ie_n() * Ts).norm(), 1e-18);
  EXPECT_LT((inc.dv_mps - C.transpose() * Vec3(0, 0, t.gravity_mps2()) * Ts).norm(), 1e-15);
  EXPECT_GT(std::abs(inc.dv_mps.x()), 1e-5);  // the tilt shows in the x accelerometer
  // Key parsing and digest: the default orientation leaves the digest unchanged.
  const Scenario a = parse_scenario("schema = \"rins-scenario/1\"\n[site]\nlatitude_deg = 1\nlongitude_deg = 2\nheight_m = 3\n"
                                    "[board]\nbase_heading_deg = 0\n", "a");
  const Scenario b = parse_scenario("schema = \"rins-scenario/1\"\n[site]\nlatitude_deg = 1\nlongitude_deg = 2\nheight_m = 3\n", "b");
  EXPECT_EQ(scenario_digest(a), scenario_digest(b));
  Scenario c = b;
  c.board.base_heading_deg = 1.0;
  EXPECT_NE(scenario_digest(b), scenario_digest(c));
}

// [base_motion]: sway (deterministic + random) and vibration against finite differences of the
// truth attitude and of the IMU-centre position, during a gimbal move; off means bit-identical.
TEST(Truth, BaseMotionRateAndSpecificForceMatchFiniteDifferences) {
  Scenario s = default_scenario();
  s.truth.lever_outer_m = Vec3(0.030, -0.020, 0.040);  // no inner lever: imu_offset is the triad centre
  BaseMotion& m = s.base_motion;
  m.sway_amplitude_deg[0] = 0.8;
  m.sway_amplitude_deg[1] = 0.5;
  m.sway_amplitude_deg[2] = 0.3;
  m.sway_period_s[0] = 5.0;
  m.sway_period_s[1] = 7.0;
  m.sway_period_s[2] = 11.0;
  m.sway_phase_deg[1] = 30.0;
  m.random_angle_sigma_deg = 0.05;
  m.vibration_amplitude_m[0] = 2e-4;
  m.vibration_amplitude_m[2] = 1e-4;
  m.vibration_period_s[0] = 0.5;
  m.random_displacement_sigma_m = 1e-4;
  TruthModel t(s, MotionSource::kCommands);
  t.command_move(GimbalAxis::kOuter, 100.0 * kDeg_rad, 20.0 * kDeg_rad, 10.0);
  const double h = 1e-4;
  for (double tc : {3.3, 10.6, 12.0, 15.3, 41.7}) {
    const TruthState st = t.state(tc);
    const Vec3 pm = t.state(tc - h).imu_offset_n_m, p0 = st.imu_offset_n_m, pp = t.state(tc + h).imu_offset_n_m;
    const Vec3 v = (pp - pm) / (2 * h), acc = (pp - 2 * p0 + pm) / (h * h);
    EXPECT_LT((st.imu_velocity_n_mps - v).norm(), 2e-8) << tc;  // FD: h^2/6 p''' up to 5 Hz
    const Vec3 f_n = acc + 2.0 * t.omega_ie_n().cross(v) + Vec3(0, 0, t.gravity_mps2());
    EXPECT_LT((st.f_b_mps2 - st.C_b_n.transpose() * f_n).norm(), 1e-6) << tc;
    const Mat3 W = st.C_b_n.transpose() * (t.C_b_n(tc + h) - t.C_b_n(tc - h)) / (2 * h);
    const Vec3 w_ib = Vec3(W(2, 1), W(0, 2), W(1, 0)) + st.C_b_n.transpose() * t.omega_ie_n();
    EXPECT_LT((st.omega_ib_b_radps - w_ib).norm(), 1e-8) << tc;
    EXPECT_GT((st.C_b_n - TruthModel(default_scenario(), MotionSource::kCommands).C_b_n(tc)).norm(), 1e-4);
  }
  // Off: the still base's pieces stay closed-form (exact constant increments).
  const Scenario still = default_scenario();
  EXPECT_FALSE(still.base_motion.active());
  const TruthModel ts(still);
  const Increment inc = ts.interval_len(10.0, 2.5e-4);
  EXPECT_EQ(inc.dtheta_rad, ts.C_b_n(10.0).transpose() * ts.omega_ie_n() * 2.5e-4);
}

// Three-axis turntable: body-axis stages, alone and on top of gimbal moves. The parked attitude is
// the product of the rotations (right-multiplied: about the body axes); rate and specific force
// (with lever arms) match finite differences of the attitude during the moves.
TEST(Truth, BodyAxisStagesRotateAboutTheBodyAxes) {
  Scenario s = lever_scenario();
  s.timeline.coarse_alignment_s = 1.0;
  s.timeline.fine_alignment_s = 1.0;
  s.path.initial_static_s = 2.0;
  s.path.stage_period_s = 8.0;
  s.path.stages = {{GimbalAxis::kBodyX, 90.0 * kDeg_rad}, {GimbalAxis::kBodyY, -90.0 * kDeg_rad},
                   {GimbalAxis::kOuter, 45.0 * kDeg_rad}, {GimbalAxis::kBodyZ, 90.0 * kDeg_rad},
                   {GimbalAxis::kInner, 30.0 * kDeg_rad}, {GimbalAxis::kBodyX, -90.0 * kDeg_rad}};
  TruthModel t(s);
  const double q = 90.0 * kDeg_rad;
  const Mat3 Ry = (Mat3() << std::cos(-q), 0, std::sin(-q), 0, 1, 0, -std::sin(-q), 0, std::cos(-q)).finished();
  const Mat3 Ro = Rx(45.0 * kDeg_rad);  // outer axis = base x
  // Parked after each stage (start 4 s + 8 s per stage, the move lasts < 8 s).
  const Mat3 want[6] = {Rx(q), Rx(q) * Ry, Ro * Rx(q) * Ry, Ro * Rx(q) * Ry * Rz(q),
                        Ro * Rz(30.0 * kDeg_rad) * Rx(q) * Ry * Rz(q), Ro * Rz(30.0 * kDeg_rad) * Rx(q) * Ry * Rz(q) * Rx(-q)};
  for (int k = 0; k < 6; ++k) EXPECT_LT((t.C_b_n(4.0 + 8.0 * (k + 1) - 0.01) - want[k]).norm(), 1e-13) << k;
  const Vec3 rb = t.lever_total_b_m();
  const double h = 1e-4;
  for (double tc : {4.5, 6.0, 8.9, 13.3, 21.2, 29.5, 38.0, 45.1, 52.7}) {
    const TruthState st = t.state(tc);
    EXPECT_LT((st.C_b_n - t.C_b_n(tc)).norm(), 1e-15) << tc;
    const Vec3 pm = t.C_b_n(tc - h) * rb, p0 = t.C_b_n(tc) * rb, pp = t.C_b_n(tc + h) * rb;
    const Vec3 v = (pp - pm) / (2 * h), acc = (pp - 2 * p0 + pm) / (h * h);
    const Vec3 f_n = acc + 2.0 * t.omega_ie_n().cross(v) + Vec3(0, 0, t.gravity_mps2());
    EXPECT_LT((st.f_b_mps2 - st.C_b_n.transpose() * f_n).norm(), 2e-7) << tc;
    const Mat3 W = st.C_b_n.transpose() * (t.C_b_n(tc + h) - t.C_b_n(tc - h)) / (2 * h);
    const Vec3 w_ib = Vec3(W(2, 1), W(0, 2), W(1, 0)) + st.C_b_n.transpose() * t.omega_ie_n();
    EXPECT_LT((st.omega_ib_b_radps - w_ib).norm(), 1e-8) << tc;
  }
  // A body move's increments (sample by sample, as the generator asks): the integral of the rate
  // (fine Simpson), and about its axis alone (plus Earth rate) when the gimbal is parked.
  Increment inc;
  for (int k = 0; k < 32000; ++k) {
    const Increment d = t.interval_len(4.0 + k * 2.5e-4, 2.5e-4);
    inc.dtheta_rad += d.dtheta_rad;
  }
  Vec3 w_int = Vec3::Zero();
  const int N = 80000;  // Simpson across the rate profile's kinks: error < h^2 x accel
  for (int k = 0; k <= N; ++k) {
    const double wk = (k == 0 || k == N) ? 1.0 : (k % 2 ? 4.0 : 2.0);
    w_int += wk * (8.0 / N) / 3.0 * t.omega_ib_b(4.0 + 8.0 * k / N);
  }
  EXPECT_LT((inc.dtheta_rad - w_int).norm(), 1e-10);
  EXPECT_NEAR(inc.dtheta_rad.x(), q, 1e-3);  // + Earth rate x 8 s (< 6e-4 rad)
  EXPECT_THROW(t.command_move(GimbalAxis::kBodyX, 1.0, 0.1, 100.0), std::invalid_argument);
}

// [imu] accel_offsets_m: accelerometer i senses component i of the specific force at its own point.
// Its increments equal those of a scenario whose whole triad sits at that point (lever_inner + d_i),
// over moving and static intervals (both axes moving, accelerating and cruising); the triad-centre
// state is unchanged; with zero offsets the increments are bit-for-bit those without the key.
TEST(Truth, EachAccelerometerSensesTheForceAtItsOwnOffset) {
  Scenario s = lever_scenario();
  s.imu.accel_offset_m[0] = Vec3(0.020, 0.030, -0.010);
  s.imu.accel_offset_m[1] = Vec3(-0.040, 0.015, 0.050);
  s.imu.accel_offset_m[2] = Vec3(0.060, -0.025, 0.035);
  auto build = [](Scenario sc) {
    auto t = std::make_unique<TruthModel>(sc, MotionSource::kCommands);
    t->command_move(GimbalAxis::kOuter, 100.0 * kDeg_rad, 20.0 * kDeg_rad, 10.0);
    t->command_move(GimbalAxis::kInner, -250.0 * kDeg_rad, 30.0 * kDeg_rad, 10.4);
    return t;
  };
  const auto t = build(s);
  std::unique_ptr<TruthModel> at[3];
  for (int i = 0; i < 3; ++i) {
    Scenario si = lever_scenario();
    si.truth.lever_inner_m += s.imu.accel_offset_m[i];
    at[i] = build(si);
  }
  const auto centre = build(lever_scenario());
  const double Ts = s.sample_period_s();
  double largest = 0.0;
  for (double a : {5.0, 10.3, 10.6, 10.95, 12.0, 14.9, 15.3, 19.7}) {
    const Increment inc = t->interval_len(a, Ts);
    const Increment c = centre->interval_len(a, Ts);
    EXPECT_TRUE(inc.dtheta_rad == c.dtheta_rad) << a;
    EXPECT_TRUE(t->state(a).f_b_mps2 == centre->state(a).f_b_mps2) << a;  // triad centre
    for (int i = 0; i < 3; ++i) {
      const Increment ii = at[i]->interval_len(a, Ts);
      EXPECT_NEAR(inc.dv_mps[i], ii.dv_mps[i], 1e-17) << a << " accel " << i;
      EXPECT_NEAR(inc.f2_m2ps3[i], ii.f2_m2ps3[i], 1e-15) << a << " accel " << i;
      largest = std::max(largest, std::fabs(inc.dv_mps[i] - c.dv_mps[i]) / Ts);
    }
  }
  EXPECT_GT(largest, 1e-3);  // m/s^2: the offsets matter at these instants
  Scenario z = lever_scenario();
  z.imu = ImuLayout{};
  const auto tz = build(z);
  for (double a : {10.3, 12.0, 19.7}) {
    const Increment p = tz->interval_len(a, Ts), q = centre->interval_len(a, Ts);
    EXPECT_TRUE(p.dv_mps == q.dv_mps && p.f2_m2ps3 == q.f2_m2ps3) << a;
  }
}

// The same equivalence on a three-axis turntable (body-axis stages) and on a swaying base: the
// per-accelerometer forces there were once left unset (the size-effect branch covered only the
// still-base gimbal), so an exported turntable log with [imu] offsets carried garbage forces.
TEST(Truth, AccelerometerOffsetsOnTheTurntableAndOnASwayingBase) {
  for (int variant = 0; variant < 2; ++variant) {
    Scenario base = lever_scenario();
    base.timeline.coarse_alignment_s = 1.0;
    base.timeline.fine_alignment_s = 1.0;
    base.path.initial_static_s = 2.0;
    base.path.stage_period_s = 8.0;
    if (variant == 0) {
      base.path.stages = {{GimbalAxis::kBodyX, 90.0 * kDeg_rad}, {GimbalAxis::kBodyY, -90.0 * kDeg_rad},
                          {GimbalAxis::kBodyZ, 90.0 * kDeg_rad}};
    } else {
      base.path.stages = {{GimbalAxis::kOuter, 90.0 * kDeg_rad}, {GimbalAxis::kInner, 90.0 * kDeg_rad},
                          {GimbalAxis::kBodyY, 90.0 * kDeg_rad}};
      base.base_motion.sway_amplitude_deg[0] = 0.5;
      base.base_motion.sway_period_s[0] = 7.0;
      base.base_motion.sway_amplitude_deg[1] = 0.3;
      base.base_motion.sway_period_s[1] = 9.0;
    }
    Scenario s = base;
    s.imu.accel_offset_m[0] = Vec3(0.020, 0.030, -0.010);
    s.imu.accel_offset_m[1] = Vec3(-0.040, 0.015, 0.050);
    s.imu.accel_offset_m[2] = Vec3(0.060, -0.025, 0.035);
    const TruthModel t(s), centre(base);
    std::unique_ptr<TruthModel> at[3];
    for (int i = 0; i < 3; ++i) {
      Scenario si = base;
      si.truth.lever_inner_m += s.imu.accel_offset_m[i];
      at[i] = std::make_unique<TruthModel>(si);
    }
    const double Ts = s.sample_period_s();
    double largest = 0.0;
    for (double a : {3.0, 4.3, 5.1, 7.9, 12.4, 13.0, 20.2, 21.5, 29.0}) {
      const Increment inc = t.interval_len(a, Ts), c = centre.interval_len(a, Ts);
      EXPECT_TRUE(inc.dtheta_rad == c.dtheta_rad) << variant << " " << a;
      for (int i = 0; i < 3; ++i) {
        const Increment ii = at[i]->interval_len(a, Ts);
        EXPECT_NEAR(inc.dv_mps[i], ii.dv_mps[i], 1e-15) << variant << " " << a << " accel " << i;
        largest = std::max(largest, std::fabs(inc.dv_mps[i] - c.dv_mps[i]) / Ts);
      }
    }
    EXPECT_GT(largest, 1e-3) << variant;  // m/s^2: the offsets matter at these instants
  }
}
