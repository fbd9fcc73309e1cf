// Strapdown mechanization, fast cases: bad input, height modes, feedback correction, a short
// stationary run, and coning / sculling through the full mechanization on the rotating Earth.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim.h"

using namespace rins;
using namespace rins::nav;
using namespace rins::navtest;
using units::kArcsec_rad;
using units::kDeg_rad;

namespace {
constexpr double kLat = 40.0 * kDeg_rad, kLon = 116.0 * kDeg_rad, kH = 50.0;
constexpr double kTs = 2.5e-4;  // 4 kHz
constexpr int kN = 20;          // 200 Hz

NavState site_state(const Quat& q) {
  NavState s;
  s.q_b_n = q;
  s.lat_rad = kLat;
  s.lon_rad = kLon;
  s.h_m = kH;
  return s;
}

// Runs `cycles` cycles of motion m at the site; returns the errors at the end.
template <class M>
NavErrors run_site(Strapdown& sd, const M& m, int cycles, int n = kN) {
  const EarthState e = earth_state(kLat, kH, Vec3::Zero());
  Vec3 th[kMaxSubsamples], dv[kMaxSubsamples];
  Mat3 C0;
  Vec3 w;
  m.at(0.0, &C0, &w);
  sd.init(site_state(quat_from_dcm(C0)), 0.0);
  for (int c = 1; c <= cycles; ++c) {
    const double t_end = c * n * kTs;
    site_increments(m, e.omega_ie_n_radps, e.g_n_mps2, t_end, kTs, n, th, dv);
    EXPECT_EQ(sd.update(th, dv, n, kTs), UpdateStatus::kOk);
  }
  Mat3 C;
  m.at(cycles * n * kTs, &C, &w);
  return nav_errors(sd.state(), quat_from_dcm(C), kLat, kLon, kH);
}
}  // namespace

TEST(Strapdown, RejectsBadInputAndCountsIt) {
  Strapdown sd;
  Vec3 th[kMaxSubsamples + 1], dv[kMaxSubsamples + 1];
  for (auto& v : th) v.setZero();
  for (auto& v : dv) v = Vec3(0, 0, 9.8 * kTs);
  EXPECT_EQ(sd.update(th, dv, 1, kTs), UpdateStatus::kNotInitialised);
  sd.init(site_state(Quat::Identity()), 10.0);
  const NavState s0 = sd.state();
  EXPECT_EQ(sd.update(th, dv, 0, kTs), UpdateStatus::kBadSampleCount);
  EXPECT_EQ(sd.update(th, dv, kMaxSubsamples + 1, kTs), UpdateStatus::kBadSampleCount);
  EXPECT_EQ(sd.update(th, dv, 4, 0.0), UpdateStatus::kBadSampleTime);
  EXPECT_EQ(sd.update(th, dv, 4, -kTs), UpdateStatus::kBadSampleTime);
  EXPECT_EQ(sd.update(th, dv, 4, std::numeric_limits<double>::quiet_NaN()), UpdateStatus::kBadSampleTime);
  EXPECT_EQ(sd.time_s(), 10.0);
  th[2].y() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(sd.update(th, dv, 4, kTs), UpdateStatus::kNonFinite);
  EXPECT_NEAR(sd.time_s(), 10.0 + 4 * kTs, 1e-12);  // time advanced, state untouched
  EXPECT_EQ(sd.state().v_n_mps, s0.v_n_mps);
  EXPECT_EQ(sd.state().lat_rad, s0.lat_rad);
  EXPECT_EQ(sd.rejected_cycles(), 6u);
  EXPECT_EQ(sd.cycles(), 0u);
  th[2].setZero();
  EXPECT_EQ(sd.update(th, dv, kMaxSubsamples, kTs), UpdateStatus::kOk);  // n = 32 allowed
  EXPECT_EQ(sd.cycles(), 1u);
}

TEST(Strapdown, ShortStationaryRunAnyCycleLength) {
  // 60 s stationary, perfect sensors, tilted attitude, cycle lengths n = 1, 2, 20 (4, 2, 0.2 kHz).
  Euler eu;
  eu.heading_rad = 30.0 * kDeg_rad;
  eu.pitch_rad = 2.0 * kDeg_rad;
  eu.roll_rad = -3.0 * kDeg_rad;
  StaticMotion m;
  m.C0 = dcm_from_euler(eu);
  for (int n : {1, 2, 20}) {
    StrapdownConfig cfg;
    cfg.height_mode = HeightMode::kFree;
    Strapdown sd(cfg);
    const NavErrors e = run_site(sd, m, static_cast<int>(60.0 / (n * kTs)), n);
    EXPECT_LT(e.phi_rad.norm(), 1e-4 * kArcsec_rad) << n;
    EXPECT_LT(e.dv_mps.norm(), 1e-8) << n;
    EXPECT_LT(e.dpos_m.norm(), 1e-6) << n;
    EXPECT_NEAR(sd.time_s(), 60.0, 1e-9);
    // The cycle data describe the static IMU: f_n = -g_n, omega_ib_b = C_n_b omega_ie_n.
    const CycleData& cd = sd.last_cycle();
    EXPECT_LT((cd.f_n_mps2 - Vec3(0, 0, normal_gravity_mps2(kLat, kH))).norm(), 1e-9);
    EXPECT_LT((cd.omega_ib_b_radps - m.C0.transpose() * cd.earth.omega_ie_n_radps).norm(), 1e-15);
    EXPECT_EQ(cd.n_samples, n);
    EXPECT_NEAR(cd.T_s, n * kTs, 1e-18);
  }
}

TEST(Strapdown, FreeVerticalChannelDivergesAsCosh) {
  // 10 ug vertical accel bias, free height: dh = b / w^2 (cosh(w t) - 1), w^2 = -dg/dh (~570 s).
  const double b = 10.0 * units::kUg_mps2, T_end = 1500.0;
  const EarthState e = earth_state(kLat, kH, Vec3::Zero());
  StaticMotion m;
  Vec3 th[kN], dv[kN];
  site_increments(m, e.omega_ie_n_radps, e.g_n_mps2, kN * kTs, kTs, kN, th, dv);
  for (auto& v : dv) v.z() += b * kTs;
  const double w2 = -(normal_gravity_mps2(kLat, kH + 1.0) - normal_gravity_mps2(kLat, kH - 1.0)) / 2.0;
  const int cycles = static_cast<int>(T_end / (kN * kTs));
  for (HeightMode mode : {HeightMode::kFree, HeightMode::kHeldHeight, HeightMode::kHeldHeightVelocity}) {
    StrapdownConfig cfg;
    cfg.height_mode = mode;
    cfg.h_ref_m = kH;
    Strapdown sd(cfg);
    sd.init(site_state(Quat::Identity()), 0.0);
    for (int c = 0; c < cycles; ++c) sd.update(th, dv, kN, kTs);
    const double dh = sd.state().h_m - kH, vu = sd.state().v_n_mps.z();
    const double w = std::sqrt(w2);
    if (mode == HeightMode::kFree) {
      const double expect = b / w2 * (std::cosh(w * T_end) - 1.0);
      EXPECT_NEAR(dh / expect, 1.0, 0.01) << dh << " vs " << expect;
      EXPECT_NEAR(vu / (b / w * std::sinh(w * T_end)), 1.0, 0.01);
      std::printf("free vertical channel: dh(%.0f s) = %.4f m (closed form %.4f m)\n", T_end, dh, expect);
    } else if (mode == HeightMode::kHeldHeight) {
      EXPECT_EQ(dh, 0.0);
      // Linear (observable, no divergence). Coriolis coupling through vE lowers it by about
      // (2/3) (W cos L t)^2 = 0.5 % at 1500 s.
      EXPECT_NEAR(vu / (b * T_end), 1.0 - (2.0 / 3.0) * std::pow(wgs84::kOmegaIe_radps * std::cos(kLat) * T_end, 2), 1.5e-3) << vu;
    } else {
      EXPECT_EQ(dh, 0.0);
      EXPECT_EQ(vu, 0.0);
    }
  }
}

TEST(Strapdown, FeedbackCorrectionRemovesKnownErrors) {
  StaticMotion m;
  const EarthState e = earth_state(kLat, kH, Vec3::Zero());
  Vec3 th[kN], dv[kN];
  site_increments(m, e.omega_ie_n_radps, e.g_n_mps2, kN * kTs, kTs, kN, th, dv);
  StrapdownConfig cfg;
  cfg.height_mode = HeightMode::kFree;
  Strapdown sd(cfg);
  const Vec3 phi(3e-5, -2e-5, 4e-4), dvel(0.01, -0.02, 0.005);
  const double dL = 1e-6, dl = -2e-6, dh = 3.0;
  NavState s = site_state(Quat::Identity());
  s.q_b_n = quat_from_rotvec(-phi);  // computed = exp(-phi) * true  (true = identity)
  s.v_n_mps = dvel;
  s.lat_rad += dL;
  s.lon_rad += dl;
  s.h_m += dh;
  sd.init(s, 0.0);
  sd.correct(phi, dvel, dL, dl, dh);
  for (int c = 0; c < 200; ++c) sd.update(th, dv, kN, kTs);
  const NavErrors err = nav_errors(sd.state(), Quat::Identity(), kLat, kLon, kH);
  EXPECT_LT(err.phi_rad.norm(), 1e-12);
  EXPECT_LT(err.dv_mps.norm(), 1e-9);
  EXPECT_LT(err.dpos_m.norm(), 1e-6);
}

namespace {
// Attitude error (rad, norm) after `seconds` of 1-deg coning at f_hz through Strapdown, n = 20.
double strapdown_coning_error(double f_hz, bool coning, double seconds) {
  ConingMotion m;
  m.alpha_rad = 1.0 * kDeg_rad;
  m.Omega_radps = 2.0 * units::kPi * f_hz;
  Euler eu;
  eu.heading_rad = 45.0 * kDeg_rad;
  m.C0 = dcm_from_euler(eu);
  StrapdownConfig cfg;
  cfg.comp.coning = coning;
  cfg.h_ref_m = kH;
  Strapdown sd(cfg);
  return run_site(sd, m, static_cast<int>(seconds / (kN * kTs))).phi_rad.norm();
}
}  // namespace

TEST(Strapdown, ConingOnTheRotatingEarth) {
  // 10 s of 1-deg coning at 10 Hz and 50 Hz, 20 x 4 kHz samples per cycle, earth rate included.
  // Uncorrected drift: 1/2 sin^2(a) (W T - sin W T) / T; corrected: >= 100x smaller and below the
  // measured higher-order floor (coning_test: 9.6e-6 deg/h at 10 Hz, 0.042 deg/h at 50 Hz).
  const double s2 = std::pow(std::sin(1.0 * kDeg_rad), 2), T = kN * kTs, dur = 10.0;
  for (double f : {10.0, 50.0}) {
    const double lambda = 2.0 * units::kPi * f * kTs;
    const double off = strapdown_coning_error(f, false, dur);
    const double on = strapdown_coning_error(f, true, dur);
    const double expect_off = s2 * coning_residual_per_cycle(kN, lambda, false) / T * dur;
    EXPECT_NEAR(off / expect_off, 1.0, 0.02) << f;
    EXPECT_GT(off, 100.0 * on) << f;
    const double floor = (f < 20.0 ? 2e-5 : 0.06) * units::kDph_radps * dur;
    EXPECT_LT(on, floor) << f;
    std::printf("strapdown coning %g Hz, %g s: error uncorrected %.4e arcsec (theory %.4e), corrected %.4e arcsec\n",
                f, dur, off / kArcsec_rad, expect_off / kArcsec_rad, on / kArcsec_rad);
  }
}

namespace {
// Angular oscillation A sin(Wt) about body x at a fixed site: gravity in the body gives an in-phase
// specific force B = g A along body y, a classic sculling motion (true velocity stays zero).
struct RockingMotion {
  Mat3 C0 = Mat3::Identity();
  double A_rad = 0.0, W_radps = 0.0;
  void at(double t, Mat3* C, Vec3* w) const {
    *C = C0 * rot_x(A_rad * std::sin(W_radps * t));
    *w = Vec3(A_rad * W_radps * std::cos(W_radps * t), 0.0, 0.0);
  }
};
}  // namespace

TEST(Strapdown, ScullingOnTheRotatingEarth) {
  const double A = 1.0 * kDeg_rad, f = 10.0, dur = 10.0, T = kN * kTs;
  RockingMotion m;
  m.A_rad = A;
  m.W_radps = 2.0 * units::kPi * f;
  double err[2];
  for (int on = 0; on < 2; ++on) {
    StrapdownConfig cfg;
    cfg.comp.sculling = (on == 1);
    cfg.h_ref_m = kH;
    Strapdown sd(cfg);
    const NavErrors e = run_site(sd, m, static_cast<int>(dur / T));
    err[on] = e.dv_mps.norm();
  }
  const double g = normal_gravity_mps2(kLat, kH);
  // Classic-sculling scale E = (A B / W) e_uncorrected(lambda) with B = g A. Under gravity the
  // uncorrected error is smaller than E (the missed y-axis sculling term, rotated by the rocking
  // angle, returns part of it; measured 0.505 E); the corrected error must be >= 50x smaller and
  // below 0.02 ug equivalent.
  const double expect_off = A * (g * A) / m.W_radps * coning_residual_per_cycle(kN, m.W_radps * kTs, false) / T * dur;
  EXPECT_GT(err[0], 0.3 * expect_off);
  EXPECT_LT(err[0], 1.0 * expect_off);
  EXPECT_GT(err[0], 50.0 * err[1]);
  EXPECT_LT(err[1] / dur, 0.02 * units::kUg_mps2);
  std::printf("strapdown sculling %g Hz, %g s: velocity error uncorrected %.4e m/s (theory %.4e), corrected %.4e m/s\n",
              f, dur, err[0], expect_off, err[1]);
}

TEST(Strapdown, ConstantEastVelocityAlongAParallel) {
  // Exact moving trajectory: level, heading 90 deg, vE = 100 m/s along the 40 deg N parallel at
  // constant height. Then C_b_n, v_n and L are constant and the body rate and specific force are
  // constant: omega_ib_b = C_n_b (omega_ie + omega_en), f_n = (2 omega_ie + omega_en) x v - g_n, so
  // the exact increments are rate * h. Tests the transport rate, Coriolis and position update.
  const double vE = 100.0, dur = 600.0;
  Euler eu;
  eu.heading_rad = 90.0 * kDeg_rad;
  const Mat3 C = dcm_from_euler(eu);
  const Vec3 v(vE, 0.0, 0.0);
  const EarthState e = earth_state(kLat, kH, v);
  const Vec3 w_b = C.transpose() * e.omega_in_n_radps;
  const Vec3 f_b = C.transpose() * ((2.0 * e.omega_ie_n_radps + e.omega_en_n_radps).cross(v) - e.g_n_mps2);
  Vec3 th[kN], dv[kN];
  for (int k = 0; k < kN; ++k) {
    th[k] = w_b * kTs;
    dv[k] = f_b * kTs;
  }
  for (HeightMode mode : {HeightMode::kFree, HeightMode::kHeldHeight}) {
    StrapdownConfig cfg;
    cfg.height_mode = mode;
    cfg.h_ref_m = kH;
    Strapdown sd(cfg);
    NavState s = site_state(quat_from_dcm(C));
    s.v_n_mps = v;
    sd.init(s, 0.0);
    const int cycles = static_cast<int>(dur / (kN * kTs) + 0.5);
    for (int c = 0; c < cycles; ++c) sd.update(th, dv, kN, kTs);
    const double lon_true = kLon + vE * dur / ((e.RN_m + kH) * std::cos(kLat));
    NavErrors err = nav_errors(sd.state(), quat_from_dcm(C), kLat, lon_true, kH);
    err.dv_mps = sd.state().v_n_mps - v;
    EXPECT_LT(err.phi_rad.norm(), 1e-3 * kArcsec_rad);
    EXPECT_LT(err.dv_mps.norm(), 1e-7);
    // ~0.1 mm is the rounding of 120000 longitude additions at |lambda| = 2 rad (half an ulp each).
    EXPECT_LT(err.dpos_m.norm(), 1e-3);
    std::printf("east 100 m/s, %g s (%s): pos %.3e m, vel %.3e m/s, att %.3e arcsec\n", dur,
                mode == HeightMode::kFree ? "free" : "held", err.dpos_m.norm(), err.dv_mps.norm(),
                err.phi_rad.norm() / kArcsec_rad);
  }
}
